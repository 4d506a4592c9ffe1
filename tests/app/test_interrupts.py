"""Interrupts and solver failures keep what was computed.

* SIGINT (Ctrl-C) or SIGTERM during ``lmesim run`` stops between steps: exit code 130,
  ``summary.json`` status ``interrupted``, the history rows so far kept, no traceback.
* A solver failure ends with exit code 1 and ``summary.json`` status ``failed`` whose
  message says what is wrong (the free rigid mode, the undetermined temperature level)
  and when; the results so far are kept.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lmesim.app.cli import main
from tests.plate_case import plate_case

#: A transient case of many small, cheap steps: it runs for minutes unless interrupted.
LONG_TRANSIENT = plate_case("long", end_s=200000.0, dt_s=1.0, probe_x=0.05,
                            output="field_every = 20000\nplots = true")

STARTUP_S = 15.0  # bounded wait for the first history rows (imports, numba cache, basis)
STOP_S = 10.0  # bounded wait for the run to stop after the signal


def _rows(history: Path) -> list[str]:
    try:
        return history.read_text().splitlines()[1:]
    except FileNotFoundError:
        return []


def _interrupt(tmp_path: Path, sig: signal.Signals) -> tuple[int, str, Path]:
    case = tmp_path / "long.toml"
    case.write_text(LONG_TRANSIENT)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out", str(out),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + STARTUP_S
        while not _rows(out / "history.csv"):
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                _, err = proc.communicate()
                pytest.fail(f"no history rows within {STARTUP_S} s (rc {proc.returncode}): {err[-2000:]}")
            time.sleep(0.05)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=STOP_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, err, out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_stops_the_run_and_keeps_the_results(tmp_path, sig):
    code, err, out = _interrupt(tmp_path, sig)
    assert code == 130, err
    assert "Traceback" not in err
    assert "interrupted" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert sig.name in summary["message"] and "results kept: up to step" in summary["message"]
    assert 0 < summary["steps"] < 200000 and summary["end_time_s"] is None
    rows = _rows(out / "history.csv")
    assert len(rows) == summary["steps"] + 1  # the initial state and every completed step
    assert (out / "history.csv").read_text().splitlines()[0] == "time_s,T_K:mid,T_max_K,T_min_K"
    last_time = float(rows[-1].split(",")[0])
    assert last_time == pytest.approx(summary["last_time_s"])
    # the state at the interruption is written as a last frame
    assert summary["frames"] >= 2 and (out / "fields" / "nodes.pvd").is_file()
    assert not (out / "summary.json.tmp").exists()


# -- solver failures ------------------------------------------------------------------------------
ELASTIC_TRACTIONS_ONLY = """
[case]
name = "floating"
analysis = "elastic_static"

[geometry]
shape = "rectangle"
origin_m = [0.0, 0.0]
size_m = [0.3, 0.1]
divisions = [6, 2]

[material]
young_Pa = 200.0e9
poisson = 0.3

[[bc]]
type = "traction"
region = "x_min"
x_Pa = -1.0e6

[[bc]]
type = "traction"
region = "x_max"
x_Pa = 1.0e6

[[probe]]
name = "tip"
point = [0.3, 0.05]
"""

STEADY_FLUXES_ONLY = """
[case]
name = "insulated"
analysis = "thermal_steady"

[geometry]
shape = "segment"
origin_m = [0.0]
size_m = [1.0]
divisions = [8]

[material]
conductivity_W_mK = 46.0

[[bc]]
type = "heat_flux"
region = "x_min"
value_W_m2 = 100.0

[[bc]]
type = "heat_flux"
region = "x_max"
value_W_m2 = -100.0

[[probe]]
name = "middle"
point = [0.5]
"""

POINT_OVERLOADED = """
[case]
name = "overload"
analysis = "material_point"

[material]
preset = "mild_steel_power_law"

[loading]
path = "uniaxial_stress"
stress_Pa = {times_s = [0.0, 0.01], values = [0.0, 5.0e9]}

[time]
end_s = 0.01
dt_s = 1.0e-3
"""


@pytest.mark.parametrize("text, expected", [
    (ELASTIC_TRACTIONS_ONLY, ("rigid translation along x", "rigid translation along y", "rigid rotation")),
    (STEADY_FLUXES_ONLY, ("temperature level",)),
], ids=["elastic_tractions_only", "steady_fluxes_only"])
def test_undetermined_problem_fails_with_exit_1_and_names_the_free_mode(tmp_path, capsys, text, expected):
    case = tmp_path / "case.toml"
    case.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "failed" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    for words in expected:
        assert words in summary["message"], summary["message"]
        assert words in err
    assert "before the first step" in summary["message"]
    assert (out / "history.csv").read_text().splitlines()[0].startswith("time_s,")
    # the summary still describes the case and the discretisation
    assert summary["n_nodes"] > 0 and summary["case"] == case.read_text().split('"')[1]


def test_failure_part_way_keeps_the_steps_computed(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(POINT_OVERLOADED)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["steps"] > 0
    # a stress beyond the material: the driver's line search finds no admissible point (the update fails at
    # every trial) down to its smallest sub-step, and says where
    message = summary["message"]
    assert "update fails" in message and "the smallest" in message and "results kept: up to step" in message
    rows = (out / "history.csv").read_text().splitlines()[1:]
    assert len(rows) == summary["steps"] + 1
    assert (out / "fields" / "points.pvd").is_file()


# -- signals at awkward moments, in process ------------------------------------------------------
SHORT_TRANSIENT = LONG_TRANSIENT.replace("end_s = 200000.0", "end_s = 10.0").replace("field_every = 20000",
                                                                                    "field_every = 0")


def _prepared(tmp_path: Path):
    from lmesim.app.runner import prepare
    from lmesim.io.case import load_case

    case = tmp_path / "short.toml"
    case.write_text(SHORT_TRANSIENT)
    return prepare(load_case(case))


def test_a_second_signal_while_the_outputs_are_written_still_writes_the_summary(tmp_path):
    from lmesim.app.runner import execute

    analysis = _prepared(tmp_path)
    row = analysis.history_row
    plots = analysis.plots

    def history_row(step):
        if step.index == 3:
            os.kill(os.getpid(), signal.SIGTERM)
        return row(step)

    def second_signal(history, last):
        os.kill(os.getpid(), signal.SIGINT)
        return plots(history, last)

    analysis.history_row = history_row
    analysis.plots = second_signal
    summary = execute(analysis, tmp_path / "out", progress=False)
    assert summary["status"] == "interrupted" and summary["steps"] == 3
    assert "stopped by SIGTERM" in summary["message"] and "while writing the outputs" in summary["message"]
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["status"] == "interrupted"
    assert len(_rows(tmp_path / "out" / "history.csv")) == 4


def test_a_signal_after_the_last_step_marks_the_run_interrupted(tmp_path):
    from lmesim.app.runner import execute

    analysis = _prepared(tmp_path)
    plots = analysis.plots

    def signal_in_plots(history, last):
        os.kill(os.getpid(), signal.SIGINT)
        return plots(history, last)

    analysis.plots = signal_in_plots
    summary = execute(analysis, tmp_path / "out", progress=False)
    assert summary["status"] == "interrupted" and summary["steps"] == 10
    assert "after the last step" in summary["message"]
    assert list((tmp_path / "out" / "plots").glob("*.png"))  # one signal: the outputs are finished


def test_handlers_are_restored_after_a_run(tmp_path):
    from lmesim.app.runner import execute

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    execute(_prepared(tmp_path), tmp_path / "out", progress=False)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert main(["check", str(tmp_path / "short.toml")]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
