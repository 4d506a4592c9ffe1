"""The library layers load without the application's heavy imports, and plots leave matplotlib alone."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["lmesim", "lmesim.basis.body", "lmesim.solvers.thermal", "lmesim.materials",
                                    "lmesim.io.case"])
def test_no_plotting_mesh_io_or_progress_bar_on_import(module):
    code = (f"import sys, {module}; print(','.join(m for m in ('matplotlib', 'meshio', 'tqdm') "
            "if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.strip()
    assert loaded == "", f"import {module} loaded {loaded}"


def test_drawing_a_plot_does_not_switch_the_callers_backend(tmp_path):
    code = f"""
import matplotlib
matplotlib.use("svg")
import numpy as np
from lmesim.core.outputs import PlotRequest
from lmesim.io.plots import render
render(PlotRequest("h.png", "history", {{"columns": ["time_s", "a$b"], "history": np.ones((3, 2)),
                                         "ylabel": "y", "title": "name with $ signs $x"}}), {str(tmp_path)!r})
print(matplotlib.get_backend())
"""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.strip()
    assert out == "svg"
    assert (tmp_path / "h.png").stat().st_size > 1000
