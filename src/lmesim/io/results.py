"""Run directories: summary.json, history.csv, fields/*.vtu with .pvd series, plots/*.png.

Names are documented in ``docs/outputs.md`` and kept stable. Rules that protect the
user's files:

* a run directory is marked by ``.lmesim-run``, a manifest listing every file lmesim
  wrote there (paths relative to the directory);
* ``--out`` may name a new or empty directory, or an earlier lmesim run directory: then
  exactly the files its manifest lists are removed (stale plots and frames of another
  case included) and nothing else; a non-empty directory without a manifest, or a path
  that is a file, is refused (:class:`OutputError`, an input error: exit code 2);
* ``summary.json`` is written last and atomically, and is the first file removed when a
  directory is reused, so a directory without it is visibly incomplete.

On a restart (``RunDirectory(..., resume=ResumePoint(rows, frames))``) the earlier run's
files stay: ``history.csv`` is cut back to the checkpoint's rows, the frames written after
it are removed (only those the manifest lists) and the ``.pvd`` series are rewritten
without them; the manifest is appended to.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import re
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lmesim.core.errors import InputError
from lmesim.core.outputs import FieldFrame
from lmesim.io.vtu import VTUWriter, quoteattr

log = logging.getLogger(__name__)

_CELL = {1: "line", 2: "triangle", 3: "tetra"}
MANIFEST = ".lmesim-run"

#: history rows buffered before they are written (a killed run loses fewer than this many)
HISTORY_BUFFER_ROWS = 100

#: seconds after which buffered history rows are written even if fewer
HISTORY_BUFFER_S = 1.0


def json_safe(obj: Any) -> Any:
    """JSON-safe copy of a summary or table: NaN and infinities become null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


