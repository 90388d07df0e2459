"""Cell sort and neighbour iteration against brute force, 2-D and 3-D, with and without a periodic axis."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from solver.neighbours import (
    CellGrid,
    CellSort,
    Grid,
    cell_of,
    cursor_frame,
    cursor_next,
    periodic_mask,
    stencil_unit,
    unit_cursor,
    unit_frame,
)
from solver.passes import prepare_interaction
from solver.physics.eos import Tait
from solver.state import CI_NP, CI_NPB, CI_SIZE, TYPE_FIXED, TYPE_FLUID, ParticleState, make_code


def _count_kernel(cell_div: int, rows: bool, cull: bool, per: int):
    """Neighbour counter with the force pass's iteration (the same functions: units, their cell cursor, frames)."""
    rows_i = int(rows)
    cull_i = int(cull)

    @wp.kernel(module="unique", enable_backward=False)
    def count_neighbours(grid: Grid, begin: wp.array(dtype=wp.int32), pos: wp.array(dtype=wp.vec3d),
                         posl: wp.array(dtype=wp.vec4), ks2: float, n: int, counts: wp.array(dtype=wp.int32)):
        i = wp.tid()
        if i >= n:
            return
        pa = posl[i]
        cell = cell_of(grid, pos[i])
        nunits = grid.nstencil
        if wp.static(rows):
            nunits = grid.nrows * grid.nseg
        cnt = int(0)
        for side in range(2):
            space = grid.nct * (1 - side)
            for u in range(nunits):
                su = stencil_unit(grid, begin, cell, u, space, wp.static(rows_i), wp.static(cull_i),
                                  wp.vec3(pa[0], pa[1], pa[2]), ks2, wp.static(cell_div), wp.static(per))
                pl = wp.vec3(pa[0], pa[1], pa[2])
                pu = unit_frame(grid, su, pl)
                cur = unit_cursor(su)
                while cur[0] < cur[5]:
                    pu = cursor_frame(grid, cur, pl, pu)
                    for j in range(cur[0], cur[1]):
                        pb = posl[j]
                        dx = wp.vec3(pu[0] - pb[0], pu[1] - pb[1], pu[2] - pb[2])
                        r2 = wp.dot(dx, dx)
                        if r2 <= ks2 and r2 >= 1.0e-18:
                            cnt += 1
                    cur = cursor_next(cur)
        counts[i] = cnt

    return count_neighbours


_COUNT = {(d, r, c, p): _count_kernel(d, r, c, p) for d in (1, 2) for r in (False, True) for c in (False, True)
          for p in (0, 1, 4)}


def _brute_counts(pos: np.ndarray, ks: float, period: np.ndarray, scale: float) -> np.ndarray:
    d = pos[:, None, :] - pos[None, :, :]
    for ax in range(3):
        if period[ax] > 0:
            d[..., ax] -= period[ax] * np.round(d[..., ax] / period[ax])
    r2 = (d**2).sum(-1)
    return ((r2 <= ks * ks * scale) & (r2 >= 1e-18)).sum(1)


