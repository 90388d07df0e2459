"""Export a Part series to one HDF5 file (h5py) with units and case metadata, for analysis outside DualSPHysics tools.

Layout (``format = "warpsph-parts/1"``)::

    /                       attrs: format, case_name, app_name, source, dp, h, b, rhop0, gamma, massbound,
                                   massfluid, data2d, data2dposy, gravity, kernel, casenp, nfixed, nmoving,
                                   nfloat, nfluid, created_by
    /mkblocks               compound dataset (type, mk, mktype, begin, count)
    /cparts, /times         (T,) PART numbers and times [s]
    /parts/Part_XXXX        attrs: cpart, time [s], step, nout, np
        idp (N,) uint32, pos (N,3) float64 [m], vel (N,3) float32 [m/s], rhop (N,) float32 [kg/m^3],
        press (N,) float32 [Pa], type (N,) uint8, mk (N,) int32      every dataset has a "units" attribute

h5py is imported only when a file is written; the file is written under a temporary name and renamed.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from formats.atomic import atomic_path
from formats.errors import ConfigError, WriteError
from postproc.reader import CaseMeta, Part

__all__ = ["FORMAT", "HDF5_VARS", "write_parts_hdf5"]

FORMAT = "warpsph-parts/1"
#: variable -> (dataset name, units)
HDF5_VARS = {"idp": ("idp", ""), "pos": ("pos", "m"), "vel": ("vel", "m/s"), "rhop": ("rhop", "kg/m^3"),
             "press": ("press", "Pa"), "type": ("type", "0 fixed, 1 moving, 2 floating, 3 fluid"), "mk": ("mk", ""),
             "mass": ("mass", "kg")}


def _h5py():
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - h5py is a declared dependency
        raise ConfigError(f"HDF5 export needs h5py ({exc})") from None
    return h5py


def _values(part: Part, meta: CaseMeta, name: str) -> np.ndarray:
    if name == "press":
        return meta.pressure(part.rhop)
    if name == "type":
        return part.ptype
    if name == "mass":
        return meta.mass_of(part.ptype, part.mk).astype(np.float32)
    return getattr(part, name)


def write_parts_hdf5(path: str | os.PathLike, parts: Iterable[Part], meta: CaseMeta,
                     variables: Sequence[str] = ("idp", "pos", "vel", "rhop", "press", "type", "mk"),
                     compression: bool = True, created_by: str = "part2hdf5") -> int:
    """Write the PARTs into one HDF5 file; return the number of PARTs written.

    Args:
        path: output ``.h5`` file (replaced atomically).
        parts: the PARTs, in order.
        meta: case constants stored as root attributes.
        variables: datasets per PART (keys of HDF5_VARS).
        compression: gzip level 4 with shuffle (about 2-3x smaller, slower to write).
    """
    bad = [v for v in variables if v not in HDF5_VARS]
    if bad:
        raise ConfigError(f"HDF5 variables {', '.join(bad)} unknown; expected {', '.join(HDF5_VARS)}")
    h5py = _h5py()
    p = Path(path)
    n = 0
    kw = {"compression": "gzip", "compression_opts": 4, "shuffle": True} if compression else {}
    try:
        with atomic_path(p) as tmp, h5py.File(tmp, "w") as f:
            a = f.attrs
            a["format"] = FORMAT
            a["created_by"] = created_by
            for k in ("case_name", "app_name", "source", "kernel"):
                a[k] = str(getattr(meta, k))
            for k in ("dp", "h", "b", "rhop0", "gamma", "massbound", "massfluid", "data2dposy"):
                a[k] = float(getattr(meta, k))
            for k in ("casenp", "nfixed", "nmoving", "nfloat", "nfluid"):
                a[k] = int(getattr(meta, k))
            a["data2d"] = bool(meta.data2d)
            a["gravity"] = np.asarray(meta.gravity, dtype=np.float64)
            units = {"dp": "m", "h": "m", "b": "Pa", "rhop0": "kg/m^3", "massbound": "kg", "massfluid": "kg",
                     "gravity": "m/s^2", "data2dposy": "m"}
            a["units"] = ";".join(f"{k}={v}" for k, v in units.items())
            dt = np.dtype([("type", "S8"), ("mk", "i4"), ("mktype", "i4"), ("begin", "i8"), ("count", "i8")])
            blocks = np.array([(b.type.encode(), b.mk, b.mktype, b.begin, b.count) for b in meta.mkblocks], dtype=dt)
            f.create_dataset("mkblocks", data=blocks)
            g = f.create_group("parts")
            cparts, times = [], []
            for part in parts:
                pg = g.create_group(f"Part_{part.cpart:04d}")
                pg.attrs.update({"cpart": part.cpart, "time": part.time, "step": part.step, "nout": part.nout,
                                 "np": part.n})
                for v in variables:
                    name, unit = HDF5_VARS[v]
                    data = np.asarray(_values(part, meta, v))
                    ds = pg.create_dataset(name, data=data, **(kw if data.size else {}))
                    ds.attrs["units"] = unit
                cparts.append(part.cpart)
                times.append(part.time)
                n += 1
            f.create_dataset("cparts", data=np.asarray(cparts, dtype=np.int64))
            ds = f.create_dataset("times", data=np.asarray(times, dtype=np.float64))
            ds.attrs["units"] = "s"
    except OSError as exc:
        raise WriteError(f"{p}: cannot write the HDF5 file ({exc.strerror or exc})") from None
    return n
