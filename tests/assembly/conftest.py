"""Every test here runs twice: with the numba kernels and with their numpy twins (``LMESIM_KERNELS``)."""

import pytest


@pytest.fixture(autouse=True, params=["numba", "numpy"])
def kernels(request, monkeypatch):
    """The kernels in force for the test (the size rule of ``auto`` would pick numpy for most of them)."""
    monkeypatch.setenv("LMESIM_KERNELS", request.param)
    return request.param
