"""The plot child process: the same PNGs as drawing in process, errors per plot, fallbacks, and the CLI using it."""

import subprocess
import sys
import time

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
