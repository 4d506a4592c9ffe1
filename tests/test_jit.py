"""Deferred numba kernels, the kernel choice, and small runs that never import numba (issue 9)."""

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from lmesim.core import jit
from lmesim.core.errors import InputError
from tests.plate_case import plate_case

IMPORT_ALL = """
import sys
from lmesim.analyses import elastic, material_point, thermal, thermomechanical
from lmesim.app import runner
import lmesim.basis.kernels, lmesim.assembly.scatter, lmesim.materials.update, lmesim.basis.fastexp
print("numba" in sys.modules, "llvmlite" in sys.modules)
"""

RUN = """
import sys
import lmesim
from lmesim.core.jit import numba_loaded

summary = lmesim.run_case(sys.argv[1], sys.argv[2], {"output": {"plots": False, "field_every": 0}},
                          progress=False)
print(summary["status"], "numba" in sys.modules, numba_loaded())
"""


def _env(**values):
    env = {k: v for k, v in os.environ.items() if k != "LMESIM_KERNELS"}
    env.update(values)
    return env


def test_importing_every_analysis_and_kernel_module_loads_no_numba():
    out = subprocess.run([sys.executable, "-c", IMPORT_ALL], check=True, capture_output=True, text=True, env=_env())
    assert out.stdout.split() == ["False", "False"]


def _history(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("example", ["conduction_plate", "lame_cylinder"])
def test_a_small_run_needs_no_numba_and_matches_the_numba_kernels(tmp_path, example):
    """The shipped thermal and elastic examples, full size: the numpy twins give the numba kernels' results."""
    from lmesim.app.examples import examples_dir

    case = examples_dir() / f"{example}.toml"
    runs = {}
    for kernels in ("", "numba"):
        out = tmp_path / (kernels or "auto")
        res = subprocess.run([sys.executable, "-c", RUN, str(case), str(out)], capture_output=True, text=True,
                             env=_env(**({"LMESIM_KERNELS": kernels} if kernels else {})))
        assert res.returncode == 0, res.stderr
        runs[kernels or "auto"] = (res.stdout.split(), out)
    assert runs["auto"][0] == ["completed", "False", "False"]  # small: numba never imported
    assert runs["numba"][0] == ["completed", "True", "True"]
    header, auto = _history(runs["auto"][1] / "history.csv")
    assert _history(runs["numba"][1] / "history.csv")[0] == header
    numba = _history(runs["numba"][1] / "history.csv")[1]
    # round-off against each quantity's scale (u_z ~ 0 by symmetry is noise on u_r's scale), and
    # history.csv's 10 significant digits
    units = [name.split(":")[0].rsplit("_", 1)[-1] for name in header]
    peak = {u: max(np.abs(numba[:, j]).max() for j in range(len(units)) if units[j] == u) for u in units}
    scale = np.array([peak[u] for u in units]) + 1e-300
    assert np.all(np.abs(auto - numba) <= 1e-9 * scale), np.abs(auto - numba).max(axis=0) / scale
    metrics = [json.loads((runs[k][1] / "summary.json").read_text())["metrics"] for k in ("auto", "numba")]
    assert metrics[0].keys() == metrics[1].keys() and metrics[0]
    for key, value in metrics[1].items():
        if key.startswith("reaction_") and abs(value) < 1e-6:  # zero but for round-off noise (nN): both
            assert abs(metrics[0][key]) < 1e-6, key
        elif isinstance(value, float):
            assert metrics[0][key] == pytest.approx(value, rel=1e-9, abs=1e-300), key


def test_a_deferred_kernel_loads_numba_and_swaps_itself_into_the_modules():
    from lmesim.basis import kernels
    from lmesim.basis.fastexp import exp_array

    x = np.array([-1.0, -0.5, 0.0])
    assert np.allclose(exp_array(x), np.exp(x), rtol=1e-15)  # a held deferred kernel forwards its calls
    assert jit.numba_loaded()
    import numba

    from lmesim.basis import fastexp

    assert isinstance(fastexp.exp_array, numba.core.registry.CPUDispatcher)
    assert isinstance(kernels._point_2d, numba.core.registry.CPUDispatcher)  # called by kernels: swapped too
    assert kernels.prange is numba.prange and jit.prange is numba.prange
    assert exp_array.py_func is fastexp.exp_array.py_func
    assert isinstance(jit.njit(cache=False)(lambda v: v + 1), numba.core.registry.CPUDispatcher)  # after: direct


def test_deferred_kernels_before_numba_is_loaded():
    code = """
import sys
from lmesim.core import jit

@jit.njit
def plain(x):
    return x * 2.0

@jit.njit(cache=False, fastmath=True)
def tuned(x):
    s = 0.0
    for i in jit.prange(x.shape[0]):
        s += x[i]
    return s

print(repr(plain).endswith("(not loaded yet)>"), plain.__name__, "numba" in sys.modules)
import numpy as np
print(plain(3.0), tuned(np.ones(4)), "numba" in sys.modules, type(plain.compiled).__name__)
try:
    jit.njit("float64(float64)")
except TypeError as exc:
    print("TypeError")
"""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         env=_env()).stdout.split()
    assert out == ["True", "plain", "False", "6.0", "4.0", "True", "CPUDispatcher", "TypeError"]


