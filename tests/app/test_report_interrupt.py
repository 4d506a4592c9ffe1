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
