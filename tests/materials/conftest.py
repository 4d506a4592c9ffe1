"""Shared materials for the constitutive tests: one per flow-stress model plus the blends."""

import numpy as np
import pytest

from lmesim.materials import Material
from lmesim.materials.checks import REFERENCE_STEEL as STEEL
from lmesim.materials.checks import reference_materials as model_materials

__all__ = ["STEEL", "model_materials", "random_rotation"]


@pytest.fixture(scope="session")
def materials() -> dict[str, Material]:
    return model_materials()


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q
