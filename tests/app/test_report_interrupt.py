"""A validation script stops on a run stopped by a signal (exit 130) instead of going on to its next run
and writing a report of partial runs; a completed or failed run goes on."""

from __future__ import annotations

import pytest

import lmesim.app.runner as runner
from lmesim.app.report import run_for_report, stop_if_interrupted


@pytest.mark.parametrize("status, stops", [("interrupted", True), ("completed", False), ("failed", False)])
def test_a_validation_run_stops_the_script_only_when_interrupted(monkeypatch, tmp_path, status, stops):
    calls = []

    def fake(path, out, *args, **kwargs):
        calls.append((path, out, args, kwargs))
        return {"status": status}

    monkeypatch.setattr(runner, "run_case", fake)
    if stops:
        with pytest.raises(SystemExit) as exit_:
            run_for_report("case.toml", tmp_path / "run", progress=False)
        assert exit_.value.code == 130
    else:
        assert run_for_report("case.toml", tmp_path / "run", {"x": 1}, progress=False) == {"status": status}
        assert calls[-1] == ("case.toml", tmp_path / "run", ({"x": 1},), {"progress": False})


def test_an_interrupted_validation_sweep_stops_the_script():
    stop_if_interrupted("completed", "sweep x")
    stop_if_interrupted("failed", "sweep x")
    with pytest.raises(SystemExit) as exit_:
        stop_if_interrupted("interrupted", "sweep x")
    assert exit_.value.code == 130


def test_a_script_interrupted_between_runs_exits_130_with_one_line(caplog):
    from lmesim.app.report import run_script

    def main():
        raise KeyboardInterrupt

    with pytest.raises(SystemExit) as exit_:
        run_script(main)
    assert exit_.value.code == 130
    assert "interrupted" in caplog.text
    with pytest.raises(SystemExit) as exit_:
        run_script(lambda: 0)
    assert exit_.value.code == 0


def test_sigterm_to_a_validation_script_between_runs_exits_130(tmp_path):
    """The reviewer's case: SIGTERM while python -m lmesim.app.validate computes figure 3.2 (no run going)
    killed it by the signal (-15); now exit code 130, no traceback, no report."""
    import signal
    import subprocess
    import sys
    import time

    report = tmp_path / "report.md"
    proc = subprocess.Popen([sys.executable, "-m", "lmesim.app.validate", "--out", str(tmp_path / "v"), "--report",
                             str(report)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # its first log line: past the imports, the handler installed
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    err = first + err
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and not report.exists()
