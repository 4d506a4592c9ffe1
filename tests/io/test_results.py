"""Run directories (lmesim.io.results): the manifest, reuse without touching user files,
summary.json last and atomic, history.csv and the .pvd series."""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from lmesim.core.outputs import FieldFrame
from lmesim.io.results import MANIFEST, OutputError, RunDirectory, check_output_dir


def _frame(t: float) -> FieldFrame:
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    simplices = np.array([[0, 1, 2], [1, 3, 2]])
    points = np.array([[0.3, 0.3], [0.7, 0.7]])
    return FieldFrame(t, points, {"T_K": np.array([300.0, 310.0]) + t,
                                  "flux_W_m2": np.array([[1.0, 2.0], [3.0, 4.0]])},
                      nodes, simplices, {"T_K": np.full(4, 300.0 + t)})


def _manifest(root: Path) -> list[str]:
    return [ln for ln in (root / MANIFEST).read_text().splitlines() if ln and not ln.startswith("#")]


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def _full_run(root: Path, plot: str = "a.png", frames: int = 2) -> dict:
    run = RunDirectory(root, ["T_K:mid", "T_max_K"])
    for k in range(frames):
        run.record(float(k), [300.0 + k, 310.0 + k])
        run.write_frame(_frame(float(k)))
    run.plot_path(plot).write_bytes(b"\x89PNG fake")
    return run.finish("completed", {"case": "c"})


# -- the manifest --------------------------------------------------------------------------
def test_manifest_lists_every_file_written(tmp_path):
    root = tmp_path / "run"
    _full_run(root)
    listed = set(_manifest(root))
    assert listed == _files(root) - {MANIFEST}
    assert {"history.csv", "summary.json", "plots/a.png", "fields/nodes.pvd", "fields/points.pvd",
            "fields/nodes_00000.vtu", "fields/points_00001.vtu"} <= listed


def test_manifest_is_written_before_the_run_ends(tmp_path):
    """An interrupted run still owns what it wrote: the manifest is flushed as files are created."""
    root = tmp_path / "run"
    run = RunDirectory(root, ["a"])
    run.record(0.0, [1.0])
    run.write_frame(_frame(0.0))
    assert (root / MANIFEST).is_file()
    assert {"history.csv", "fields/points_00000.vtu", "fields/points.pvd"} <= set(_manifest(root))
    assert not (root / "summary.json").exists()


# -- reuse -----------------------------------------------------------------------------------
def test_reuse_removes_exactly_lmesim_files_and_keeps_the_users(tmp_path):
    root = tmp_path / "run"
    _full_run(root, plot="temperature_final.png", frames=3)
    (root / "notes.txt").write_text("mine\n")
    (root / "plots" / "my_sketch.png").write_bytes(b"mine")
    (root / "fields" / "my_mesh.vtu").write_text("mine")
    # a second case with fewer frames and another plot in the same directory
    _full_run(root, plot="von_mises.png", frames=1)
    files = _files(root)
    assert "plots/temperature_final.png" not in files  # stale plot of the first case
    assert "fields/points_00002.vtu" not in files and "fields/nodes_00001.vtu" not in files  # stale frames
    assert {"plots/von_mises.png", "fields/points_00000.vtu", "summary.json", "history.csv"} <= files
    assert (root / "notes.txt").read_text() == "mine\n"
    assert (root / "plots" / "my_sketch.png").read_bytes() == b"mine"
    assert (root / "fields" / "my_mesh.vtu").read_text() == "mine"
    assert set(_manifest(root)) == files - {MANIFEST, "notes.txt", "plots/my_sketch.png", "fields/my_mesh.vtu"}
    pvd = ET.parse(root / "fields" / "points.pvd").getroot()
    assert [d.get("file") for d in pvd.iter("DataSet")] == ["points_00000.vtu"]