@pytest.mark.parametrize("cull", [False, True], ids=["all", "culled"])
@pytest.mark.parametrize("rows", [False, True], ids=["cells", "rows"])
@pytest.mark.parametrize("cell_div", [1, 2], ids=["full", "half"])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic", ["open", "x", "z"])
def test_neighbours_match_brute_force(device, dim, periodic, cell_div, rows, cull):
    """Every particle finds exactly the particles within 2h (pairs within 1e-5 of the radius may go either way),
    with cells of 2h and of h, cell by cell and row by row, with and without culling by the cell bounds, without a
    periodic axis, periodic in x (a row wraps: one segment per cell) and periodic in z (rows wrap as a whole)."""
    axis = {"open": None, "x": 0, "z": 2}[periodic]
    rng = np.random.default_rng(1 + dim + 2 * (axis or 0))
    n = 400 if dim == 2 else 700
    ks = 0.05
    lo, hi = np.array([1000.0, 0.0, -1.0]), np.array([1000.37, 0.3, -0.8])  # far from the origin (precision)
    if dim == 2:
        hi[1] = 0.0
    pos = lo + rng.random((n, 3)) * (hi - lo)
    ptype = np.where(rng.random(n) < 0.3, TYPE_FIXED, TYPE_FLUID).astype(np.uint32)
    dmin = lo - 0.01 * np.array([1, 0, 1])
    dmax = hi + 0.01 * np.array([1, 0, 1])
    if axis is not None:
        dmin[axis], dmax[axis] = lo[axis], hi[axis]
    if dim == 3:
        dmin[1], dmax[1] = lo[1] - 0.01, hi[1] + 0.01
    flags = tuple(ax == axis for ax in range(3))
    cells = CellGrid(dmin, dmax, ks / cell_div, dim, flags, cell_div)
    st = ParticleState(n, {"verlet"}, device)
    st.n = n
    perm = rng.permutation(n)
    st.upload("idp", np.arange(n, dtype=np.uint32)[perm])
    st.upload("pos", pos[perm])
    st.upload("code", make_code(ptype[perm]))
    st.upload("velrho", np.tile(np.array([0, 0, 0, 1000.0], np.float32), (n, 1)))
    ctl_i = wp.zeros(CI_SIZE, dtype=wp.int32, device=device)
    sorter = CellSort(st, cells, ctl_i)
    sorter.sort()
    ep = Tait.Params()
    Tait.fill(ep, 1e5, 1000.0, 7.0)
    wp.launch(prepare_interaction, dim=n, inputs=[cells.grid, st.pos, st.velrho, ep, ctl_i, st.posl],
              device=device)
    counts = wp.zeros(n, dtype=wp.int32, device=device)
    wp.launch(_COUNT[(cell_div, rows, cull, periodic_mask(flags))], dim=n, inputs=[cells.grid, sorter.begin, st.pos, st.posl, ks * ks, n, counts],
              device=device)
    ci = ctl_i.numpy()
    assert ci[CI_NP] == n and ci[CI_NPB] == int((ptype == TYPE_FIXED).sum())
    # sorted by key (the keys' bytes are reused after the sort, so they are recomputed here from the positions)
    pos_sorted, code_sorted = st.download("pos"), st.download("code")
    c = np.clip(np.floor((pos_sorted - cells.dmin) / cells.scell).astype(np.int64), 0, np.array(cells.ncells) - 1)
    keys = c[:, 0] + cells.ncells[0] * (c[:, 1] + cells.ncells[1] * c[:, 2])
    keys = keys + cells.nct * ((code_sorted & 3) == TYPE_FLUID)
    assert (np.diff(keys) >= 0).all()
    idp = st.download("idp")
    assert np.array_equal(np.sort(idp), np.arange(n))
    assert np.allclose(st.download("pos"), pos[idp])  # rows carried with their particle
    code = st.download("code")
    assert ((code[: ci[CI_NPB]] & 3) == TYPE_FIXED).all() and ((code[ci[CI_NPB]:] & 3) == TYPE_FLUID).all()
    period = cells.period
    lo_c = _brute_counts(pos[idp], ks, period, 1 - 1e-5)
    hi_c = _brute_counts(pos[idp], ks, period, 1 + 1e-5)
    got = counts.numpy()
    assert ((got >= lo_c) & (got <= hi_c)).all(), f"{np.count_nonzero((got < lo_c) | (got > hi_c))} mismatches"
    assert got.mean() > 3  # the test sees real neighbourhoods


def test_periodic_axis_needs_a_full_stencil():
    """A periodic length below 3 cells of 2h (5 cells of h in half mode) is refused with a clear error."""
    from formats.errors import ConfigError

    with pytest.raises(ConfigError, match="at least 3"):
        CellGrid(np.zeros(3), np.array([0.1, 0.0, 1.0]), 0.05, 2, (True, False, False))
    with pytest.raises(ConfigError, match="at least 5"):
        CellGrid(np.zeros(3), np.array([0.2, 0.0, 1.0]), 0.05, 2, (True, False, False), cell_div=2)
    CellGrid(np.zeros(3), np.array([0.25, 0.0, 1.0]), 0.05, 2, (True, False, False), cell_div=2)

# ruff: noqa: UP018, RUF046  (Warp kernels: typed literals declare dynamic loop variables)
