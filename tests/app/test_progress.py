"""The progress bar: simulated time for adaptive steps (with dt and Newton iterations), steps otherwise."""

import io
from types import SimpleNamespace

from lmesim.analyses.base import Step
from lmesim.app import runner
from lmesim.app.examples import examples_dir


class _Adaptive:
    case = SimpleNamespace(name="fake")
    total_steps = 800  # an estimate that the bar must not use
    progress_span_s = 1e-3

    def progress_note(self, step):
        return f"dt = {step.state['dt']:.3g} s, {step.state['its']} Newton it."


def _recorded_bars(monkeypatch) -> tuple[io.StringIO, list]:
    """tqdm bars drawn into one stream at every update; returns (stream, the bars made)."""
    import tqdm

    stream = io.StringIO()
    made = []

    def bar(*args, **kw):
        made.append(tqdm.std.tqdm(*args, file=stream, mininterval=0, **kw))
        return made[-1]

    monkeypatch.setattr(tqdm, "tqdm", bar)
    return stream, made


def test_adaptive_bar_counts_simulated_time(monkeypatch):
    stream, made = _recorded_bars(monkeypatch)
    progress = runner._Progress(_Adaptive(), True)  # noqa: SLF001
    times = [0.0, 1e-4, 3e-4, 7e-4, 1e-3]
    for i, t in enumerate(times):
        progress.on_step(Step(i, t, {"dt": t - times[i - 1] if i else 0.0, "its": 3 + i}))
        made[0].refresh()
    assert made[0].total == 1e-3 and abs(made[0].n - 1e-3) < 1e-15
    text = stream.getvalue()
    assert "t = 0.001 / 0.001 s" in text and "7 Newton it." in text and "dt = 0.0003 s" in text
    progress.close()


def test_restarted_bar_starts_at_the_restart_time(monkeypatch):
    import tqdm

    made = []
    monkeypatch.setattr(tqdm, "tqdm", lambda *a, **kw: made.append(tqdm.std.tqdm(*a, file=io.StringIO(), **kw))
                        or made[-1])
    progress = runner._Progress(_Adaptive(), True, Step(5, 4e-4, {}))  # noqa: SLF001
    progress.on_step(Step(6, 6e-4, {"dt": 2e-4, "its": 2}))
    assert abs(made[0].n - 6e-4) < 1e-15
    progress.close()


def test_coupled_run_counts_simulated_time(tmp_path, capsys):
    summary = runner.run_case(examples_dir() / "taylor_bar.toml", tmp_path / "run", progress=True,
                              overrides={"geometry": {"divisions": [2, 6]}, "time": {"end_s": 0.5e-6}})
    assert summary["status"] == "completed"
    err = capsys.readouterr().err
    assert "t = 0 / 5e-07 s" in err  # (a short run ends before tqdm's next refresh)


def test_adaptive_bar_shows_no_remaining_time_before_a_few_steps(monkeypatch):
    """The first steps of a first run carry a minute of kernel compilation: no ETA from them."""
    stream, made = _recorded_bars(monkeypatch)
    progress = runner._Progress(_Adaptive(), True)  # noqa: SLF001
    marks = []
    for i, t in enumerate([0.0, 1e-4, 2e-4, 3e-4, 4e-4]):
        progress.on_step(Step(i, t, {"dt": 1e-4, "its": 3}))
        made[0].refresh()
        marks.append(stream.getvalue().rsplit("\r", 1)[-1])
    assert all("<" not in m for m in marks[:3])  # steps 1 and 2: elapsed only
    assert "<" in marks[-1]  # from the third step on: elapsed<remaining
    progress.close()