def test_reuse_never_follows_manifest_entries_outside_the_directory(tmp_path):
    root = tmp_path / "run"
    _full_run(root)
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    with open(root / MANIFEST, "a") as fh:
        fh.write("../precious.txt\n" + str(outside) + "\n")
    _full_run(root)
    assert outside.read_text() == "keep"


def test_reuse_removes_the_old_summary_first(tmp_path):
    """Until the new run finishes, a reused directory has no summary.json (visibly incomplete)."""
    root = tmp_path / "run"
    _full_run(root)
    assert (root / "summary.json").exists()
    run = RunDirectory(root, ["a"])
    assert not (root / "summary.json").exists()
    run.record(0.0, [1.0])
    run.finish("completed", {})
    assert json.loads((root / "summary.json").read_text())["status"] == "completed"


def test_a_user_summary_in_a_run_directory_is_not_listed_and_is_replaced_only_as_lmesim_output(tmp_path):
    """A non-run directory is refused before anything, so the user's summary.json is untouched."""
    root = tmp_path / "mine"
    root.mkdir()
    (root / "summary.json").write_text("mine")
    with pytest.raises(OutputError, match="not an lmesim run directory"):
        RunDirectory(root, ["a"])
    assert (root / "summary.json").read_text() == "mine"
    assert not (root / MANIFEST).exists() and not (root / "history.csv").exists()


# -- summary.json --------------------------------------------------------------------------
def test_summary_is_written_last(tmp_path):
    root = tmp_path / "run"
    summary = _full_run(root)
    assert summary["status"] == "completed" and summary["case"] == "c" and "wall_time_s" in summary
    stamp = os.stat(root / "summary.json").st_mtime_ns
    for rel in _files(root) - {"summary.json", MANIFEST}:
        assert os.stat(root / rel).st_mtime_ns <= stamp, rel
    assert not (root / "summary.json.tmp").exists()
    assert json.loads((root / "summary.json").read_text()) == summary


def test_summary_is_written_atomically(tmp_path, monkeypatch):
    """A write that fails half-way leaves no summary.json (not a truncated one)."""
    root = tmp_path / "run"
    run = RunDirectory(root, ["a"])
    run.record(0.0, [1.0])

    def broken_replace(self, target):
        raise OSError("disk full")

    monkeypatch.setattr(Path, "replace", broken_replace)
    with pytest.raises(OSError):
        run.finish("completed", {})
    assert not (root / "summary.json").exists()


def test_summary_keeps_non_finite_numbers_readable(tmp_path):
    root = tmp_path / "run"
    run = RunDirectory(root, ["a"])
    out = run.finish("failed", {"metrics": {"x": np.float64(1.5), "arr": np.arange(2)}, "path": Path("p")})
    loaded = json.loads((root / "summary.json").read_text())
    assert loaded["status"] == "failed" and loaded["metrics"] == {"x": 1.5, "arr": [0, 1]}
    assert loaded["path"] == "p" and out["status"] == "failed"


# -- history.csv ---------------------------------------------------------------------------
def test_history_header_is_time_then_the_columns(tmp_path):
    root = tmp_path / "run"
    run = RunDirectory(root, ["T_K:mid", "T_max_K"])
    assert (root / "history.csv").read_text().splitlines() == ["time_s,T_K:mid,T_max_K"]
    run.record(0.0, [300.0, 301.0])
    run.record(0.5, [302.25, 303.0])
    run.finish("completed", {})
    lines = (root / "history.csv").read_text().splitlines()
    assert lines == ["time_s,T_K:mid,T_max_K", "0,300,301", "0.5,302.25,303"]
    np.testing.assert_array_equal(run.history(), [[0.0, 300.0, 301.0], [0.5, 302.25, 303.0]])


def test_history_with_no_columns_and_no_rows(tmp_path):
    run = RunDirectory(tmp_path / "run", [])
    assert run.history().shape == (0, 1)
    run.finish("failed", {})
    assert (tmp_path / "run" / "history.csv").read_text().splitlines() == ["time_s"]


