"""A run loads matplotlib only when it draws plots, and never meshio or tqdm it does not use (issue 9, item 5)."""

import subprocess
import sys

import pytest

from tests.plate_case import plate_case

CASE = plate_case("lazy", probe_x=0.15, output="field_every = 5\nplots = {plots}")

RUN = """
import sys
import lmesim

summary = lmesim.run_case(sys.argv[1], sys.argv[2], progress=False)
assert summary["status"] == "completed", summary
print(",".join(m for m in ("matplotlib", "meshio", "tqdm") if m in sys.modules))
"""


@pytest.mark.parametrize("plots, loaded", [("false", ""), ("true", "matplotlib")])
def test_a_run_imports_matplotlib_only_to_draw_plots(tmp_path, plots, loaded):
    case = tmp_path / "lazy.toml"
    case.write_text(CASE.format(plots=plots))
    out = subprocess.run([sys.executable, "-c", RUN, str(case), str(tmp_path / "run")], check=True,
                         capture_output=True, text=True).stdout.strip()
    assert out == loaded
    assert len(list((tmp_path / "run" / "fields").glob("points_*.vtu"))) == 3  # frames written without meshio
    assert len(list((tmp_path / "run" / "plots").glob("*.png"))) == (2 if plots == "true" else 0)
