"""A non-editable install (pip install .) ships the examples and runs them from anywhere.

The wheel is built and installed by pip into a fresh virtual environment; the heavy
dependencies come from the development venv through a .pth path (so nothing is
downloaded), which does not carry the editable finder of the source tree.
"""

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_regular_install_lists_and_runs_the_shipped_examples(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", str(REPO)],
                   check=True, capture_output=True, text=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run([str(python), "-c", "import lmesim; print(lmesim.__file__)"], cwd=work, check=True,
                           capture_output=True, text=True).stdout
    assert str(venv) in where, where  # the installed copy, not the source tree
    cases = subprocess.run([str(venv / "bin" / "lmesim"), "cases"], cwd=work, check=True, capture_output=True,
                           text=True).stdout
    for name in ("conduction_plate", "lame_cylinder", "patch_test", "energy_split_power_law"):
        assert name in cases
    # the numpy kernels: a fresh install has no numba cache, and compiling it took 30 of this test's 45 s
    # (what is tested here is the packaging; the numba kernels are the same files either way)
    run = subprocess.run([str(venv / "bin" / "lmesim"), "run", "creep_norton_hoff_p265gh", "--out", "out",
                          "--no-progress"], cwd=work, capture_output=True, text=True,
                         env=os.environ | {"LMESIM_KERNELS": "numpy"})
    assert run.returncode == 0, run.stderr
    assert json.loads((work / "out" / "summary.json").read_text())["status"] == "completed"
