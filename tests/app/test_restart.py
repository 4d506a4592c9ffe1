"""Checkpoints and ``lmesim run CASE --out DIR --restart`` (docs/outputs.md, docs/architecture.md).

* A thermal_transient run killed with SIGKILL after its first checkpoint, then restarted,
  gives the same history.csv, frames and metrics as an uninterrupted run.
* A run stopped by SIGINT writes a last checkpoint at the step it stopped at and restarts
  from there to the same results.
* Refused in one line with exit code 2, the run directory left as it was: a checkpoint of
  another case, a corrupt or truncated one, one of another lmesim version, a directory
  without a checkpoint, a completed run, an analysis that cannot restart.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import lmesim
from lmesim.app.cli import main
from lmesim.io.checkpoint import checkpoint_paths, read_checkpoint

#: 6000 cheap steps (a few seconds); frames every 300 steps, checkpoints every 1000 steps.
CASE = """
[case]
name = "restartable"
analysis = "thermal_transient"

[geometry]
shape = "rectangle"
origin_m = [0.0, 0.0]
size_m = [0.3, 0.1]
divisions = [6, 2]

[material]
density_kg_m3 = 7850.0
conductivity_W_mK = 46.0
heat_capacity_J_kgK = 500.0

[[bc]]
type = "temperature"
region = "x_min"
value_K = 793.15

[[bc]]
type = "convection"
region = "x_max"
h_W_m2K = 10.0
air_temperature_K = 293.15

[time]
end_s = 6000.0
dt_s = 1.0

[[probe]]
name = "mid"
point = [0.05, 0.05]

[reference]
solution = "slab_step"
length_m = 0.3
initial_K = 293.15
imposed_K = 793.15

[output]
field_every = 300
plots = false