def test_the_kernel_choice(monkeypatch):
    monkeypatch.delenv("LMESIM_KERNELS", raising=False)
    assert not jit.use_numba(jit.SMALL_PAIRS - 1) and jit.use_numba(jit.SMALL_PAIRS)
    assert jit.use_numba(10, small=5) and not jit.use_numba(4, small=5)
    with jit.kernel_policy("numba"):
        assert jit.use_numba(1)
        with jit.kernel_policy("numpy"):
            assert not jit.use_numba(10**9)
        assert jit.use_numba(1)
    assert not jit.use_numba(1)
    monkeypatch.setenv("LMESIM_KERNELS", "numpy")
    with jit.kernel_policy("numba"):
        assert not jit.use_numba(10**9)  # the environment overrides the policy
    with pytest.raises(ValueError, match="kernel policy 'fast'"):
        with jit.kernel_policy("fast"):
            pass


@pytest.mark.parametrize("bad", ["fast", "NaN", "1", "numba,numpy", "GPU"])
def test_a_bad_kernels_variable_is_an_input_error(monkeypatch, bad):
    monkeypatch.setenv("LMESIM_KERNELS", bad)
    with pytest.raises(InputError, match=f"LMESIM_KERNELS = {bad!r} must be one of auto, numba, numpy"):
        jit.use_numba(1)


@pytest.mark.parametrize("value", ["", "  ", "auto", " AUTO "])
def test_kernels_auto_or_blank_leaves_the_choice_to_the_policy(monkeypatch, value):
    monkeypatch.setenv("LMESIM_KERNELS", value)
    assert not jit.use_numba(1)
    with jit.kernel_policy("numba"):
        assert jit.use_numba(1)  # an explicit auto does not take the coupled analysis off numba


def test_a_bad_kernels_variable_stops_lmesim_run_with_one_line(tmp_path):
    case = tmp_path / "plate.toml"
    case.write_text(plate_case("bad"))
    res = subprocess.run([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out", str(tmp_path / "out"),
                          "--no-progress"], capture_output=True, text=True, env=_env(LMESIM_KERNELS="gpu"))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "lmesim: error: environment variable LMESIM_KERNELS = 'gpu' must be one of auto, numba, numpy"]
    assert not (tmp_path / "out").exists()


def test_the_coupled_analysis_prepares_with_numba(monkeypatch):
    from lmesim.app.examples import examples_dir
    from lmesim.app.runner import prepare
    from lmesim.io.case import load_case

    monkeypatch.delenv("LMESIM_KERNELS", raising=False)
    coupled = prepare(load_case(examples_dir() / "convection_necking_coarse.toml"))
    assert coupled.body.pattern.compiled  # small, but scattered at every Newton iteration
    assert not jit.use_numba(coupled.bb.sf.indices.size)  # auto alone would have chosen the twins