# -- fields --------------------------------------------------------------------------------
def test_pvd_lists_every_frame_in_order(tmp_path):
    import meshio

    root = tmp_path / "run"
    run = RunDirectory(root, [])
    times = [0.0, 0.25, 1.0e-3 + 1.0]
    for t in times:
        run.write_frame(_frame(t))
    run.finish("completed", {})
    assert run.n_frames == 3
    for series in ("nodes", "points"):
        tree = ET.parse(root / "fields" / f"{series}.pvd").getroot()
        assert tree.tag == "VTKFile" and tree.get("type") == "Collection"
        sets = list(tree.iter("DataSet"))
        assert [d.get("file") for d in sets] == [f"{series}_{k:05d}.vtu" for k in range(3)]
        np.testing.assert_allclose([float(d.get("timestep")) for d in sets], times)
        for d in sets:
            assert (root / "fields" / d.get("file")).is_file()
    mesh = meshio.read(root / "fields" / "points_00001.vtu")
    np.testing.assert_allclose(mesh.point_data["T_K"], [300.25, 310.25])
    assert mesh.point_data["flux_W_m2"].shape == (2, 3)  # 2D vectors padded to 3
    nodes = meshio.read(root / "fields" / "nodes_00002.vtu")
    assert nodes.cells[0].type == "triangle" and nodes.points.shape == (4, 3)


def test_points_only_frames_write_no_node_series(tmp_path):
    root = tmp_path / "run"
    run = RunDirectory(root, [])
    run.write_frame(FieldFrame(0.0, np.zeros((1, 3)), {"T_K": np.array([300.0])}))
    run.finish("completed", {})
    assert (root / "fields" / "points.pvd").is_file() and not (root / "fields" / "nodes.pvd").exists()


# -- check_output_dir -------------------------------------------------------------------------
def test_new_and_empty_directories_are_accepted(tmp_path):
    assert check_output_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    (tmp_path / "empty").mkdir()
    assert check_output_dir(tmp_path / "empty") == tmp_path / "empty"
    assert not (tmp_path / "a").exists()  # checking creates nothing


@pytest.mark.parametrize("make, match", [
    (lambda p: p.write_text("x"), "is a file"),
    (lambda p: (p.mkdir(), (p / "mine.txt").write_text("x")), "not an lmesim run directory"),
])
def test_unusable_directories_are_refused(tmp_path, make, match):
    target = tmp_path / "out"
    make(target)
    before = _files(tmp_path)
    with pytest.raises(OutputError, match=match):
        check_output_dir(target)
    with pytest.raises(OutputError, match=match):
        RunDirectory(target, ["a"])
    assert _files(tmp_path) == before


def test_a_path_below_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is a file"):
        check_output_dir(tmp_path / "f" / "run")


@pytest.mark.parametrize("value", ["", "   "])
def test_empty_out_is_refused(value):
    with pytest.raises(OutputError, match="--out is empty"):
        check_output_dir(value)


# -- buffered history (issue 9, item 5) ----------------------------------------------------
_KILLED_RUN = """
import os, signal, sys
from lmesim.io.results import RunDirectory
run = RunDirectory(sys.argv[1], ["a", "b"])
for k in range({rows}):
    run.record(float(k), [2.0 * k, 0.5])
    if k == {sync_at}:
        run.sync()  # a checkpoint: every row so far must be on disk
os.kill(os.getpid(), signal.SIGKILL)
"""


def _killed(tmp_path: Path, rows: int, sync_at: int) -> list[list[float]]:
    import subprocess
    import sys

    root = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-c", _KILLED_RUN.format(rows=rows, sync_at=sync_at), str(root)])
    assert proc.returncode == -9
    lines = (root / "history.csv").read_text().splitlines()
    assert lines[0] == "time_s,a,b"
    return [[float(v) for v in line.split(",")] for line in lines[1:]]


