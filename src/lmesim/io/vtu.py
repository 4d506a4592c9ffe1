"""VTU (VTK XML unstructured grid) frames at a cost proportional to their data.

A run writes the same node set and triangulation, and usually the same material-point
positions, in every frame; only the fields change. :class:`VTUWriter` encodes each
block (points, connectivity, offsets, cell types, every data array) once as base64 of
the raw little-endian bytes (``format="binary"``, ``header_type="UInt64"``, no
compression) and keeps the encoded geometry: a later frame whose points or cells are
equal to the previous ones reuses their encoding, and a frame costs the encoding of
its fields plus one write. ParaView and meshio read the files.
"""

from __future__ import annotations

import base64
import os
from pathlib import Path

import numpy as np

#: VTK cell type ids by name
CELL_TYPES = {"vertex": 1, "line": 3, "triangle": 5, "tetra": 10}


def quoteattr(text: str) -> str:
    """``text`` as a double-quoted XML attribute value (xml.sax.saxutils would import urllib, 15 ms)."""
    return '"' + (str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
                  .replace('"', "&quot;").replace("\n", "&#10;").replace("\r", "&#13;")
                  .replace("\t", "&#9;")) + '"'


_VTK_TYPE = {np.dtype("<f8"): "Float64", np.dtype("<i8"): "Int64", np.dtype("u1"): "UInt8"}


def _encoded(values: np.ndarray) -> bytes:
    """base64 of a UInt64 byte count followed by the raw bytes (VTK's binary inline format)."""
    raw = np.ascontiguousarray(values).tobytes()
    return base64.b64encode(np.array([len(raw)], dtype="<u8").tobytes() + raw)


def data_array(name: str, values: np.ndarray, components: int | None = None) -> bytes:
    """One ``<DataArray>`` element (float64, int64 or uint8 values)."""
    dtype = {"f": np.dtype("<f8"), "i": np.dtype("<i8"), "u": np.dtype("u1")}[values.dtype.kind]
    if values.dtype.kind == "u" and values.dtype.itemsize != 1:
        dtype = np.dtype("<i8")
    values = np.asarray(values, dtype=dtype)
    comps = f' NumberOfComponents="{components}"' if components else ""
    head = f'<DataArray type="{_VTK_TYPE[dtype]}" Name={quoteattr(name)}{comps} format="binary">'
    return head.encode() + _encoded(values) + b"</DataArray>\n"


class VTUWriter:
    """Writer of VTU frames that encodes unchanged geometry once (one writer per series)."""

    def __init__(self) -> None:
        self._points: tuple[np.ndarray, bytes] | None = None
        self._cells: tuple[str, np.ndarray, bytes] | None = None

    def _points_block(self, points: np.ndarray) -> bytes:
        if self._points is None or not np.array_equal(self._points[0], points):
            block = b"<Points>\n" + data_array("Points", points, 3) + b"</Points>\n"
            self._points = (points.copy(), block)
        return self._points[1]

    def _cells_block(self, cell_type: str, cells: np.ndarray) -> bytes:
        if self._cells is None or self._cells[0] != cell_type or not np.array_equal(self._cells[1], cells):
            count, per = cells.shape
            block = (b"<Cells>\n" + data_array("connectivity", cells.astype(np.int64).ravel())
                     + data_array("offsets", np.arange(1, count + 1, dtype=np.int64) * per)
                     + data_array("types", np.full(count, CELL_TYPES[cell_type], dtype=np.uint8))
                     + b"</Cells>\n")
            self._cells = (cell_type, cells.copy(), block)
        return self._cells[2]

    def write(self, path: Path, points: np.ndarray, cell_type: str, cells: np.ndarray | None,
              point_data: dict[str, np.ndarray]) -> None:
        """One frame: ``points`` (n, 3) m, ``cells`` (c, k) node indices of type ``cell_type``
        (``"vertex"`` with None: one vertex per point), ``point_data`` {name: (n,) or (n, c)}."""
        n = points.shape[0]
        if cells is None:
            cells = np.arange(n, dtype=np.int64)[:, None]
        parts = [b'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
                 b'byte_order="LittleEndian" header_type="UInt64">\n<UnstructuredGrid>\n',
                 f'<Piece NumberOfPoints="{n}" NumberOfCells="{cells.shape[0]}">\n'.encode(),
                 self._points_block(np.asarray(points, dtype=float)), self._cells_block(cell_type, cells),
                 b"<PointData>\n"]
        for name, values in point_data.items():
            values = np.asarray(values, dtype=float)
            parts.append(data_array(name, values, values.shape[1] if values.ndim == 2 else None))
        parts.append(b"</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
        # whole or not at all: a run killed mid-write leaves no truncated frame
        path = Path(path)
        partial = path.with_name(path.name + ".partial")
        partial.write_bytes(b"".join(parts))
        os.replace(partial, path)
