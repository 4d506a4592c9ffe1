"""The plot child process: the same PNGs as drawing in process, errors per plot, fallbacks, and the CLI using it."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from lmesim.core.outputs import PlotRequest
from lmesim.io.plot_worker import PlotWorker, draw_all
from tests.plate_case import plate_case


def _requests() -> list[PlotRequest]:
    t = np.linspace(0.0, 10.0, 40)
    history = np.column_stack([t, 300 + t, 300 + 0.5 * t])
    x, y = np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 0.5, 3))
    nodes = np.column_stack([x.ravel(), y.ravel()])
    quads = [(j * 5 + i, j * 5 + i + 1, (j + 1) * 5 + i) for j in range(2) for i in range(4)]
    quads += [(j * 5 + i + 1, (j + 1) * 5 + i + 1, (j + 1) * 5 + i) for j in range(2) for i in range(4)]
    return [PlotRequest("history.png", "history", {"columns": ["time_s", "T_K:a", "T_exact_K:a"],
                                                   "history": history, "ylabel": "T [K]", "title": "probes"}),
            PlotRequest("field.png", "field", {"nodes": nodes, "simplices": np.array(quads), "values": nodes[:, 0],
                                               "label": "T [K]", "title": "field"})]


def test_the_worker_draws_the_same_pngs_as_this_process(tmp_path):
    from lmesim.io.plots import render

    inline, child = tmp_path / "inline", tmp_path / "child"
    inline.mkdir()
    child.mkdir()
    for request in _requests():
        render(request, inline)
    worker = PlotWorker.start()
    assert worker is not None
    answers = worker.render([(r, str(child)) for r in _requests()])
    assert answers == [("history.png", None), ("field.png", None)]
    for name in ("history.png", "field.png"):
        assert (child / name).read_bytes() == (inline / name).read_bytes()


def test_a_plot_that_fails_is_reported_and_the_others_are_drawn(tmp_path):
    bad = PlotRequest("bad.png", "history", {"columns": ["time_s", "x"], "history": np.zeros(3),
                                             "ylabel": "x", "title": "bad"})  # 1D: no columns to index
    answers = PlotWorker.start().render([(bad, str(tmp_path)), (_requests()[0], str(tmp_path))])
    assert answers[0][0] == "bad.png" and answers[0][1] is not None
    assert answers[1] == ("history.png", None)
    assert (tmp_path / "history.png").is_file()
    # the same answers without the child, on several processes or in this one
    answers = draw_all([(bad, str(tmp_path)), (_requests()[1], str(tmp_path))])
    assert [a["error"] is None for a in answers] == [False, True]


def test_a_dead_worker_leaves_the_plots_to_the_caller(tmp_path):
    worker = PlotWorker.start()
    worker._proc.kill()
    assert worker.render([(r, str(tmp_path)) for r in _requests()]) is None


def test_an_unused_worker_exits_when_closed():
    worker = PlotWorker.start()
    proc = worker._proc
    worker.close()
    assert proc.poll() is not None
    worker.close()  # twice is harmless


def test_the_child_outlives_no_parent():
    """A parent killed before it hands over its plots closes the child's stdin: the child exits."""
    parent = subprocess.Popen([sys.executable, "-c", "import sys, time; from lmesim.io.plot_worker import PlotWorker; "
                               "w = PlotWorker.start(); print(w._proc.pid, flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    for _ in range(100):
        try:
            with open(f"/proc/{child}/stat") as f:
                if f.read().split()[2] == "Z":
                    break
        except FileNotFoundError:
            break
        time.sleep(0.1)
    else:
        raise AssertionError(f"plot child {child} still running 10 s after its parent died")


CLI = """
import sys
from lmesim.app.cli import main

code = main(["run", sys.argv[1], "--out", sys.argv[2], "--no-progress"])
print(code, "matplotlib" in sys.modules)
"""


def test_lmesim_run_draws_its_plots_in_the_child(tmp_path):
    case = tmp_path / "plate.toml"
    case.write_text(plate_case("child", probe_x=0.15, output="field_every = 5"))
    out = subprocess.run([sys.executable, "-c", CLI, str(case), str(tmp_path / "run")], check=True,
                         capture_output=True, text=True).stdout.splitlines()[-1].split()
    assert out == ["0", "False"]  # completed, and this process never imported matplotlib
    assert sorted(p.name for p in (tmp_path / "run" / "plots").glob("*.png")) == [
        "temperature_final.png", "temperature_history.png"]


def test_no_child_on_one_core(monkeypatch):
    """On one core the child's import would compete with the run: the parent draws."""
    monkeypatch.setattr("lmesim.io.plot_worker._cores", lambda: 1)
    assert PlotWorker.start() is None


def _group_alive(pgid: int) -> bool:
    import os

    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


KILLED_WHILE_DRAWING = """
import sys
import numpy as np
from lmesim.core.outputs import PlotRequest
from lmesim.io.plot_worker import PlotWorker

x, y = np.meshgrid(np.linspace(0, 1, 700), np.linspace(0, 1, 700))
nodes = np.column_stack([x.ravel(), y.ravel()])
i = (np.arange(699)[None, :] + 700 * np.arange(699)[:, None]).ravel()
tri = np.vstack([np.column_stack([i, i + 1, i + 700]), np.column_stack([i + 1, i + 401, i + 700])])
big = PlotRequest("big.png", "field", {"nodes": nodes, "simplices": tri, "values": nodes[:, 0], "label": "T",
                                       "title": "big"})
w = PlotWorker.start()
print(w._proc.pid, flush=True)
w.render([(big, sys.argv[1]), (big.__class__("big2.png", "field", big.args), sys.argv[1])])
"""


def test_a_parent_killed_while_the_child_draws_leaves_no_drawing_process_and_no_plot(tmp_path):
    import signal

    parent = subprocess.Popen([sys.executable, "-c", KILLED_WHILE_DRAWING, str(tmp_path)], stdout=subprocess.PIPE,
                              text=True)
    child = int(parent.stdout.readline())
    time.sleep(2.0)  # past the child's matplotlib import, inside drawing 2 x 976,000 triangles (5 s in all)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    for _ in range(50):
        if not _group_alive(child):
            break
        time.sleep(0.1)
    assert not _group_alive(child), "the plot child or a drawing process outlived its parent"
    assert not list(tmp_path.glob("*.png"))  # killed before the rename: no plot, at most a .partial


def test_a_plot_that_cannot_be_drawn_is_named_in_the_summary(tmp_path):
    import json
    import os

    case = tmp_path / "plate.toml"
    case.write_text(plate_case("badmpl", probe_x=0.15))
    env = dict(os.environ, MPLBACKEND="no-such-backend")
    res = subprocess.run([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out", str(tmp_path / "run"),
                          "--no-progress"], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert sorted(w.split(" not drawn")[0] for w in summary["warnings"]) == [
        "plot temperature_final.png", "plot temperature_history.png"]
    assert "Traceback" not in res.stderr


def test_the_child_ignores_modules_in_the_working_directory(tmp_path):
    (tmp_path / "json.py").write_text("raise ImportError('a json.py of the working directory')\n")
    (tmp_path / "pickle.py").write_text("raise ImportError('a pickle.py of the working directory')\n")
    out = tmp_path / "out"
    out.mkdir()
    code = ("import sys; sys.path.remove('') if '' in sys.path else None; "
            "from lmesim.io.plot_worker import PlotWorker; "
            "from tests.io.test_plot_worker import _requests; "
            f"print(PlotWorker.start().render([(r, {str(out)!r}) for r in _requests()]))")
    import os

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))  # no empty entry: that is the cwd
    res = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[('history.png', None), ('field.png', None)]"


def test_no_child_for_a_case_without_plots_or_a_case_that_will_be_refused(tmp_path, monkeypatch):
    from lmesim.app import runner

    started = []
    monkeypatch.setattr(runner.PlotWorker, "start", classmethod(lambda cls: started.append(1)))
    none = tmp_path / "none.toml"
    none.write_text(plate_case("none", output="plots = false"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[case\n")
    assert not runner._wants_plots(none, None) and not runner._wants_plots(bad, None)
    assert not runner._wants_plots(tmp_path / "missing.toml", None)
    some = tmp_path / "some.toml"
    some.write_text(plate_case("some"))
    assert runner._wants_plots(some, None) and not runner._wants_plots(some, {"output": {"plots": False}})
    assert runner._wants_plots(none, {"output": {"plots": True}})
    monkeypatch.delitem(sys.modules, "matplotlib", raising=False)  # as in a fresh lmesim run process
    runner.run_case(none, tmp_path / "out", progress=False, plot_process=True)
    assert started == []
    runner.run_case(some, tmp_path / "out2", {"output": {"plots": False}}, progress=False, plot_process=True)
    assert started == []
