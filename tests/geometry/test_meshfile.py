"""Mesh import through meshio: Gmsh 2.2 / 4.1 and VTU files written to tmp_path."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from lmesim.core.errors import InputError
from lmesim.geometry.discretization import Discretization, GeometryError
from lmesim.geometry.meshfile import read_mesh
from lmesim.geometry.quadrature import simplex_measures

# Unit square with a centre node, 4 triangles; boundary lines and corner points as Gmsh writes them.
GMSH22_SQUARE = """$MeshFormat
2.2 0 8
$EndMeshFormat
$Nodes
5
1 0 0 0
2 1 0 0
3 1 1 0
4 0 1 0
5 0.5 0.5 0
$EndNodes
$Elements
12
1 15 2 0 1 1
2 15 2 0 2 2
3 15 2 0 3 3
4 15 2 0 4 4
5 1 2 0 1 1 2
6 1 2 0 2 2 3
7 1 2 0 3 3 4
8 1 2 0 4 4 1
9 2 2 0 1 1 2 5
10 2 2 0 1 2 3 5
11 2 2 0 1 3 4 5
12 2 2 0 1 4 1 5
$EndElements
"""

GMSH41_SQUARE = """$MeshFormat
4.1 0 8
$EndMeshFormat
$Entities
4 4 1 0
1 0 0 0 0
2 1 0 0 0
3 1 1 0 0
4 0 1 0 0
1 0 0 0 1 0 0 0 2 1 -2
2 1 0 0 1 1 0 0 2 2 -3
3 0 1 0 1 1 0 0 2 3 -4
4 0 0 0 0 1 0 0 2 4 -1
1 0 0 0 1 1 0 0 4 1 2 3 4
$EndEntities
$Nodes
5 5 1 5
0 1 0 1
1
0 0 0
0 2 0 1
2
1 0 0
0 3 0 1
3
1 1 0
0 4 0 1
4
0 1 0
2 1 0 1
5
0.5 0.5 0
$EndNodes
$Elements
5 8 1 8
1 1 1 1
1 1 2
1 2 1 1
2 2 3
1 3 1 1
3 3 4
1 4 1 1
4 4 1
2 1 2 4
5 1 2 5
6 2 3 5
7 3 4 5
8 4 1 5
$EndElements
"""

SQUARE_NODES = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float)
SQUARE_TRIS = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])

# Unit cube [0, 1]^3 cut into 6 tetrahedra around the diagonal 0 -> 6 (Kuhn); each has volume 1/6.
CUBE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
CUBE_TETS = np.array([[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6], [0, 5, 1, 6]])


def as_sets(simplices):
    return sorted(tuple(sorted(s)) for s in np.asarray(simplices).tolist())


def assert_square(nodes, simplices):
    assert nodes.shape == (5, 2)
    np.testing.assert_allclose(nodes, SQUARE_NODES)
    assert as_sets(simplices) == as_sets(SQUARE_TRIS)
    assert simplex_measures(nodes, simplices).sum() == pytest.approx(1.0)


@pytest.mark.parametrize("text", [GMSH22_SQUARE, GMSH41_SQUARE], ids=["gmsh22", "gmsh41"])
def test_gmsh_text_with_points_lines_and_triangles(tmp_path, text):
    path = tmp_path / "square.msh"
    path.write_text(text)
    nodes, simplices = read_mesh(path)
    assert_square(nodes, simplices)
    disc = Discretization.build(nodes, simplices)
    assert disc.points.weight.sum() == pytest.approx(1.0)
    assert disc.boundary.measures.sum() == pytest.approx(4.0)


@pytest.mark.parametrize("fmt,binary", [("gmsh22", False), ("gmsh22", True)])
def test_meshio_written_gmsh22_lines_and_triangles(tmp_path, fmt, binary):
    lines = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    mesh = meshio.Mesh(
        np.column_stack([SQUARE_NODES, np.zeros(5)]),
        [("line", lines), ("triangle", SQUARE_TRIS)],
        cell_data={"gmsh:physical": [np.ones(4, int), np.ones(4, int)],
                   "gmsh:geometrical": [np.ones(4, int), np.ones(4, int)]},
    )
    path = tmp_path / "square.msh"
    meshio.write(path, mesh, file_format=fmt, binary=binary)
    assert_square(*read_mesh(str(path)))


def test_meshio_written_gmsh41_triangles(tmp_path):
    path = tmp_path / "square41.msh"
    meshio.write(path, meshio.Mesh(np.column_stack([SQUARE_NODES, np.zeros(5)]), [("triangle", SQUARE_TRIS)]),
                 file_format="gmsh", binary=False)
    assert path.read_text().splitlines()[1].startswith("4.1")
    assert_square(*read_mesh(path))


@pytest.mark.parametrize("fmt,suffix", [("gmsh", ".msh"), ("gmsh22", ".msh"), ("vtu", ".vtu")])
def test_tetra_mesh(tmp_path, fmt, suffix):
    path = tmp_path / f"cube{suffix}"
    mesh = meshio.Mesh(CUBE, [("triangle", np.array([[0, 1, 2], [0, 2, 3]])), ("tetra", CUBE_TETS)]) \
        if fmt == "vtu" else meshio.Mesh(CUBE, [("tetra", CUBE_TETS)])
    meshio.write(path, mesh, file_format=fmt)
    nodes, simplices = read_mesh(path)
    assert nodes.shape == (8, 3)
    np.testing.assert_allclose(nodes, CUBE)
    assert as_sets(simplices) == as_sets(CUBE_TETS)  # the tetrahedra win over the surface triangles
    np.testing.assert_allclose(simplex_measures(nodes, simplices), 1 / 6)
    disc = Discretization.build(nodes, simplices, points_per_simplex=4)
    assert disc.points.weight.sum() == pytest.approx(1.0)
    assert disc.boundary.measures.sum() == pytest.approx(6.0)
    assert len(np.unique(disc.boundary.face_id)) == 6


def test_unused_nodes_dropped_and_renumbered(tmp_path):
    # an extra node (index 0) no triangle uses; the triangles refer to 1..5
    points = np.vstack([[[9.0, 9.0, 0.0]], np.column_stack([SQUARE_NODES, np.zeros(5)])])
    path = tmp_path / "extra.vtu"
    meshio.write(path, meshio.Mesh(points, [("triangle", SQUARE_TRIS + 1)]))
    assert_square(*read_mesh(path))


def test_planar_mesh_with_nonzero_z_is_kept_3d_and_rejected(tmp_path):
    # a tilted triangle surface in 3D is not a 2D body
    path = tmp_path / "tilted.vtu"
    points = np.column_stack([SQUARE_NODES, SQUARE_NODES[:, 0]])
    meshio.write(path, meshio.Mesh(points, [("triangle", SQUARE_TRIS)]))
    with pytest.raises(GeometryError, match="2D simplices in 3D space") as info:
        read_mesh(path)
    assert str(path) in str(info.value)


def test_line_mesh_on_x_axis_is_1d(tmp_path):
    path = tmp_path / "bar.vtu"
    points = np.column_stack([[0.0, 0.5, 1.0, 2.0], np.zeros(4), np.zeros(4)])
    meshio.write(path, meshio.Mesh(points, [("line", np.array([[0, 1], [1, 2], [2, 3]]))]))
    nodes, simplices = read_mesh(path)
    assert nodes.shape == (4, 1)
    assert simplex_measures(nodes, simplices).sum() == pytest.approx(2.0)


def _write_bytes(name, data):
    def make(tmp_path):
        path = tmp_path / name
        path.write_bytes(data)
        return path

    return make


def _write_mesh(name, cells, points=None):
    def make(tmp_path):
        path = tmp_path / name
        pts = np.column_stack([SQUARE_NODES, np.zeros(5)]) if points is None else points
        meshio.write(path, meshio.Mesh(pts, cells))
        return path

    return make


BAD_FILES = {
    "missing": lambda tmp_path: tmp_path / "nowhere.msh",
    "directory": lambda tmp_path: tmp_path,
    "garbage-bytes-msh": _write_bytes("garbage.msh", b"\x00\xff\x13\x89PNG garbage \xfe\xfa"),
    "text-msh": _write_bytes("hello.msh", b"hello\nworld\n"),
    "empty-msh": _write_bytes("empty.msh", b""),
    "truncated-msh": _write_bytes("trunc.msh", b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0\n"),
    # meshio's vtk reader ends in sys.exit(1) on this one
    "garbage-vtk": _write_bytes("garbage.vtk", b"hello\nworld\n"),
    "unknown-extension": _write_bytes("mesh.notamesh", b"1 2 3\n"),
    "quads-only": _write_mesh("quads.vtu", [("quad", np.array([[0, 1, 2, 3]]))]),
    "vertices-only": _write_mesh("vertices.vtu", [("vertex", np.arange(5)[:, None])]),
    "lines-in-a-plane": _write_mesh("lines.vtu", [("line", np.array([[0, 1], [1, 2], [2, 3], [3, 0]]))]),
}


@pytest.mark.parametrize("make", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_bad_file_raises_geometry_error_naming_it(tmp_path, capsys, make):
    path = make(tmp_path)
    with pytest.raises(GeometryError) as info:
        read_mesh(path)
    assert isinstance(info.value, InputError)
    message = str(info.value)
    assert str(path) in message
    assert "\n" not in message
    # meshio's complaints do not leak to the terminal
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
