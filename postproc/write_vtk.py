"""Write particle and point sets as legacy VTK (ParaView opens them) through formats.vtk, atomically.

Array names follow DualSPHysics's PartVTK output (``Idp``, ``Vel``, ``Rhop``, ``Press``, ``Type``, ``Mk``) so
ParaView state files made for DualSPHysics results keep working; positions are stored in single precision, as
DualSPHysics's VTK files do.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from formats import vtk

__all__ = ["write_mesh_vtk", "write_points_vtk"]


def write_points_vtk(path: str | os.PathLike, points: np.ndarray, point_data: Mapping[str, np.ndarray],
                     binary: bool = True) -> Path:
    """Write particles/points as VTK vertices with per-point arrays ((N,) scalars or (N, 3) vectors).

    Raises:
        WriteError: missing folder, unwritable file, or an array whose length is not N.
    """
    p = Path(path)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3).astype(np.float32)
    vtk.write_points(p, pts, dict(point_data), binary=binary)
    return p


def write_mesh_vtk(path: str | os.PathLike, vertices: np.ndarray, faces: np.ndarray,
                   cell_data: Mapping[str, np.ndarray] | None = None, binary: bool = True) -> Path:
    """Write a triangle or quad surface mesh with per-face arrays."""
    p = Path(path)
    vtk.write_mesh(p, np.asarray(vertices, dtype=np.float64), faces, cell_data=cell_data, binary=binary)
    return p