def write_atomic(path: Path, text: str) -> None:
    """Write a text file whole or not at all (a temporary beside it, renamed)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


class OutputError(InputError):
    """The output directory cannot be used (a file, a directory with other files, unwritable)."""


def check_output_dir(root: str | Path) -> Path:
    """Validate ``--out`` before anything runs; returns it as a Path (OutputError if unusable)."""
    if str(root).strip() == "":
        raise OutputError("--out is empty: name the run directory to write")
    path = Path(root)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {path}: is a file, not a directory")
    if path.is_dir():
        for sub in ("fields", "plots"):
            if (path / sub).exists() and not (path / sub).is_dir():
                raise OutputError(f"--out {path}: {path / sub} is not a directory (lmesim writes its {sub} there)")
        entries = [p for p in path.iterdir()]
        if entries and not (path / MANIFEST).is_file():
            raise OutputError(f"--out {path}: directory is not empty and is not an lmesim run directory "
                              f"(no {MANIFEST}); choose a new or empty directory")
    else:
        parent = path.parent if str(path.parent) else Path(".")
        probe = parent
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            raise OutputError(f"--out {path}: {probe} is a file, not a directory")
    return path


def _owned_files(root: Path) -> list[Path]:
    """Files listed in the manifest (only those inside ``root``)."""
    listed = []
    for line in (root / MANIFEST).read_text(errors="replace").splitlines():
        rel = line.strip()
        if not rel or rel.startswith("#"):
            continue
        candidate = (root / rel).resolve()
        if root.resolve() in candidate.parents:
            listed.append(candidate)
    return listed


_FRAME = re.compile(r"^(nodes|points|boundary)_(\d{5})\.vtu$")


@dataclass(frozen=True)
class ResumePoint:
    """Where a restarted run continues: history rows (after the header) and field frames kept."""

    rows: int
    frames: int


class RunDirectory:
    """Writer of one run's outputs.

    Parameters
    ----------
    root : the output directory (checked with :func:`check_output_dir`, then created)
    columns : history.csv column names after ``time_s``
    resume : continue an earlier run in ``root`` from this point (a restart) instead of
        replacing it; OutputError when its history or frames do not reach that point
    """

    def __init__(self, root: str | Path, columns: list[str], resume: ResumePoint | None = None):
        try:
            self._open(root, columns, resume)
        except OSError as exc:
            raise OutputError(f"--out {root}: cannot write the run directory there "
                              f"({exc.strerror or exc}{': ' + str(exc.filename) if exc.filename else ''})") from None

    def _open(self, root: str | Path, columns: list[str], resume: ResumePoint | None) -> None:
        self.root = check_output_dir(root)
        self.columns = ["time_s", *columns]
        self.fields = self.root / "fields"
        self.plots = self.root / "plots"
        self._frames: dict[str, list[tuple[float, str]]] = {"nodes": [], "points": [], "boundary": []}
        self.rows: list[list[float]] = []
        if resume is not None:
            self._resume(resume)
        else:
            self.root.mkdir(parents=True, exist_ok=True)
            if (self.root / MANIFEST).is_file():
                (self.root / "summary.json").unlink(missing_ok=True)
                for path in _owned_files(self.root):
                    if path.is_file():
                        path.unlink()
                    # a frame's write in progress when its run was killed (io/vtu.py renames it when whole)
                    path.with_name(path.name + ".partial").unlink(missing_ok=True)
            self._written: list[str] = []
            self._manifest = open(self.root / MANIFEST, "w")  # noqa: SIM115
            self._manifest.write("# files written by lmesim; reusing this directory removes them\n")
            self._manifest.flush()
        self.fields.mkdir(exist_ok=True)
        self.plots.mkdir(exist_ok=True)
        self._own("history.csv")
        # unbuffered: each write of the pending rows is one system call of whole lines, so a
        # killed process leaves complete rows only
        self._history = open(self.root / "history.csv", "wb" if resume is None else "ab", buffering=0)  # noqa: SIM115
        self._pending: list[str] = []
        if resume is None:
            header = io.StringIO()
            csv.writer(header).writerow(self.columns)
            self._history.write(header.getvalue().encode())
        self._vtu = {"nodes": VTUWriter(), "points": VTUWriter(), "boundary": VTUWriter()}
        self.started = time.perf_counter()
        self._last_flush = time.perf_counter()

    # -- restart -------------------------------------------------------------------------
    def _resume(self, at: ResumePoint) -> None:
        """Take over an earlier run's directory: cut its history and frames back to ``at``."""
        if not (self.root / MANIFEST).is_file():
            raise OutputError(f"--out {self.root}: not an lmesim run directory (no {MANIFEST}): run without --restart")
        self._written = [line.strip() for line in (self.root / MANIFEST).read_text(errors="replace").splitlines()
                         if line.strip() and not line.startswith("#")]
        history = self.root / "history.csv"
        try:
            lines = history.read_text().splitlines()
        except FileNotFoundError:
            raise OutputError(f"{history}: missing, cannot restart (run without --restart)") from None
        header = next(csv.reader(lines[:1]), [])
        if header != self.columns:
            raise OutputError(f"{history}: columns {','.join(header)!r} are not those of this case "
                              f"({','.join(self.columns)!r}): run without --restart")
        if len(lines) - 1 < at.rows:
            raise OutputError(f"{history}: {len(lines) - 1} rows, fewer than the {at.rows} of the checkpoint: "
                              "run without --restart")
        try:
            self.rows = [[float(v) for v in row] for row in csv.reader(lines[1:at.rows + 1])]
        except ValueError as exc:
            raise OutputError(f"{history}: a row before the checkpoint is not numbers ({exc}): "
                              "run without --restart") from None
        if any(len(row) != len(self.columns) for row in self.rows):
            raise OutputError(f"{history}: a row before the checkpoint has the wrong number of values: "
                              "run without --restart")
        frames = self._kept_frames(at.frames)
        # nothing is changed before every check above has passed
        (self.root / "summary.json").unlink(missing_ok=True)
        tmp = self.root / "history.csv.tmp"
        tmp.write_bytes(("\r\n".join(lines[:at.rows + 1]) + "\r\n").encode())  # csv's line ending, as the rows
        tmp.replace(history)
        owned = {p.name for p in _owned_files(self.root) if p.parent == self.fields.resolve()}
        for path in self.fields.glob("*.vtu") if self.fields.is_dir() else []:
            m = _FRAME.match(path.name)
            if m and int(m.group(2)) >= at.frames and path.name in owned:
                path.unlink()
        for name in owned:  # frames whose write the kill interrupted
            (self.fields / (name + ".partial")).unlink(missing_ok=True)
        for path in self.plots.glob("*.png.partial") if self.plots.is_dir() else []:  # plots likewise
            if f"plots/{path.name.removesuffix('.partial')}" in self._written:
                path.unlink()
        self._frames = frames
        for series, kept in frames.items():
            pvd = self.fields / f"{series}.pvd"
            if kept:
                _write_pvd(pvd, kept)
            elif pvd.is_file() and pvd.name in owned:
                pvd.unlink()
        self._manifest = open(self.root / MANIFEST, "a")  # noqa: SIM115

    def _kept_frames(self, frames: int) -> dict[str, list[tuple[float, str]]]:
        """The .pvd entries of the first ``frames`` frames (OutputError when the series holds fewer)."""
        out: dict[str, list[tuple[float, str]]] = {}
        for series in ("nodes", "points", "boundary"):
            pvd = self.fields / f"{series}.pvd"
            entries = _read_pvd(pvd) if pvd.is_file() else []
            kept = [(t, name) for t, name in entries if (m := _FRAME.match(name)) and int(m.group(2)) < frames]
            out[series] = kept
        if len(out["points"]) != frames:
            raise OutputError(f"{self.fields / 'points.pvd'}: {len(out['points'])} frames before the checkpoint, "
                              f"it counts {frames}: run without --restart")
        return out

    def own(self, rel: str) -> None:
        """Record a file (path relative to the run directory) in the manifest before writing it."""
        self._own(rel)

    def write_text(self, rel: str, text: str) -> Path:
        """Write a text file of the run directory (owned, replaced atomically); returns its path."""
        self._own(rel)
        write_atomic(self.root / rel, text)
        return self.root / rel

    def _write_pending(self) -> None:
        """Append the buffered history rows to history.csv (one write of whole lines)."""
        if self._pending:
            self._history.write("".join(self._pending).encode())
            self._pending.clear()
        self._last_flush = time.perf_counter()

    def sync(self) -> None:
        """Write the buffered history rows and force history.csv and the .pvd series to disk
        (before a checkpoint counts them)."""
        self._write_pending()
        os.fsync(self._history.fileno())
        for series, frames in self._frames.items():
            if frames:
                fd = os.open(self.fields / f"{series}.pvd", os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
        self._last_flush = time.perf_counter()

    def _own(self, rel: str) -> None:
        """Record a file in the manifest before writing it (so an interrupted write is still owned)."""
        if rel not in self._written:
            self._written.append(rel)
            self._manifest.write(rel + "\n")
            self._manifest.flush()

    def record(self, t: float, values: list[float]) -> None:
        """Append one history row (time in s, then one value per column).

        Rows are buffered and written every :data:`HISTORY_BUFFER_ROWS` rows, after
        :data:`HISTORY_BUFFER_S` seconds, at :meth:`sync` (every checkpoint) and at
        :meth:`finish`: a killed run loses at most the rows of the last second, never more
        than ``HISTORY_BUFFER_ROWS - 1``, and none before its last checkpoint.
        """
        row = [float(t), *(float(v) for v in values)]
        self.rows.append(row)
        self._pending.append(",".join([f"{v:.10g}" for v in row]) + "\r\n")  # csv's line ending, as before
        if len(self._pending) >= HISTORY_BUFFER_ROWS or time.perf_counter() - self._last_flush > HISTORY_BUFFER_S:
            self._write_pending()

    def history(self) -> np.ndarray:
        """(rows, columns) history recorded so far."""
        return np.asarray(self.rows, dtype=float).reshape(-1, len(self.columns))

    def write_frame(self, frame: FieldFrame) -> None:
        """One frame: nodes with the triangulation (when given), material points and boundary points
        (when given), as VTU.

        The geometry is encoded once while it does not change (:class:`~lmesim.io.vtu.VTUWriter`)
        and each ``.pvd`` series gets one line appended, so a frame costs about its fields.
        """
        index = len(self._frames["points"])
        if frame.nodes is not None:
            nodes = frame.nodes
            name = f"nodes_{index:05d}.vtu"
            self._own(f"fields/{name}")
            self._vtu["nodes"].write(self.fields / name, _pad3(nodes), _CELL[nodes.shape[1]], frame.simplices,
                                     _vtk_arrays(frame.node_data))
            self._add_to_series("nodes", frame.time_s, name)
        pname = f"points_{index:05d}.vtu"
        self._own(f"fields/{pname}")
        self._vtu["points"].write(self.fields / pname, _pad3(frame.points), "vertex", None,
                                  _vtk_arrays(frame.point_data))
        self._add_to_series("points", frame.time_s, pname)
        if frame.boundary is not None:
            bname = f"boundary_{index:05d}.vtu"
            self._own(f"fields/{bname}")
            self._vtu["boundary"].write(self.fields / bname, _pad3(frame.boundary), "vertex", None,
                                        _vtk_arrays(frame.boundary_data))
            self._add_to_series("boundary", frame.time_s, bname)

    def _add_to_series(self, series: str, time_s: float, name: str) -> None:
        """Record a frame in ``<series>.pvd``: one DataSet line appended before the closing tags."""
        self._frames[series].append((time_s, name))
        self._own(f"fields/{series}.pvd")
        path = self.fields / f"{series}.pvd"
        if len(self._frames[series]) > 1 and path.is_file():
            with open(path, "r+b") as f:
                f.seek(0, os.SEEK_END)
                end = f.tell()
                if end >= len(_PVD_TAIL):
                    f.seek(end - len(_PVD_TAIL))
                    if f.read() == _PVD_TAIL:
                        f.seek(end - len(_PVD_TAIL))
                        f.write(_dataset(time_s, name).encode() + _PVD_TAIL)
                        return
        _write_pvd(path, self._frames[series])

    @property
    def n_frames(self) -> int:
        return len(self._frames["points"])

    def plot_path(self, filename: str) -> Path:
        """Where to draw a plot (recorded in the manifest)."""
        self._own(f"plots/{filename}")
        return self.plots / filename

    def finish(self, status: str, summary: dict[str, Any]) -> dict[str, Any]:
        """Close the history and write summary.json (last, atomically). Returns the summary."""
        self._write_pending()
        self._history.close()
        # "completed": the status as a bool (what a script tests), for every analysis
        out = {"status": status, "completed": status == "completed",
               "wall_time_s": round(time.perf_counter() - self.started, 3), **summary}
        self._own("summary.json")
        self._manifest.close()
        tmp = self.root / "summary.json.tmp"
        tmp.write_text(json.dumps(out, indent=2, default=_json_default, allow_nan=True) + "\n")
        tmp.replace(self.root / "summary.json")
        return out


def _pad3(x: np.ndarray) -> np.ndarray:
    if x.shape[1] == 3:
        return x
    return np.hstack([x, np.zeros((x.shape[0], 3 - x.shape[1]))])


def _vtk_arrays(data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """3-vectors for VTK: pad 2D vectors with a zero component; flatten tensors to 9."""
    out = {}
    for name, arr in data.items():
        arr = np.asarray(arr, dtype=float)
        if arr.ndim == 2 and arr.shape[1] in (1, 2):
            arr = np.hstack([arr, np.zeros((arr.shape[0], 3 - arr.shape[1]))])
        elif arr.ndim == 3:
            arr = arr.reshape(arr.shape[0], -1)
        out[name] = arr
    return out


def _read_pvd(path: Path) -> list[tuple[float, str]]:
    """(time, file) of each DataSet of a .pvd series (OutputError when it is not one)."""
    try:
        root = ET.parse(path).getroot()
        return [(float(d.attrib["timestep"]), d.attrib["file"]) for d in root.iter("DataSet")]
    except (ET.ParseError, KeyError, ValueError) as exc:
        raise OutputError(f"{path}: not a readable .pvd series ({exc}): run without --restart") from None


_PVD_TAIL = b"  </Collection>\n</VTKFile>\n"


def _dataset(t: float, name: str) -> str:
    return f'    <DataSet timestep="{t:.10g}" group="" part="0" file={quoteattr(name)}/>\n'


def _write_pvd(path: Path, frames: list[tuple[float, str]]) -> None:
    head = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n")
    path.write_bytes(head.encode() + "".join(_dataset(t, name) for t, name in frames).encode() + _PVD_TAIL)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, set):
        return sorted(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
