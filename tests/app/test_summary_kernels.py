"""summary.json records the kernel set a run used (issue 15 B.8): ``kernels`` = numba, numpy or numba+numpy.

The kernels with numpy twins (basis, gradient correction, sparsity patterns and scatters)
are chosen where their objects are built (:func:`lmesim.core.jit.use_numba`); the runner
records the choices made while the analysis prepares and runs. A small linear run uses the
twins, ``LMESIM_KERNELS = numba`` forces numba, the coupled analysis prepares under numba,
and the material-point driver has no twin-backed kernels (null).
"""

from __future__ import annotations

import importlib
import json

import pytest

from lmesim import run_case
from lmesim.core import jit
from tests.plate_case import plate_case


def _kernels(tmp_path, case, name="run"):
    out = tmp_path / name
    summary = run_case(case, out, {"output": {"plots": False}}, progress=False)
    assert summary["status"] == "completed"
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["kernels"] == summary["kernels"]
    return summary["kernels"]


@pytest.fixture
def plate(tmp_path):
    path = tmp_path / "plate.toml"
    path.write_text(plate_case())
    return path


def test_a_small_linear_run_records_the_numpy_twins(tmp_path, plate, monkeypatch):
    monkeypatch.delenv("LMESIM_KERNELS", raising=False)
    assert _kernels(tmp_path, plate) == "numpy"


def test_lmesim_kernels_numba_is_recorded(tmp_path, plate, monkeypatch):
    monkeypatch.setenv("LMESIM_KERNELS", "numba")
    assert _kernels(tmp_path, plate) == "numba"


def test_the_coupled_analysis_records_numba(tmp_path, monkeypatch):
    monkeypatch.delenv("LMESIM_KERNELS", raising=False)
    case = tmp_path / "pull.toml"
    case.write_text("""
[case]
name = "pull"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.005
length_m = 0.02
divisions = [2, 4]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[time]
end_s = 1.0
dt_s = 1.0

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0
""")
    assert _kernels(tmp_path, case) == "numba"


def test_a_run_with_both_kinds_records_both(tmp_path, plate, monkeypatch):
    """Objects chosen by size can differ within a run (here the first choice numba, the others numpy)."""
    monkeypatch.delenv("LMESIM_KERNELS", raising=False)
    seen = []
    original = jit.use_numba

    def alternating(work, small=jit.SMALL_PAIRS):
        seen.append(work)
        return original(work, small=0 if len(seen) == 1 else 10**12)

    for module in ("lmesim.basis.lme", "lmesim.basis.neighbours", "lmesim.basis.correction",
                   "lmesim.assembly.pattern"):
        monkeypatch.setattr(importlib.import_module(module), "use_numba", alternating)
    assert _kernels(tmp_path, plate) == "numba+numpy"


def test_the_material_point_driver_records_none(tmp_path):
    assert _kernels(tmp_path, "energy_split_power_law") is None
