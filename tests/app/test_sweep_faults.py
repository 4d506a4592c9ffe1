"""A sweep survives a killed worker and an interrupt, and refuses bad input in one line with nothing written."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil  # a dependency of dask.distributed
import pytest

from lmesim.app.cli import main
from tests.app.test_sweep import write_sweep

LMESIM = [sys.executable, "-m", "lmesim.app.cli"]
#: four variants of a few seconds each on two workers
FOUR = ("[[parameter]]\nname = \"impact_velocity_m_s\"\nkey = \"initial.velocity_m_s[1]\"\n"
        "values = [-150.0, -175.0, -200.0, -225.0]\n")


def _start(path: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([*LMESIM, "sweep", str(path), "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(predicate, timeout_s: float = 120.0) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(0.1)


def _running_variant(out: Path) -> bool:
    """A variant has started writing its history (its worker is inside run_case)."""
    return any((d / "history.csv").is_file() and not (d / "summary.json").exists()
               for d in (out / "variants").glob("v*"))


def _completed(out: Path) -> list[str]:
    return sorted(d.name for d in (out / "variants").glob("v*") if (d / "summary.json").is_file())


def _check_no_dir_looks_complete(out: Path) -> None:
    """A run directory with summary.json says completed only when it ran to its end."""
    for d in (out / "variants").glob("v*"):
        if (d / "summary.json").is_file():
            summary = json.loads((d / "summary.json").read_text())
            assert summary["status"] != "completed" or summary["end_time_s"] is not None, d


@pytest.mark.slow
def test_a_killed_worker_and_an_interrupt_lose_nothing_that_finished(tmp_path):
    """kill -9 of a worker while it runs a variant, then Ctrl-C, then a second start (one sweep process for
    both faults: about 25 s)."""
    path = write_sweep(tmp_path, body=FOUR)
    out = tmp_path / "out"
    proc = _start(path, out)
    try:
        _wait_for(lambda: _running_variant(out))
        workers = [p for p in psutil.Process(proc.pid).children(recursive=True)
                   if "multiprocessing" in " ".join(p.cmdline()) and "resource_tracker" not in " ".join(p.cmdline())]
        assert workers, "no worker process found"
        _wait_for(lambda: len(_completed(out)) >= 1)  # a finished variant whose result a dead worker held
        finished = {d: (out / "variants" / d / "summary.json").stat().st_mtime_ns for d in _completed(out)}
        os.kill(workers[0].pid, signal.SIGKILL)
        # the sweep goes on: a variant completes after the kill (the other worker's, or the rerun one)
        _wait_for(lambda: len(_completed(out)) > len(finished))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode in (130, 0, 1), err  # 0 or 1 when every variant had finished or was lost by then
    doc = json.loads((out / "sweep.json").read_text())
    statuses = [r["status"] for r in doc["records"]]
    assert doc["status"] == ("interrupted" if proc.returncode == 130 else "completed"), err
    assert set(statuses) <= {"completed", "lost", "not_run"}, statuses
    done = [r["variant"] for r in doc["records"] if r["status"] == "completed"]
    assert done and set(done) <= set(_completed(out))
    _check_no_dir_looks_complete(out)
    for d, mtime in finished.items():  # a variant finished before the kill is not run again
        assert (out / "variants" / d / "summary.json").stat().st_mtime_ns == mtime, d
    # a second start completes what was lost or not run, and reruns nothing that completed
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["status"] == "completed" and [r["status"] for r in doc["records"]] == ["completed"] * 4
    assert [r["variant"] for r in doc["records"] if r["reused"]] == done


def _param(**keys: str) -> str:
    body = {"name": '"p"', "key": '"initial.velocity_m_s[1]"', "values": "[-150.0]"} | keys
    return "[[parameter]]\n" + "".join(f"{k} = {v}\n" for k, v in body.items() if v is not None)


@pytest.mark.parametrize("body, sweep_keys, words", [
    (_param(key='"initial.velocity[1]"'), {}, ["variant v001", "initial.velocity", "did you mean"]),
    (_param(key='"materia.young_Pa"'), {}, ["variant v001", "materia.young_Pa", "unknown section"]),
    (_param(key='"bc[ram].z_m"'), {}, ["no [[bc]] named 'ram'"]),
    (_param(values='"abc"'), {}, ["values", "must be"]),
    (_param(values="[]"), {}, ["values", "must not be empty"]),
    (_param(values='["fast"]'), {}, ["variant v001", "must be"]),
    (_param(values="[nan]"), {}, ["[[parameter]] #1 values", "finite"]),
    (_param(values=None, range="{start = 1.0, stop = 2.0, count = 2000}"), {}, ["range count = 2000", "max_variants"]),
    (_param(values=None, range="{start = 1.0, stop = 2.0}"), {}, ["range", "count"]),
    (_param(values=None, scale="[1.0, 2.0]", key='"time.dt_min_s"'), {}, ["time.dt_min_s is not in the case file"]),
    (_param(values=None), {}, ["exactly one of values, range or scale"]),
    (_param(key=None), {}, ["needs key"]),
    (_param(factor="0.0"), {}, ["factor"]),
    ("", {}, ["no [[parameter]]"]),
    (_param(), {"constraints": '["upset_mm >> 2"]'}, ["constraints[0]", "METRIC OP NUMBER"]),
    (_param(), {"constraints": '["upset_mm > inf"]'}, ["finite"]),
    (_param(), {"max_variants": "-1"}, ["max_variants", "> 0"]),
    (_param(), {"case": '"nope.toml"'}, ["nope.toml"]),
    (_param(), {"combine": '"zip"'}, ["combine", "grid, list"]),
    (_param(), {"set": '["geometry.divisions=[0, 1]"]'}, ["variant v001", "[sweep] set[0] geometry.divisions"]),
    (_param() + "[dask]\nscheduler = \"tcp://127.0.0.1:9\"\nconnect_timeout_s = 1.0\n", {},
     ["tcp://127.0.0.1:9", "no Dask scheduler answers"]),
    (_param() + "[dask]\nworkers = -2\n", {}, ["[dask] workers"]),
    (_param() + "[cluster]\nkind = \"slurm\"\n", {}, ["[cluster]", "cores"]),
    (_param() + "[mystery]\n", {}, ["unknown section [mystery]"]),
    (_param(name='"status"'), {}, ["name 'status'", "reserved"]),
    (_param(name='"a,b"'), {}, ["name = 'a,b'", "a sweep.csv column"]),
    (_param() + "[[parameter]]\nname = \"q\"\nkey = \"initial.velocity_m_s[-1]\"\nvalues = [1.0]\n", {},
     ["parameter 'p' and parameter 'q' both set", "one key only"]),
    (_param() + "[[parameter]]\nname = \"q\"\nkey = \"initial.velocity_m_s\"\nvalues = [[0.0, 1.0]]\n", {},
     ["parameter 'p' and parameter 'q' both set"]),
    (_param(key='"bc[0].z_m"') + "[[parameter]]\nname = \"q\"\nkey = \"bc[0]\"\nvalues = [{z_m = 0.0}]\n", {},
     ["both set bc[0].z_m and bc[0]"]),
    (_param(values=None, range="{start = 1.0, stop = 2.0, count = 100000000}"), {},
     ["range count = 100000000", "max_variants = 1000"]),
    (_param(), {"case": '"nope"'}, ["[sweep] case = 'nope'", "no such case file"]),
    (_param(name='"final_length_mm"'), {}, ["name 'final_length_mm'", "column"]),
    (_param(key='"time.end_s"'), {}, ["varies time.end_s", "[sweep] set or --set also sets"]),
    (_param(key='"probe[top].point[0]"', values="[1.0]"), {}, ["variant v001 (p = 1): parameter 'p' = 1", "probe"]),
])
def test_bad_sweeps_fail_in_one_line_and_write_nothing(tmp_path, capsys, body, sweep_keys, words):
    path = write_sweep(tmp_path, body=body or "\n", **sweep_keys)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    for w in words:
        assert w in err, err
    assert not out.exists()


def test_bad_out_and_arguments(tmp_path, capsys):
    path = write_sweep(tmp_path)
    (tmp_path / "file").write_text("x")
    assert main(["sweep", str(path), "--out", str(tmp_path / "file" / "sub"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "is a file, not a directory" in err and err.count("\n") == 1, err
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "mine.txt").write_text("keep")
    for argv, word in ((["--out", str(tmp_path / "file")], "is a file"), (["--out", str(tmp_path / "busy")],
                                                                          "not an lmesim sweep directory"),
                       ([], "needs --out"), (["--out", str(tmp_path / "o"), "--max-variants", "0"], "--max-variants"),
                       (["--out", str(tmp_path / "o"), "--max-variants", "2"], "more than --max-variants = 2"),
                       (["--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"], "no Dask scheduler")):
        if "--scheduler" in argv:
            path = write_sweep(tmp_path, body=_param() + "[dask]\nconnect_timeout_s = 1.0\n")
        assert main(["sweep", str(path), *argv, "--no-progress"]) == 2, argv
        err = capsys.readouterr().err
        assert word in err and err.count("\n") == 1, err
    assert (tmp_path / "busy" / "mine.txt").read_text() == "keep"
    assert not (tmp_path / "o").exists()
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_verbose_dry_run_of_a_thermomechanical_sweep(tmp_path, capsys):
    path = write_sweep(tmp_path)
    assert main(["-v", "sweep", str(path), "--dry-run"]) == 0  # prepare() without a basis logs no summary_info
    assert "initial.velocity_m_s[1] = -150.0" in capsys.readouterr().out


def test_a_failed_variant_has_no_metrics_in_the_table(tmp_path):
    from lmesim.app.sweep import _record
    from lmesim.app.sweep_spec import load_sweep

    sweep = load_sweep(write_sweep(tmp_path), validate_cases=False)
    row = _record(sweep, sweep.variants[0], {"status": "failed", "message": "no convergence",
                                            "metrics": {"final_length_mm": 31.0}})
    assert row["final_length_mm"] is None and row["acceptable"] is False and row["message"] == "no convergence"
    row = _record(sweep, sweep.variants[0], {"status": "completed", "metrics": {"final_length_mm": 31.0,
                                                                               "max_eq_plastic_strain": 0.5}})
    assert row["final_length_mm"] == 31.0 and row["acceptable"] is True


def test_cluster_refuses_threads_per_worker_above_one(tmp_path, capsys):
    path = write_sweep(tmp_path, body=_param() + "[dask]\nthreads_per_worker = 2\n[cluster]\nkind = \"slurm\"\n"
                       "cores = 8\nmemory = \"16GB\"\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert ("threads_per_worker = 2" in err or "dask-jobqueue" in err) and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_a_retried_variant_whose_run_had_completed_is_read_back_not_run_again(tmp_path):
    """Dask reruns a task whose worker died after the run finished but before its result reached
    the scheduler: run_variant then reads the completed run back (same case hash and version)
    instead of running it again (a run would fail: the case file does not exist). Only the
    read-back is called here: the run path sets the process's thread pools (a worker's), which
    would leak into the rest of the test session."""
    from lmesim import __version__
    from lmesim.app.sweep import run_variant

    run_dir = tmp_path / "v001"
    run_dir.mkdir()
    done = {"status": "completed", "case_hash": "abc123", "lmesim_version": __version__,
            "metrics": {"upset_mm": 1.25}, "wall_time_s": 3.0}
    (run_dir / "summary.json").write_text(json.dumps(done))
    before = (run_dir / "summary.json").stat().st_mtime_ns
    missing = str(tmp_path / "no_such_case.toml")
    result = run_variant(missing, str(run_dir), [], 1, digest="abc123")
    assert result["status"] == "completed" and result["metrics"] == {"upset_mm": 1.25}
    assert (run_dir / "summary.json").stat().st_mtime_ns == before
