"""Synthetic DualSPHysics-layout data folders (Part_Head.ibi4, Part_XXXX.bi4, PartOut) with analytic fields.

Written through formats.partdata, so the files are exactly what our solver and DualSPHysics write; particles are
stored in a shuffled order (the solver's order is not by id) to exercise the id-based type and mk logic.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from formats import partdata as pd

RHOP0 = 1000.0
GAMMA = 7.0
B = 1.0e5


def lattice(lo: Sequence[float], hi: Sequence[float], dp: float, dim: int) -> np.ndarray:
    """Regular lattice points lo + dp*(i + 1/2) inside [lo, hi) (y = 0 plane in 2-D)."""
    axes = [np.arange(lo[k] + dp / 2, hi[k], dp) for k in range(3)]
    if dim == 2:
        axes[1] = np.array([0.0])
    x, y, z = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def write_case(
    folder: Path,
    vel_fn: Callable[[np.ndarray, float], np.ndarray],
    times: Sequence[float] = (0.0, 0.1, 0.2),
    dim: int = 3,
    dp: float = 0.02,
    fluid_box: tuple[Sequence[float], Sequence[float]] = ((0, 0, 0), (0.4, 0.4, 0.4)),
    hdp: float = 1.5,
    pos_fn: Callable[[np.ndarray, float], np.ndarray] | None = None,
    rhop_fn: Callable[[np.ndarray, float], np.ndarray] | None = None,
    head: bool = True,
    cparts: Sequence[int] | None = None,
    excluded: dict[int, np.ndarray] | None = None,
    seed: int = 0,
) -> dict:
    """Write a data folder: one fixed layer below the fluid (mk 10) and a fluid lattice (mk 1).

    Args:
        folder: the data folder (created).
        vel_fn: velocity field vel(pos, t) -> (N, 3).
        times: PART times [s]; cparts their numbers (default 0, 1, 2, ...).
        dim: 2 or 3; dp: spacing [m]; hdp: h/dp.
        pos_fn: moves the fluid: pos(pos0, t); rhop_fn: density rho(pos, t) (default rho0).
        head: write Part_Head.ibi4 (else the tools must find the blocks elsewhere).
        excluded: cpart -> ids of fluid particles removed from that PART on (written to PartOut_000.obi4).
    Returns:
        dict with dp, h, nbound, nfluid, and the fluid ids.
    """
    folder.mkdir(parents=True, exist_ok=True)
    lo, hi = np.asarray(fluid_box[0], float), np.asarray(fluid_box[1], float)
    fluid0 = lattice(lo, hi, dp, dim)
    blo, bhi = lo.copy(), hi.copy()
    blo[2], bhi[2] = lo[2] - dp, lo[2]
    bound = lattice(blo, bhi, dp, dim)
    nb, nf = len(bound), len(fluid0)
    h = hdp * dp
    mass = RHOP0 * dp**dim
    info = pd.CaseInfo(app_name="synthetic", case_name="Synth", data2d=dim == 2, data2d_posy=0.0, dp=dp, h=h, b=B,
                       rhop0=RHOP0, gamma=GAMMA, massbound=mass, massfluid=mass, case_np=nb + nf, case_nfixed=nb,
                       case_nfluid=nf, case_pos_min=tuple(np.r_[blo[:2], blo[2]]), case_pos_max=tuple(hi),
                       peri_mode=0, axis_div=0, symmetry=False, splitting=False)
    if head:
        ph = pd.PartHead(app_name="synthetic", case_name="Synth", data2d=dim == 2, data2d_posy=0.0, dp=dp, h=h, b=B,
                         gamma=GAMMA, rhop_zero=RHOP0, massbound=mass, massfluid=mass, gravity=(0.0, 0.0, -9.81),
                         case_np=nb + nf, case_nfixed=nb, case_nfluid=nf,
                         mk_blocks=[pd.MkBlockInfo(0, 10, 0, nb, 0), pd.MkBlockInfo(3, 1, 0, nf, nb)])
        pd.write_part_head(folder / "Part_Head.ibi4", ph)
    rng = np.random.default_rng(seed)
    cparts = list(range(len(times))) if cparts is None else list(cparts)
    ids_all = np.arange(nb + nf, dtype=np.uint32)
    gone = np.zeros(nb + nf, dtype=bool)
    out_writer = None
    if excluded is not None:
        out_writer = pd.PartOutWriter(folder, pd.PartOutInfo.from_case_info(info), overwrite=True)
    for c, t in zip(cparts, times, strict=True):
        fpos = pos_fn(fluid0, t) if pos_fn is not None else fluid0
        pos = np.concatenate([bound, fpos])
        vel = np.concatenate([np.zeros((nb, 3)), vel_fn(fpos, t)]).astype(np.float32)
        rho = np.full(nb + nf, RHOP0, dtype=np.float32)
        if rhop_fn is not None:
            rho[nb:] = rhop_fn(fpos, t)
        if excluded is not None and c in excluded:
            new = np.asarray(excluded[c], dtype=np.int64)
            out_writer.append(c, t, new.astype(np.uint32), pos[new], vel[new], rho[new],
                              np.ones(len(new), dtype=np.uint8))
            gone[new] = True
        keep = np.nonzero(~gone)[0]
        order = np.concatenate([keep[keep < nb], rng.permutation(keep[keep >= nb])])  # boundary first, as the solver
        part = pd.PartData(cpart=c, time_step=t, step=10 * c, nout=0, idp=ids_all[order], pos=pos[order],
                           vel=vel[order], rhop=rho[order], pos_double=True)
        pd.write_part(pd.part_file_name(folder, c), info, part)
    return {"dp": dp, "h": h, "nbound": nb, "nfluid": nf, "fluid0": fluid0, "mass": mass}


# analytic velocity fields shared by the postproc tests
OMEGA = 2.0  # rotation rate of the rotating field [rad/s]
CENTRE = np.array([0.2, 0.2, 0.2])


def rotating(pos: np.ndarray, t: float) -> np.ndarray:
    """Solid-body rotation about the vertical axis through CENTRE: u = -w (y - yc), v = w (x - xc), w = 0."""
    v = np.zeros_like(pos)
    v[:, 0] = -OMEGA * (pos[:, 1] - CENTRE[1])
    v[:, 1] = OMEGA * (pos[:, 0] - CENTRE[0])
    return v


def uniform(pos: np.ndarray, t: float) -> np.ndarray:
    """Uniform velocity (1, 0.5, -0.25) m/s."""
    return np.tile([1.0, 0.5, -0.25], (len(pos), 1))