def test_a_killed_run_keeps_all_but_the_last_buffered_rows_complete(tmp_path):
    from lmesim.io.results import HISTORY_BUFFER_ROWS

    rows = _killed(tmp_path, 1050, -1)
    assert len(rows) >= 1050 - (HISTORY_BUFFER_ROWS - 1)
    assert len(rows) < 1050  # buffered: the rows after the last full buffer are not written one by one
    assert rows == [[float(k), 2.0 * k, 0.5] for k in range(len(rows))]  # complete rows, in order


def test_a_killed_run_keeps_every_row_up_to_its_last_checkpoint(tmp_path):
    rows = _killed(tmp_path, 250, 230)
    assert len(rows) >= 231
    assert rows == [[float(k), 2.0 * k, 0.5] for k in range(len(rows))]


def test_finish_writes_the_buffered_rows(tmp_path):
    run = RunDirectory(tmp_path / "r", ["a"])
    for k in range(7):
        run.record(float(k), [k + 0.25])
    run.finish("completed", {"case": "c"})
    lines = (tmp_path / "r" / "history.csv").read_text().splitlines()
    assert lines == ["time_s,a"] + [f"{k:.10g},{k + 0.25:.10g}" for k in range(7)]


# -- VTU frames ----------------------------------------------------------------------------
def test_frames_read_back_with_their_geometry_and_fields(tmp_path):
    import meshio

    run = RunDirectory(tmp_path / "r", [])
    frame = _frame(1.0)
    run.write_frame(frame)
    moved = _frame(2.0)
    moved.points = moved.points + 0.125  # material points that move: their block is encoded again
    moved.nodes = moved.nodes * 2.0
    run.write_frame(moved)
    for k, f in enumerate((frame, moved)):
        pts = meshio.read(tmp_path / "r" / "fields" / f"points_{k:05d}.vtu")
        np.testing.assert_array_equal(pts.points[:, :2], f.points)
        np.testing.assert_array_equal(pts.points[:, 2], 0.0)
        np.testing.assert_array_equal(pts.point_data["T_K"], f.point_data["T_K"])
        np.testing.assert_array_equal(pts.point_data["flux_W_m2"][:, :2], f.point_data["flux_W_m2"])
        assert pts.cells[0].type == "vertex" and pts.cells[0].data.ravel().tolist() == [0, 1]
        nodes = meshio.read(tmp_path / "r" / "fields" / f"nodes_{k:05d}.vtu")
        np.testing.assert_array_equal(nodes.points[:, :2], f.nodes)
        assert nodes.cells[0].type == "triangle"
        np.testing.assert_array_equal(nodes.cells[0].data, f.simplices)
        np.testing.assert_array_equal(nodes.point_data["T_K"], f.node_data["T_K"])


def test_unchanged_geometry_is_encoded_once(tmp_path, monkeypatch):
    from lmesim.io import vtu

    encoded = []
    original = vtu.data_array
    monkeypatch.setattr(vtu, "data_array", lambda name, *a, **k: encoded.append(name) or original(name, *a, **k))
    run = RunDirectory(tmp_path / "r", [])
    for k in range(4):
        run.write_frame(_frame(float(k)))
    assert encoded.count("Points") == 2 and encoded.count("connectivity") == 2  # nodes and points, once each
    assert encoded.count("T_K") == 8


def test_a_frame_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """A write interrupted before its rename leaves no truncated .vtu; reusing the directory removes the rest."""
    run = RunDirectory(tmp_path / "run", [])
    run.write_frame(_frame(0.0))

    def killed(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        run.write_frame(_frame(1.0))
    monkeypatch.undo()
    fields = tmp_path / "run" / "fields"
    assert not (fields / "nodes_00001.vtu").exists() and not (fields / "points_00001.vtu").exists()
    assert (fields / "nodes_00001.vtu.partial").exists()
    RunDirectory(tmp_path / "run", [])
    assert not list(fields.glob("*.partial"))
