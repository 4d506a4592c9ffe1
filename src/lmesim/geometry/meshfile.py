"""Import of nodes and simplices from Gmsh ``.msh`` and other meshio formats."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np

from lmesim.geometry.discretization import GeometryError

_SIMPLEX_TYPES = {3: "tetra", 2: "triangle", 1: "line"}


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (n, d) and simplices (s, d+1) of the highest-dimensional simplex cells.

    Coordinates are taken in metres. A planar mesh whose z coordinates are all
    zero becomes 2D (and 1D likewise). Nodes no simplex uses are dropped.
    """
    path = Path(path)
    if not path.is_file():
        raise GeometryError(f"mesh file {path} not found")
    if path.stat().st_size == 0:
        raise GeometryError(f"mesh file {path} is empty")
    import meshio  # only when a mesh file is read

    chatter = io.StringIO()
    try:
        # meshio prints its readers' complaints and, when every reader for the
        # extension gave up, calls sys.exit(1): keep both from reaching the caller.
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            mesh = meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio raises many types for bad files
        said = [] if isinstance(exc, SystemExit) else [str(exc)]
        lines = [ln.strip() for text in said + [chatter.getvalue()] for ln in text.splitlines() if ln.strip()]
        reason = lines[0] if lines else type(exc).__name__
        raise GeometryError(f"cannot read mesh file {path}: {reason}") from None
    for dim in (3, 2, 1):
        blocks = [c.data for c in mesh.cells if c.type == _SIMPLEX_TYPES[dim]]
        if blocks:
            simplices = np.vstack(blocks).astype(np.int64)
            break
    else:
        raise GeometryError(f"mesh file {path} has no line, triangle or tetra cells")
    points = np.asarray(mesh.points, dtype=float)
    used = np.unique(simplices)
    remap = np.full(points.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    points = points[used]
    points = points[:, : max(dim, 1)] if np.allclose(points[:, dim:], 0.0) else points
    if points.shape[1] != dim:
        raise GeometryError(f"mesh file {path}: {dim}D simplices in {points.shape[1]}D space are not supported")
    return points, remap[simplices]
