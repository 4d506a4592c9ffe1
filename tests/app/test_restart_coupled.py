"""A coupled (thermomechanical) run killed with SIGKILL and restarted reaches the uninterrupted results.

A short copper bar hits the rigid wall at 60 m/s (implicit dynamics, plastic at the face,
adaptive steps allowed to grow, heat of plastic flow): killed after its first checkpoint,
then ``lmesim run CASE --out DIR --restart``; history.csv and the metrics equal those of
an uninterrupted run to round-off (rtol 1e-10), with Newton and with kept factors
(``solver.reuse_tangent``). The checkpoint carries the unknowns,
velocities, accelerations, material-point state, the energy sums and the next step size.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lmesim.app.cli import main
from lmesim.io.checkpoint import checkpoint_paths

CASE = """
[case]
name = "restartable_impact"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.0032
length_m = 0.02
divisions = [3, 16]
points_per_simplex = 1

[basis]
gamma = 1.0

[material]
preset = "copper_taylor_bar"

[dynamics]
mode = "dynamic"

[thermal]
conduction = false

[initial]
velocity_m_s = [0.0, -60.0]

[time]
end_s = 16e-6
dt_s = 0.25e-6
dt_max_s = 0.5e-6

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[probe]]
name = "top"
point = [0.0, 0.02]

[output]
field_every = 0
plots = false

[checkpoint]
every_steps = 10
every_wall_s = 0.0
"""

STARTUP_S = 60.0


def _history(out: Path) -> tuple[list[str], np.ndarray]:
    with open(out / "history.csv") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


@pytest.mark.parametrize("solver", ["", "[solver]\nreuse_tangent = true\n"], ids=["default", "kept_tangent"])
def test_sigkill_then_restart_gives_the_uninterrupted_results(tmp_path, solver):
    """With kept factors too (modified Newton iterations across steps): a checkpoint drops the
    factor, so the run and the restart both start the next step from a fresh tangent."""
    case = tmp_path / "case.toml"
    case.write_text(CASE + solver)
    ref = tmp_path / "reference"
    assert main(["run", str(case), "--out", str(ref), "--no-progress"]) == 0
    killed = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out", str(killed),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + STARTUP_S
        while not checkpoint_paths(killed):
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                _, err = proc.communicate()
                pytest.fail(f"no checkpoint within {STARTUP_S} s (rc {proc.returncode}): {err[-2000:]}")
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "summary.json").exists(), "the run finished before it was killed: make CASE longer"

    assert main(["run", str(case), "--out", str(killed), "--restart", "--no-progress"]) == 0
    ref_summary = json.loads((ref / "summary.json").read_text())
    new_summary = json.loads((killed / "summary.json").read_text())
    assert new_summary["status"] == "completed" and new_summary.get("restarted_from")
    head_ref, h_ref = _history(ref)
    head_new, h_new = _history(killed)
    assert head_new == head_ref
    assert h_new.shape == h_ref.shape
    assert h_ref[:, head_ref.index("eq_plastic_strain_max")].max() > 0.01  # plastic: the points' state matters
    scale = np.maximum(np.abs(h_ref).max(axis=0), 1e-300)
    np.testing.assert_allclose(h_new / scale, h_ref / scale, rtol=0, atol=1e-10)
    for k, v in ref_summary["metrics"].items():
        assert new_summary["metrics"][k] == pytest.approx(v, rel=1e-10, abs=1e-300), k
    for k, v in ref_summary["energy_balance"].items():
        assert new_summary["energy_balance"][k] == pytest.approx(v, rel=1e-10, abs=1e-12 * abs(v) + 1e-300), k