[checkpoint]
every_steps = 1000
every_wall_s = 0.0
"""

STARTUP_S = 30.0  # bounded wait for the first checkpoint (imports, numba cache, basis, 1000 steps)
STOP_S = 20.0


def _cli(case: Path, out: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out", str(out),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _wait_for(proc: subprocess.Popen, ready, what: str) -> None:
    deadline = time.monotonic() + STARTUP_S
    while not ready():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            _, err = proc.communicate()
            pytest.fail(f"no {what} within {STARTUP_S} s (rc {proc.returncode}): {err[-2000:]}")
        time.sleep(0.01)


def _rows(history: Path) -> int:
    try:
        return len(history.read_text().splitlines()) - 1
    except FileNotFoundError:
        return 0


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _assert_one_line(err: str, *names: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for name in names:
        assert name in lines[0], f"{name!r} not named in: {lines[0]}"
    return lines[0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """The case, an uninterrupted run of it, and a run of it killed (SIGKILL) after its first checkpoint."""
    root = tmp_path_factory.mktemp("restart")
    case = root / "case.toml"
    case.write_text(CASE)
    ref = root / "reference"
    assert main(["run", str(case), "--out", str(ref), "--no-progress"]) == 0
    killed = root / "killed"
    proc = _cli(case, killed)
    try:
        _wait_for(proc, lambda: checkpoint_paths(killed), "checkpoint")
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=STOP_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "summary.json").exists(), "the run finished before it was killed: make CASE longer"
    return {"root": root, "case": case, "reference": ref, "killed": killed}


@pytest.fixture
def killed(runs, tmp_path) -> tuple[Path, Path]:
    """A private copy of the case and of the killed run directory: (case, out)."""
    case = tmp_path / "case.toml"
    shutil.copy(runs["case"], case)
    out = tmp_path / "out"
    shutil.copytree(runs["killed"], out)
    return case, out


def _assert_same_results(out: Path, ref: Path) -> dict:
    summary, expected = (json.loads((d / "summary.json").read_text()) for d in (out, ref))
    assert summary["status"] == "completed", summary["message"]
    assert summary["steps"] == expected["steps"] and summary["end_time_s"] == expected["end_time_s"]
    got = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)
    want = np.loadtxt(ref / "history.csv", delimiter=",", skiprows=1)
    assert got.shape == want.shape == (expected["steps"] + 1, 5)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0.0)
    assert (out / "history.csv").read_text().splitlines()[0] == (ref / "history.csv").read_text().splitlines()[0]
    raw = (out / "history.csv").read_bytes()
    assert raw.count(b"\n") == raw.count(b"\r\n") == expected["steps"] + 2  # one line ending, as without a restart
    assert summary["metrics"].keys() == expected["metrics"].keys()
    for name, value in expected["metrics"].items():
        assert summary["metrics"][name] == pytest.approx(value, rel=1e-12, abs=1e-12), name
    # the same frames: those after the checkpoint were dropped and written again
    assert summary["frames"] == expected["frames"]
    fields = sorted(p.name for p in (out / "fields").iterdir())
    assert fields == sorted(p.name for p in (ref / "fields").iterdir())
    for series in ("nodes.pvd", "points.pvd"):
        assert (out / "fields" / series).read_text() == (ref / "fields" / series).read_text()
    return summary


def test_sigkill_then_restart_gives_the_uninterrupted_results(runs, killed, capsys):
    case, out = killed
    rows_when_killed = _rows(out / "history.csv")
    first = checkpoint_paths(out)[-1]
    step = read_checkpoint(first).step
    assert step >= 1000 and rows_when_killed >= step + 1
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 0, capsys.readouterr().err
    summary = _assert_same_results(out, runs["reference"])
    assert summary["restarted_from"]["step"] == step
    assert summary["restarted_from"]["time_s"] == pytest.approx(float(step))
    assert summary["restarted_from"]["checkpoint"] == first.name
    assert json.loads((runs["reference"] / "summary.json").read_text())["restarted_from"] is None
    # keep = 2 (the default): the two newest
    assert [p.name for p in checkpoint_paths(out)] == ["checkpoint_00005000.npz", "checkpoint_00006000.npz"]


def test_sigint_writes_a_last_checkpoint_and_the_restart_completes(runs, tmp_path, capsys):
    case = tmp_path / "case.toml"
    # checkpoints by count never come due: the one written is the interrupt's own
    case.write_text(CASE.replace("every_steps = 1000", "every_steps = 100000"))
    out = tmp_path / "out"
    proc = _cli(case, out)
    try:
        _wait_for(proc, lambda: _rows(out / "history.csv") > 400, "history rows")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=STOP_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    stopped = json.loads((out / "summary.json").read_text())
    assert stopped["status"] == "interrupted" and 0 < stopped["steps"] < 6000
    paths = checkpoint_paths(out)
    assert [read_checkpoint(p).step for p in paths] == [stopped["steps"]]
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 0, capsys.readouterr().err
    summary = _assert_same_results(out, runs["reference"])
    assert summary["restarted_from"]["step"] == stopped["steps"]


def test_a_checkpoint_of_another_case_is_refused(killed, capsys):
    case, out = killed
    case.write_text(case.read_text().replace("conductivity_W_mK = 46.0", "conductivity_W_mK = 45.0"))
    before = _snapshot(out)
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, str(checkpoint_paths(out)[-1]), "another case", "without --restart")
    assert _snapshot(out) == before


def test_comments_and_checkpoint_settings_do_not_change_the_case(runs, killed, capsys):
    """What is hashed is what affects the results: a comment or the checkpoint interval may change."""
    case, out = killed
    case.write_text("# restarted after a crash\n" + case.read_text().replace("every_steps = 1000", "every_steps = 700"))
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 0, capsys.readouterr().err
    _assert_same_results(out, runs["reference"])


@pytest.mark.parametrize("damage", ["truncated", "flipped", "garbage", "empty"])
def test_a_corrupt_checkpoint_is_refused(killed, capsys, damage):
    case, out = killed
    path = checkpoint_paths(out)[-1]
    data = path.read_bytes()
    if damage == "truncated":
        data = data[: len(data) // 2]
    elif damage == "flipped":  # inside the temperature array: only the zip CRC can tell
        i = len(data) // 2
        data = data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:]
    elif damage == "garbage":
        data = b"not a checkpoint\n" * 20
    else:
        data = b""
    path.write_bytes(data)
    before = _snapshot(out)
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, str(path), "corrupt")
    assert _snapshot(out) == before


def test_a_corrupt_newest_checkpoint_names_the_previous_one(killed, capsys):
    case, out = killed
    older = checkpoint_paths(out)[-1]
    newer = out / "checkpoint_99999999.npz"
    newer.write_bytes(older.read_bytes()[:100])
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, str(newer), "corrupt", older.name)


def test_a_checkpoint_of_another_version_is_refused(killed, capsys, monkeypatch):
    import lmesim.io.checkpoint as checkpoint

    case, out = killed
    monkeypatch.setattr(checkpoint, "__version__", "99.0.0")
    before = _snapshot(out)
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, "99.0.0", lmesim.__version__)
    assert _snapshot(out) == before


@pytest.mark.parametrize("where", ["missing", "empty", "no_checkpoint"])
def test_restart_without_a_checkpoint_is_refused(killed, tmp_path, capsys, where):
    case, out = killed
    target = tmp_path / "elsewhere"
    if where == "empty":
        target.mkdir()
    elif where == "no_checkpoint":
        target = out
        for path in checkpoint_paths(out):
            path.unlink()
    assert main(["run", str(case), "--out", str(target), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, f"no checkpoint in {target}", "run without --restart")
    assert where != "missing" or not target.exists()


def test_restart_of_a_completed_run_is_refused(runs, tmp_path, capsys):
    out = tmp_path / "done"
    shutil.copytree(runs["reference"], out)
    assert main(["run", str(runs["case"]), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, str(out), "completed")


def test_restart_with_a_cut_history_is_refused(killed, capsys):
    case, out = killed
    lines = (out / "history.csv").read_text().splitlines()
    (out / "history.csv").write_text("\n".join(lines[:10]) + "\n")
    before = _snapshot(out)
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, "history.csv", "fewer than")
    assert _snapshot(out) == before


STEADY = """
[case]
name = "bar"
analysis = "thermal_steady"

[geometry]
shape = "segment"
origin_m = [0.0]
size_m = [1.0]
divisions = [8]

[material]
conductivity_W_mK = 46.0

[[bc]]
type = "temperature"
region = "x_min"
value_K = 400.0

[[bc]]
type = "temperature"
region = "x_max"
value_K = 300.0
"""


def test_restart_of_an_analysis_without_support_is_refused(tmp_path, capsys):
    case = tmp_path / "steady.toml"
    case.write_text(STEADY)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 0
    before = _snapshot(out)
    assert main(["run", str(case), "--out", str(out), "--no-progress", "--restart"]) == 2
    _assert_one_line(capsys.readouterr().err, str(case), "thermal_steady", "cannot be restarted")
    assert _snapshot(out) == before


def test_a_run_without_restart_replaces_the_checkpoints(killed, capsys):
    case, out = killed
    case.write_text(case.read_text().replace("every_steps = 1000", "every_steps = 0"))
    (out / "notes.txt").write_text("mine\n")
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 0, capsys.readouterr().err
    assert checkpoint_paths(out) == []
    assert (out / "notes.txt").read_text() == "mine\n"
    assert json.loads((out / "summary.json").read_text())["restarted_from"] is None
