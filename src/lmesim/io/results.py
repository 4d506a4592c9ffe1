"""Run directories: summary.json, history.csv, fields/*.vtu with .pvd series.

Names are documented in ``docs/outputs.md`` and kept stable. A run directory
is complete only when ``summary.json`` exists with ``"status": "completed"``;
it is written last, and removed first when a directory is reused.
"""

from __future__ import annotations

import csv
import json
import logging
import time
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

log = logging.getLogger(__name__)

_CELL = {1: "line", 2: "triangle", 3: "tetra"}


class RunDirectory:
    """Writer of one run's outputs.

    Parameters
    ----------
    root : the output directory (created)
    columns : history.csv column names after ``time_s``
    """

    def __init__(self, root: str | Path, columns: list[str]):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / "summary.json").unlink(missing_ok=True)
        self.fields = self.root / "fields"
        self.plots = self.root / "plots"
        self.fields.mkdir(exist_ok=True)
        self.plots.mkdir(exist_ok=True)
        for stale in list(self.fields.glob("*.vtu")) + list(self.fields.glob("*.pvd")):
            stale.unlink()
        self.columns = ["time_s", *columns]
        self._history = open(self.root / "history.csv", "w", newline="")  # noqa: SIM115
        self._csv = csv.writer(self._history)
        self._csv.writerow(self.columns)
        self.rows: list[list[float]] = []
        self._frames: dict[str, list[tuple[float, str]]] = {"nodes": [], "points": []}
        self.started = time.perf_counter()

    def record(self, t: float, values: list[float]) -> None:
        """Append one history row (time in s, then one value per column)."""
        row = [float(t), *(float(v) for v in values)]
        self.rows.append(row)
        self._csv.writerow([f"{v:.10g}" for v in row])
        self._history.flush()

    def history(self) -> np.ndarray:
        """(rows, columns) history recorded so far."""
        return np.asarray(self.rows, dtype=float).reshape(-1, len(self.columns))

    def write_fields(self, t: float, nodes: np.ndarray, simplices: np.ndarray,
                     node_data: dict[str, np.ndarray], points: np.ndarray,
                     point_data: dict[str, np.ndarray]) -> None:
        """One frame: nodes (with the triangulation) and material points, as VTU."""
        index = len(self._frames["nodes"])
        dim = nodes.shape[1]
        pad = np.zeros((nodes.shape[0], 3 - dim))
        name = f"nodes_{index:05d}.vtu"
        meshio.write(self.fields / name,
                     meshio.Mesh(np.hstack([nodes, pad]), [(_CELL[dim], simplices)],
                                 point_data=_vtk_arrays(node_data)))
        self._frames["nodes"].append((t, name))
        pname = f"points_{index:05d}.vtu"
        ppad = np.zeros((points.shape[0], 3 - dim))
        meshio.write(self.fields / pname,
                     meshio.Mesh(np.hstack([points, ppad]),
                                 [("vertex", np.arange(points.shape[0])[:, None])],
                                 point_data=_vtk_arrays(point_data)))
        self._frames["points"].append((t, pname))
        for series, frames in self._frames.items():
            _write_pvd(self.fields / f"{series}.pvd", frames)

    def write_points(self, t: float, points: np.ndarray, point_data: dict[str, np.ndarray]) -> None:
        """One frame of material points only (no nodes: the homogeneous material-point analysis)."""
        index = len(self._frames["points"])
        pname = f"points_{index:05d}.vtu"
        pad = np.zeros((points.shape[0], 3 - points.shape[1]))
        meshio.write(self.fields / pname,
                     meshio.Mesh(np.hstack([points, pad]), [("vertex", np.arange(points.shape[0])[:, None])],
                                 point_data=_vtk_arrays(point_data)))
        self._frames["points"].append((t, pname))
        _write_pvd(self.fields / "points.pvd", self._frames["points"])

    def finish(self, status: str, summary: dict[str, Any]) -> dict[str, Any]:
        """Close the history and write summary.json (last). Returns the summary."""
        self._history.close()
        out = {"status": status, "wall_time_s": round(time.perf_counter() - self.started, 3), **summary}
        tmp = self.root / "summary.json.tmp"
        tmp.write_text(json.dumps(out, indent=2, default=_json_default) + "\n")
        tmp.replace(self.root / "summary.json")
        return out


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


def _write_pvd(path: Path, frames: list[tuple[float, str]]) -> None:
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
    for t, name in frames:
        lines.append(f'    <DataSet timestep="{t:.10g}" group="" part="0" file={quoteattr(name)}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
