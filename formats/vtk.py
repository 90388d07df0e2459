"""Write legacy VTK files (point clouds and surface meshes) through meshio, atomically, for ParaView.

Point clouds are unstructured grids with one VTK_VERTEX cell per point, the layout DualSPHysics' own VTK output
uses, so ParaView shows them without a Glyph filter. Files are written in legacy format version 4.2 (readable by
every ParaView and VTK release, unlike 5.1), binary by default.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path

import meshio
import meshio.vtk
import numpy as np

from .atomic import atomic_path
from .errors import WriteError

__all__ = ["read", "write_mesh", "write_points"]

#: dtypes legacy VTK stores (others are converted: bool -> uint8, float16 -> float32)
_VTK_DTYPES = {np.dtype(t) for t in ("uint8", "int8", "uint16", "int16", "uint32", "int32", "uint64", "int64",
                                     "float32", "float64")}
_NAME = re.compile(r"\S+")


def _field(name: str, a: object, n: int, path: Path) -> np.ndarray:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise WriteError(f"{path}: field name {name!r} must be non-empty without spaces (legacy VTK)")
    arr = np.asarray(a)
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    elif arr.dtype.kind == "f" and arr.dtype not in _VTK_DTYPES:
        arr = arr.astype(np.float32)
    if arr.dtype not in _VTK_DTYPES:
        raise WriteError(f"{path}: field {name!r} has dtype {arr.dtype}; expected a numeric dtype")
    if arr.ndim == 0 or arr.shape[0] != n:
        raise WriteError(f"{path}: field {name!r} has {arr.shape[0] if arr.ndim else 0} values, expected {n} "
                         "(one per point)")
    if arr.ndim > 2:
        raise WriteError(f"{path}: field {name!r} has shape {arr.shape}; expected (N,) or (N, k)")
    return np.ascontiguousarray(arr.astype(arr.dtype.newbyteorder("="), copy=False))


def _write(path: Path, mesh: meshio.Mesh, binary: bool, overwrite: bool) -> None:
    with atomic_path(path, overwrite=overwrite) as tmp:
        meshio.vtk.write(str(tmp), mesh, fmt_version="4.2", binary=binary)


def write_points(path: str | os.PathLike, points: np.ndarray, point_data: Mapping[str, np.ndarray] | None = None,
                 binary: bool = True, overwrite: bool = True) -> None:
    """Write a point cloud as a legacy ``.vtk`` unstructured grid of VTK_VERTEX cells.

    Args:
        path: output file (``.vtk``); written atomically.
        points: (N, 3) positions [m]; float64 is kept, other dtypes become float32.
        point_data: field name -> (N,) scalars or (N, 3) vectors (e.g. ``{"Idp": uint32, "Vel": (N,3) float32}``);
            dtypes are kept (bool becomes uint8).
        binary: binary (default, compact) or ASCII legacy VTK.
        overwrite: False refuses to replace an existing file.
    """
    p = Path(path)
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise WriteError(f"{p}: points must have shape (N, 3), got {pts.shape}")
    if pts.dtype != np.float64:
        pts = pts.astype(np.float32)
    n = len(pts)
    data = {k: _field(k, v, n, p) for k, v in (point_data or {}).items()}
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(n, 1))] if n else []
    _write(p, meshio.Mesh(np.ascontiguousarray(pts), cells, point_data=data), binary, overwrite)


def write_mesh(path: str | os.PathLike, vertices: np.ndarray, faces: np.ndarray,
               cell_data: Mapping[str, np.ndarray] | None = None, binary: bool = True,
               overwrite: bool = True) -> None:
    """Write a surface mesh (triangles (M, 3) or quads (M, 4) of vertex indices) as legacy ``.vtk``.

    Args:
        vertices: (V, 3) coordinates [m].
        faces: (M, 3) or (M, 4) integer vertex indices, 0-based.
        cell_data: field name -> (M,) or (M, k) values per face.
    """
    p = Path(path)
    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise WriteError(f"{p}: vertices must have shape (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] not in (3, 4) or (f.size and f.dtype.kind not in "iu"):
        raise WriteError(f"{p}: faces must be integer arrays of shape (M, 3) or (M, 4), got {f.shape} {f.dtype}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise WriteError(f"{p}: face indices must lie in [0, {len(v) - 1}], found [{f.min()}, {f.max()}]")
    kind = "triangle" if f.shape[1] == 3 else "quad"
    cells = [(kind, f.astype(np.int64))] if len(f) else []
    cd = {k: [_field(k, a, len(f), p)] for k, a in (cell_data or {}).items()} if len(f) else {}
    pts = v if v.dtype == np.float64 else v.astype(np.float32)
    _write(p, meshio.Mesh(np.ascontiguousarray(pts), cells, cell_data=cd), binary, overwrite)


def read(path: str | os.PathLike) -> meshio.Mesh:
    """Read a VTK file back with meshio (tests and tools)."""
    return meshio.read(str(path))
