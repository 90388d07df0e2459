"""Legacy VTK output via meshio: points with VTK_VERTEX cells and meshes survive a round trip (dtype, shape,
values), and bad input is refused before anything is written."""

from __future__ import annotations

import numpy as np
import pytest

from formats import vtk
from formats.errors import WriteError


@pytest.mark.parametrize("binary", [True, False])
def test_points_round_trip(tmp_path, binary):
    rng = np.random.default_rng(0)
    pts = rng.random((7, 3))
    data = {"Idp": np.arange(7, dtype=np.uint32), "Vel": rng.random((7, 3)).astype(np.float32),
            "Rhop": rng.random(7).astype(np.float32), "Type": np.array([0, 0, 1, 2, 3, 3, 3], np.uint8),
            "Mk": np.arange(7, dtype=np.int32), "Excluded": np.array([True, False] * 3 + [True])}
    before = {k: v.copy() for k, v in data.items()}
    p = tmp_path / "PartFluid_0000.vtk"
    vtk.write_points(p, pts, data, binary=binary)
    assert p.read_bytes().startswith(b"# vtk DataFile Version 4.2")
    m = vtk.read(p)
    np.testing.assert_array_equal(m.points, pts)
    assert m.cells[0].type == "vertex" and m.cells[0].data.ravel().tolist() == list(range(7))
    for k, v in data.items():
        got = m.point_data[k]
        want = v.astype(np.uint8) if v.dtype == bool else v
        assert got.dtype.newbyteorder("=") == want.dtype and got.shape == want.shape, k
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(v, before[k])  # input untouched
    assert sorted(x.name for x in tmp_path.iterdir()) == ["PartFluid_0000.vtk"]


def test_float32_points_and_empty_cloud(tmp_path):
    vtk.write_points(tmp_path / "a.vtk", np.ones((2, 3), np.float32))
    assert vtk.read(tmp_path / "a.vtk").points.dtype.newbyteorder("=") == np.float32
    vtk.write_points(tmp_path / "e.vtk", np.zeros((0, 3)), {"Idp": np.zeros(0, np.uint32)})
    assert len(vtk.read(tmp_path / "e.vtk").points) == 0


def test_mesh_round_trip(tmp_path):
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    vtk.write_mesh(tmp_path / "m.vtk", v, f, {"mk": np.array([10, 11], np.int32)})
    m = vtk.read(tmp_path / "m.vtk")
    np.testing.assert_array_equal(m.points, v)
    assert m.cells[0].type == "triangle" and m.cells[0].data.tolist() == f.tolist()
    assert m.cell_data["mk"][0].tolist() == [10, 11]
    vtk.write_mesh(tmp_path / "q.vtk", v, np.array([[0, 1, 2, 3]]))
    assert vtk.read(tmp_path / "q.vtk").cells[0].type == "quad"


@pytest.mark.parametrize("call, message", [
    (lambda p: vtk.write_points(p, np.zeros((3, 2))), r"shape \(N, 3\)"),
    (lambda p: vtk.write_points(p, np.zeros((3, 3)), {"Vel": np.zeros((2, 3))}), "has 2 values, expected 3"),
    (lambda p: vtk.write_points(p, np.zeros((3, 3)), {"bad name": np.zeros(3)}), "without spaces"),
    (lambda p: vtk.write_points(p, np.zeros((3, 3)), {"s": np.array(["a", "b", "c"])}), "numeric dtype"),
    (lambda p: vtk.write_mesh(p, np.zeros((3, 3)), np.array([[0, 1, 5]])), "indices must lie"),
    (lambda p: vtk.write_mesh(p, np.zeros((3, 3)), np.array([[0.0, 1, 2]])), "integer arrays"),
])
def test_bad_input_writes_nothing(tmp_path, call, message):
    p = tmp_path / "x.vtk"
    with pytest.raises(WriteError, match=message):
        call(p)
    assert list(tmp_path.iterdir()) == []


def test_overwrite_refused(tmp_path):
    p = tmp_path / "x.vtk"
    p.write_text("mine")
    with pytest.raises(WriteError, match="exists"):
        vtk.write_points(p, np.zeros((1, 3)), overwrite=False)
    assert p.read_text() == "mine"
