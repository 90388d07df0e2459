"""Cell grid, device cell sort and the neighbour-cell iteration every pass uses (sph-core.md 8.1-8.3).

Layout (as DualSPHysics): sort key = linear cell index ``cx + ncx*(cy + ncy*cz)`` (x fastest) for boundary particles,
``nct + cell`` for fluid particles, ``2 nct`` for excluded particles (kept at the tail until the next snapshot
records them) and ``2 nct + 1`` for inactive particles (inlet buffers) and ``2 nct + 2`` for dead ones (excluded and already
reported, or deleted by an inout zone: cut off at the next snapshot). One ``wp.utils.radix_sort_pairs`` orders the
keys; ``begin[k]`` (CSR, one binary search per key) gives the particle range of key k, so ``np = begin[2 nct]`` and
``npb = begin[nct]``; then every sorted state array is gathered through the permutation. When every boundary particle
is fixed, the sorts after the first leave the boundary block where it is and sort only the rows after it
(:meth:`CellSort.hold_boundary`: the same order, fewer rows). The keys are not kept: the
passes take a particle's cell from its position (:func:`cell_of`, as the key was computed), so the keys' bytes serve
the gathers (``solver.state`` work block).

Periodic axes use wrapped cell indices instead of copies: the period L is split into ``nc = floor(L/2h) >= 3`` cells
of size ``L/nc >= 2h``, so a neighbour in the wrapped cell ``c+o`` is at ``posl_b + o*scell`` in the frame of a and
the pair offset needs no period vector.

Cells are 2h (CellMode full, ``sdiv`` = 1) or h (half, ``sdiv`` = 2) wide; the stencil reaches ``sdiv`` cells on each
side. Two iterations exist (:class:`solver.passes.ForceTuning` picks one): cell by cell (:func:`stencil_offset`,
:func:`cell_range`: the cell offset is constant over each loop), or row by row ((2 sdiv + 1) rows in 2-D,
(2 sdiv + 1)^2 in 3-D, :func:`row_offset`), each row's cells taken as ONE contiguous particle range (x is the fastest
key index, sph-core.md 8.3; :func:`row_segment`), the neighbour's x cell offset then coming from the row's cell
boundaries (a :class:`UnitCursor` steps through them: one inner loop per cell). :func:`stencil_unit`
gives either kind of unit to the passes. A periodic x axis wraps the row,
so there each cell is its own segment.
"""

# no `from __future__ import annotations`: Warp resolves kernel annotations at definition time
import math

import numpy as np
import warp as wp

from formats.errors import ConfigError

from .loads import load_i32
from .state import CI_FROZEN, CI_NP, CI_NPB, CI_STOP, DEAD_BIT, INACTIVE_BIT, OUT_MASK, TYPE_FLUID, TYPE_MASK

# forward-only kernels: no adjoint code (compiles ~4x faster on the CPU backend)
wp.set_module_options({"enable_backward": False})



@wp.struct
class Grid:
    """Cell grid: the real domain (``dmin``, ``dmax``: exclusion, periodic wrap), the cells' origin ``cmin`` and
    per-axis cell size and count (the cells cover the case's particles, :class:`CellGrid`), periodic flags."""

    dmin: wp.vec3d
    dmax: wp.vec3d
    cmin: wp.vec3d
    scelld: wp.vec3d
    scell: wp.vec3
    ncx: int
    ncy: int
    ncz: int
    nct: int
    px: int
    py: int
    pz: int
    dim: int
    sdiv: int
    nstencil: int
    nrows: int
    nseg: int


#: one stencil row's particle range: start, end, x offset of its first cell, the 4 following cells' first indices
#: (``end`` where the row has no such cell), unused
RowRange = wp.types.vector(length=8, dtype=wp.int32)

#: one unit of a pass's neighbour loop (a stencil cell or a row segment): the RowRange fields, then (oy, oz)
StencilUnit = wp.types.vector(length=10, dtype=wp.int32)


@wp.func
def in_box(x: wp.vec3d, lo: wp.vec3d, hi: wp.vec3d) -> bool:
    """Whether x lies in the axis-aligned box [lo, hi] (faces included)."""
    return x[0] >= lo[0] and x[0] <= hi[0] and x[1] >= lo[1] and x[1] <= hi[1] and x[2] >= lo[2] and x[2] <= hi[2]


@wp.func
def in_any_box(x: wp.vec3d, lo: wp.array(dtype=wp.vec3d), hi: wp.array(dtype=wp.vec3d), nbox: int) -> bool:
    """Whether x lies in one of the first nbox boxes [lo[k], hi[k]]."""
    for k in range(nbox):
        if in_box(x, lo[k], hi[k]):
            return True
    return False


@wp.func
def cell_of(grid: Grid, pos: wp.vec3d) -> wp.vec3i:
    """Cell indices of a position, clamped to the grid: a particle beyond the cells (inside the domain, outside the
    case's extent) belongs to the edge cell, whose stencil still holds all its neighbours (:class:`CellGrid`)."""
    cx = int(wp.floor((pos[0] - grid.cmin[0]) / grid.scelld[0]))
    cy = int(wp.floor((pos[1] - grid.cmin[1]) / grid.scelld[1]))
    cz = int(wp.floor((pos[2] - grid.cmin[2]) / grid.scelld[2]))
    return wp.vec3i(wp.clamp(cx, 0, grid.ncx - 1), wp.clamp(cy, 0, grid.ncy - 1), wp.clamp(cz, 0, grid.ncz - 1))


@wp.func
def cell_corner(grid: Grid, cell: wp.vec3i) -> wp.vec3d:
    """Lower corner of a cell [m], double."""
    return wp.vec3d(grid.cmin[0] + wp.float64(cell[0]) * grid.scelld[0],
                    grid.cmin[1] + wp.float64(cell[1]) * grid.scelld[1],
                    grid.cmin[2] + wp.float64(cell[2]) * grid.scelld[2])


@wp.func
def cull_point(grid: Grid, pl: wp.vec3) -> wp.vec3:
    """The point the culling measures from: a's cell-local position clamped into its cell.

    Equal to ``pl`` for a particle inside its cell. One beyond the cells (clamped into an edge cell by
    :func:`cell_of`) lies outside it; measured from the clamped point, the gap to any stencil slab never exceeds the
    true distance to a particle in (or clamped into) that slab, so the culling stays conservative.
    """
    return wp.vec3(wp.clamp(pl[0], 0.0, grid.scell[0]), wp.clamp(pl[1], 0.0, grid.scell[1]),
                   wp.clamp(pl[2], 0.0, grid.scell[2]))


@wp.func
def _wrap(c: int, n: int, periodic: int) -> int:
    """Wrapped index on a periodic axis, -1 when outside a non-periodic axis."""
    if c < 0:
        if periodic != 0:
            return c + n
        return -1
    if c >= n:
        if periodic != 0:
            return c - n
        return -1
    return c


@wp.func
def cell_range(grid: Grid, begin: wp.array(dtype=wp.int32), cell: wp.vec3i, ox: int, oy: int, oz: int,
               space: int, per: int) -> wp.vec2i:
    """Particle index range [start, end) of the stencil cell ``cell + (ox, oy, oz)`` in key space ``space``.

    ``space`` is 0 for boundary particles and ``nct`` for fluid particles; an offset outside a non-periodic axis
    gives an empty range. The neighbour b of this cell is at ``posl_b + (ox, oy, oz) * scell`` in a's cell frame.
    ``per`` is the grid's periodic axes as a compile-time mask (:func:`periodic_mask`).
    """
    cx = _wrap(cell[0] + ox, grid.ncx, per & 1)
    cy = _wrap(cell[1] + oy, grid.ncy, per & 2)
    cz = _wrap(cell[2] + oz, grid.ncz, per & 4)
    if cx < 0 or cy < 0 or cz < 0:
        return wp.vec2i(0, 0)
    k = space + cx + grid.ncx * (cy + grid.ncy * cz)
    return wp.vec2i(load_i32(begin, k), load_i32(begin, k + 1))


@wp.func
def stencil_offset(grid: Grid, c: int, sdiv: int) -> wp.vec3i:
    """Offset (ox, oy, oz) of stencil cell c in [0, nstencil): x fastest (each row's cells are consecutive keys).

    ``sdiv`` is ``grid.sdiv`` given as a compile-time constant by the pass (``wp.static``): the divisions by
    2 sdiv + 1 then compile to multiplications (a run-time integer division is ~20 GPU instructions, per unit).
    Passes loop ``for c in range(grid.nstencil)`` with a runtime bound on purpose: Warp unrolls constant-range loops
    whose body holds ``wp.static`` calls, which would copy the pair body 9 (2-D) or 27 (3-D) times.
    """
    w = 2 * sdiv + 1
    ox = c % w - sdiv
    if grid.dim == 2:
        return wp.vec3i(ox, 0, c / w - sdiv)
    return wp.vec3i(ox, (c / w) % w - sdiv, c / (w * w) - sdiv)


@wp.func
def row_offset(grid: Grid, r: int, sdiv: int) -> wp.vec2i:
    """(oy, oz) of stencil row r in [0, nrows): y fastest (2-D: oy = 0), the order of the former cell-by-cell loop;
    ``sdiv`` as in :func:`stencil_offset`."""
    w = 2 * sdiv + 1
    if grid.dim == 2:
        return wp.vec2i(0, r - sdiv)
    return wp.vec2i(r % w - sdiv, r / w - sdiv)


@wp.func
def _slab_gap(p: float, o: int, size: float) -> float:
    """Distance from local coordinate p (in a's cell, [0, size)) to the slab of cells at offset o on that axis."""
    return wp.max(0.0, wp.max(float(o) * size - p, p - float(o + 1) * size))


@wp.func
def row_window(grid: Grid, pl: wp.vec3, ks2: float, oy: int, oz: int) -> wp.vec2i:
    """x cell offsets (first, last) of row (oy, oz) that can hold a neighbour of the particle at cell-local position
    ``pl`` within sqrt(ks2), clamped to the stencil; first > last when the whole row is out of reach.

    Conservative: the reach is enlarged by 1e-4 relative (float rounding of the local positions), so no pair within
    2h is ever skipped; the pair test itself decides.
    """
    dy = _slab_gap(pl[1], oy, grid.scell[1])
    dz = _slab_gap(pl[2], oz, grid.scell[2])
    rem = ks2 * 1.0002 - dy * dy - dz * dz
    if rem < 0.0:
        return wp.vec2i(1, 0)
    rx = wp.sqrt(rem)
    oxa = wp.max(int(wp.floor((pl[0] - rx) / grid.scell[0])), -grid.sdiv)
    oxb = wp.min(int(wp.floor((pl[0] + rx) / grid.scell[0])), grid.sdiv)
    return wp.vec2i(oxa, oxb)


@wp.func
def row_segment(grid: Grid, begin: wp.array(dtype=wp.int32), cell: wp.vec3i, oy: int, oz: int, space: int,
                seg: int, window: wp.vec2i, per: int) -> RowRange:
    """Particle range of segment ``seg`` (< nseg) of the stencil row ``(oy, oz)`` around ``cell`` in key space ``space``.

    ``space`` is 0 for boundary particles and ``nct`` for fluid particles. Without a periodic x axis the row is one
    segment: cells ``cx + window[0] .. cx + window[1]`` (the whole stencil width, or :func:`row_window`'s reach)
    clipped to the grid, consecutive keys; with one, each wrapped cell is a segment. A row outside a non-periodic y/z
    axis, or with an empty window, is empty. ``per``: the periodic axes, a compile-time mask (:func:`periodic_mask`).
    """
    cy = _wrap(cell[1] + oy, grid.ncy, per & 2)
    cz = _wrap(cell[2] + oz, grid.ncz, per & 4)
    if cy < 0 or cz < 0:
        return RowRange()
    row = space + grid.ncx * (cy + grid.ncy * cz)
    xlo = int(0)
    xhi = int(0)
    oxlo = int(0)
    if (per & 1) != 0:
        oxlo = seg - grid.sdiv
        if oxlo < window[0] or oxlo > window[1]:
            return RowRange()
        xlo = _wrap(cell[0] + oxlo, grid.ncx, 1)
        xhi = xlo
    else:
        xlo = wp.max(cell[0] + window[0], 0)
        xhi = wp.min(cell[0] + window[1], grid.ncx - 1)
        if xlo > xhi:
            return RowRange()
        oxlo = xlo - cell[0]
    end = load_i32(begin, row + xhi + 1)
    start = load_i32(begin, row + xlo)
    if start == end:
        # an empty row (most boundary rows around a fluid particle): its cell boundaries are not needed
        return RowRange(start, end, oxlo, end, end, end, end, 0)
    # the next cells' first indices, loaded without a branch: past the row's last cell begin[] is >= end (keys
    # ascend), so min(., end) gives end there, and row + xlo + 4 <= 2 nct + 3 stays inside begin[]
    s1 = wp.min(load_i32(begin, row + xlo + 1), end)
    s2 = wp.min(load_i32(begin, row + xlo + 2), end)
    s3 = wp.min(load_i32(begin, row + xlo + 3), end)
    s4 = wp.min(load_i32(begin, row + xlo + 4), end)
    return RowRange(start, end, oxlo, s1, s2, s3, s4, 0)


#: where a unit of the neighbour loop lies and which part of it can hold neighbours: a row unit (oy, oz, first and
#: last x offset of :func:`row_window`, segment), a cell unit (ox, oy, oz, 1 when culled, 0)
UnitWindow = wp.types.vector(length=5, dtype=wp.int32)


def periodic_mask(periodic) -> int:
    """The periodic axes (x, y, z flags) as the compile-time mask the stencil functions take: 1 x, 2 y, 4 z."""
    return int(bool(periodic[0])) | (int(bool(periodic[1])) << 1) | (int(bool(periodic[2])) << 2)


@wp.func
def stencil_window(grid: Grid, u: int, rows: int, cull: int, pl: wp.vec3, ks2: float, sdiv: int,
                   per: int) -> UnitWindow:
    """Unit u's place in the stencil and its reach for the particle at cell-local ``pl`` (the same in both key
    spaces: a pass can compute it once per unit and take the fluid and the boundary range with :func:`stencil_range`).

    ``rows`` 0: stencil cell u < nstencil; ``rows`` 1: segment u < nrows * nseg of the row-by-row iteration.
    ``cull`` 1 puts out of reach what cannot hold a neighbour within sqrt(ks2): cells, and the ends of rows, farther
    than the reach from the cell bounds, before any begin[] load (:func:`row_window`), measured from
    :func:`cull_point` (clamped here, per unit, so that the pass keeps no extra live registers). ``rows``, ``cull``,
    ``sdiv`` (= ``grid.sdiv``) and ``per`` (:func:`periodic_mask`) are compile-time constants of the pass
    (``wp.static``).
    """
    if rows != 0:
        r = u
        seg = int(0)
        if (per & 1) != 0:  # a periodic x axis: one segment per wrapped cell
            r = u / grid.nseg
            seg = u % grid.nseg
        oyz = row_offset(grid, r, sdiv)
        window = wp.vec2i(-sdiv, sdiv)
        if cull != 0:
            window = row_window(grid, cull_point(grid, pl), ks2, oyz[0], oyz[1])
        return UnitWindow(oyz[0], oyz[1], window[0], window[1], seg)
    o = stencil_offset(grid, u, sdiv)
    culled = int(0)
    if cull != 0:
        pc = cull_point(grid, pl)
        d = wp.vec3(_slab_gap(pc[0], o[0], grid.scell[0]), _slab_gap(pc[1], o[1], grid.scell[1]),
                    _slab_gap(pc[2], o[2], grid.scell[2]))
        if wp.dot(d, d) > ks2 * 1.0002:
            culled = 1
    return UnitWindow(o[0], o[1], o[2], culled, 0)


@wp.func
def stencil_range(grid: Grid, begin: wp.array(dtype=wp.int32), cell: wp.vec3i, w: UnitWindow, space: int,
                  rows: int, per: int) -> StencilUnit:
    """The particles of unit ``w`` (:func:`stencil_window`) around ``cell`` in key space ``space`` (0 boundary,
    ``nct`` fluid). A cell unit has no splits (its x offset is ``unit[2]`` for every particle); a row unit's cells
    are visited through :func:`unit_cursor`."""
    if rows != 0:
        rr = row_segment(grid, begin, cell, w[0], w[1], space, w[4], wp.vec2i(w[2], w[3]), per)
        return StencilUnit(rr[0], rr[1], rr[2], rr[3], rr[4], rr[5], rr[6], w[0], w[1], 0)
    if w[3] != 0:
        return StencilUnit(0, 0, w[0], 0, 0, 0, 0, w[1], w[2], 0)
    rng = cell_range(grid, begin, cell, w[0], w[1], w[2], space, per)
    return StencilUnit(rng[0], rng[1], w[0], rng[1], rng[1], rng[1], rng[1], w[1], w[2], 0)


@wp.func
def stencil_unit(grid: Grid, begin: wp.array(dtype=wp.int32), cell: wp.vec3i, u: int, space: int,
                 rows: int, cull: int, pl: wp.vec3, ks2: float, sdiv: int, per: int) -> StencilUnit:
    """Unit u of the neighbour loop around ``cell`` in key space ``space``: :func:`stencil_window`, then
    :func:`stencil_range`."""
    return stencil_range(grid, begin, cell, stencil_window(grid, u, rows, cull, pl, ks2, sdiv, per), space, rows,
                         per)


@wp.func
def unit_offset(grid: Grid, su: StencilUnit) -> wp.vec3:
    """Offset [m] of a unit's cells from a's cell: exact for a cell unit; for a row unit the x part is the row's first
    cell's (:func:`cursor_frame` gives each cell's)."""
    return wp.vec3(float(su[2]) * grid.scell[0], float(su[7]) * grid.scell[1], float(su[8]) * grid.scell[2])


@wp.func
def unit_frame(grid: Grid, su: StencilUnit, pl: wp.vec3) -> wp.vec3:
    """a's cell-local position ``pl`` in the frame of the unit's first cell: the pair offset to unit particle b of that
    cell is ``unit_frame - posl_b``."""
    return pl - unit_offset(grid, su)


#: a unit's cell cursor: the current cell's first particle, the next four cell boundaries (the unit's end where the
#: unit has no such cell), the unit's end, the current cell's x offset
UnitCursor = wp.types.vector(length=7, dtype=wp.int32)


@wp.func
def unit_cursor(su: StencilUnit) -> UnitCursor:
    """Cursor at a unit's first cell. The passes visit the unit cell by cell, each cell's particles
    ``cursor[0] .. cursor[1]`` in one inner loop with the cell's frame fixed (:func:`cursor_frame`), while
    ``cursor[0] < cursor[5]``; a cell unit is one cell, a row unit up to 2 sdiv + 1 (empty cells cost one step)."""
    return UnitCursor(su[0], su[3], su[4], su[5], su[6], su[1], su[2])


@wp.func
def cursor_next(c: UnitCursor) -> UnitCursor:
    """The cursor at the unit's next cell (x offset + 1)."""
    return UnitCursor(c[1], c[2], c[3], c[4], c[5], c[5], c[6] + 1)


@wp.func
def cursor_frame(grid: Grid, c: UnitCursor, pl: wp.vec3, pu: wp.vec3) -> wp.vec3:
    """a's cell-local position ``pl`` in the frame of the cursor's cell (x from its offset; y, z as in the unit's
    frame ``pu``, :func:`unit_frame`): the pair offset to a particle b of the cell is ``cursor_frame - posl_b``."""
    return wp.vec3(pl[0] - float(c[6]) * grid.scell[0], pu[1], pu[2])


@wp.kernel
def compute_keys(grid: Grid, pos: wp.array(dtype=wp.vec3d), code: wp.array(dtype=wp.uint32), base: int,
                 keys: wp.array(dtype=wp.int32), vals: wp.array(dtype=wp.int32)):
    """Sort key and identity value of the particles from row ``base`` on (entry t: row ``base + t``)."""
    t = wp.tid()
    i = base + t
    c = int(code[i])
    key = 0
    if (c & DEAD_BIT) != 0:
        key = 2 * grid.nct + 2
    elif (c & INACTIVE_BIT) != 0:
        key = 2 * grid.nct + 1
    elif (c & OUT_MASK) != 0:
        key = 2 * grid.nct
    else:
        cell = cell_of(grid, pos[i])
        key = cell[0] + grid.ncx * (cell[1] + grid.ncy * cell[2])
        if (c & TYPE_MASK) == TYPE_FLUID:
            key = key + grid.nct
    keys[t] = key
    vals[t] = i


@wp.kernel
def compute_begin(keys: wp.array(dtype=wp.int32), n: int, base: int, kfirst: int, nct: int, min_fluid: int,
                  check_stop: int, begin: wp.array(dtype=wp.int32), ctl_i: wp.array(dtype=wp.int32)):
    """begin[k] = base + first index of the n sorted keys >= k (lower bound), for k >= kfirst; np, npb; MinFluidStop
    freeze at step ends. ``base``: rows held in place before the sorted ones (:meth:`CellSort.hold_boundary`)."""
    k = kfirst + wp.tid()
    lo = int(0)
    hi = n
    while lo < hi:
        mid = (lo + hi) / 2
        if keys[mid] < k:
            lo = mid + 1
        else:
            hi = mid
    begin[k] = base + lo
    if k == nct:
        ctl_i[CI_NPB] = base + lo
    if k == 2 * nct:
        ctl_i[CI_NP] = base + lo
    if k == 2 * nct + 1 and check_stop != 0:
        # number of fluid = begin[2 nct] - begin[nct]; computed by thread 2nct+1 from its own searches
        lo_f = int(0)
        hi_f = n
        while lo_f < hi_f:
            mid = (lo_f + hi_f) / 2
            if keys[mid] < nct:
                lo_f = mid + 1
            else:
                hi_f = mid
        lo_e = int(0)
        hi_e = n
        while lo_e < hi_e:
            mid = (lo_e + hi_e) / 2
            if keys[mid] < 2 * nct:
                lo_e = mid + 1
            else:
                hi_e = mid
        nfluid = lo_e - lo_f
        if nfluid < min_fluid or base + lo_e == 0:
            ctl_i[CI_FROZEN] = 1
            ctl_i[CI_STOP] = 1


def _make_gather(dtype):
    @wp.kernel
    def gather(src: wp.array(dtype=dtype), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=dtype)):
        i = wp.tid()
        dst[i] = src[perm[i]]

    return gather


#: one concrete gather kernel per stored dtype, all declared at import (no generic instantiation in the loop)
GATHER = {}


def _register_gathers() -> None:
    from .state import vec6

    for dt in (wp.uint32, wp.int32, wp.float32, wp.vec3d, wp.vec4, vec6):
        GATHER[dt] = _make_gather(dt)


_register_gathers()


class CellGrid:
    """Host-side grid description built once from the real domain (sph-core.md 8.1, 10).

    The cells need not cover the whole domain: with ``extent`` (the case's particle limits) they cover only that box
    on the non-periodic axes, on the domain's own cell lattice, so a case whose ``<simulationdomain>`` leaves empty
    room (DualSPHysics's examples: ``posmax z="default+50%"``) does not pay 8 bytes of cell table per empty cell.
    A particle that later moves beyond the cells, still inside the domain, is keyed to the edge cell it is nearest
    (:func:`cell_of`): its ``posl`` is relative to that cell's corner and the edge cell's stencil holds every particle
    within 2h of it, so the pairs are exactly those of the whole-domain grid (only their summation order changes);
    many such particles only crowd the edge cells. While no particle is beyond the cells the sort order, and hence the
    run, is bit for bit that of the whole-domain grid.

    Attributes:
        dmin, dmax: real domain limits (float64 (3,)); leaving it on a non-periodic axis excludes a particle.
        cmin: origin of the cells (float64 (3,)): ``dmin`` plus a whole number of cells.
        ncells: (ncx, ncy, ncz); nct: their product.
        scell: per-axis cell size (>= 2h; = L/nc on periodic axes).
        grid: the :class:`Grid` struct for kernels.
    """

    def __init__(self, dmin: np.ndarray, dmax: np.ndarray, cell_size: float, dim: int,
                 periodic: tuple[bool, bool, bool] = (False, False, False), cell_div: int = 1,
                 extent: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Args: cell_size: smallest cell size, 2h / cell_div [m]; cell_div: 1 (CellMode full) or 2 (half);
        extent: (lo, hi) box the cells must cover (non-periodic axes; None: the whole domain)."""
        self.dmin = np.asarray(dmin, dtype=np.float64).copy()
        self.dmax = np.asarray(dmax, dtype=np.float64).copy()
        self.cmin = self.dmin.copy()
        self.dim = dim
        self.cell_div = int(cell_div)
        if self.cell_div not in (1, 2):
            raise ConfigError(f"cell divisor {cell_div}: expected 1 (CellMode full) or 2 (half)")
        self.periodic = tuple(bool(p) for p in periodic)
        reach = 2 * self.cell_div + 1
        nc = []
        sc = []
        for ax in range(3):
            size = float(self.dmax[ax] - self.dmin[ax])
            if dim == 2 and ax == 1:
                nc.append(1)
                sc.append(max(size, cell_size))
                continue
            if self.periodic[ax]:
                n = int(math.floor(size / cell_size))
                if n < reach:
                    raise ConfigError(f"periodic axis {'xyz'[ax]}: length {size:g} m gives {n} cells of "
                                      f"{cell_size:g} m; at least {reach} are needed (not supported yet)")
                nc.append(n)
                sc.append(size / n)
            else:
                n = max(1, int(math.ceil(size / cell_size)))
                if extent is not None:  # the cells of the domain's lattice that the extent touches
                    first = min(max(int(math.floor((extent[0][ax] - self.dmin[ax]) / cell_size)), 0), n - 1)
                    last = min(max(int(math.ceil((extent[1][ax] - self.dmin[ax]) / cell_size)), first + 1), n)
                    self.cmin[ax] = self.dmin[ax] + first * cell_size
                    n = last - first
                nc.append(n)
                sc.append(cell_size)
        if dim == 2:
            # y is constant in 2-D: one cell spanning a symmetric band around the particles
            self.dmin[1] = self.dmin[1] - 0.5 * sc[1]
            self.cmin[1] = self.dmin[1]
        self.ncells = tuple(nc)
        self.nct = int(np.prod(nc))
        if 2 * self.nct + 3 >= 2**31:
            raise ConfigError(f"the domain needs {self.nct} cells, more than the 32-bit cell keys allow; "
                              "reduce <simulationdomain>")
        self.scell = np.asarray(sc, dtype=np.float64)
        g = Grid()
        g.dmin = wp.vec3d(*self.dmin)
        g.dmax = wp.vec3d(*self.dmax)
        g.cmin = wp.vec3d(*self.cmin)
        g.scelld = wp.vec3d(*self.scell)
        g.scell = wp.vec3(*self.scell.astype(np.float32))
        g.ncx, g.ncy, g.ncz = (int(v) for v in nc)
        g.nct = self.nct
        g.px, g.py, g.pz = (int(p) for p in self.periodic)
        g.dim = dim
        g.sdiv = self.cell_div
        g.nstencil = reach * reach if dim == 2 else reach * reach * reach
        g.nrows = reach if dim == 2 else reach * reach
        g.nseg = reach if self.periodic[0] else 1
        self.grid = g

    @property
    def period(self) -> np.ndarray:
        """Period length per axis [m] (0 on non-periodic axes)."""
        return np.where(self.periodic, self.dmax - self.dmin, 0.0)

    @property
    def nkeys(self) -> int:
        """Number of begin[] entries: 2 nct + 4 (boundary cells, fluid cells, excluded, inactive, dead, end)."""
        return 2 * self.nct + 4


class CellSort:
    """Device cell sort of one :class:`~solver.state.ParticleState`: keys, radix sort, gather, begin[].

    Attributes:
        begin: the CSR cell begin array (:attr:`CellGrid.nkeys` entries).
        held: leading rows the sort leaves in place (0: every row is sorted; see :meth:`hold_boundary`).
    """

    def __init__(self, state, cells: CellGrid, ctl_i: wp.array, min_fluid: int = 0, launcher=None) -> None:
        from .launch import Launcher

        self.launcher = launcher if launcher is not None else Launcher(state.device)
        self.state = state
        self.cells = cells
        self.ctl_i = ctl_i
        self.min_fluid = int(min_fluid)
        self.begin = wp.zeros(cells.nkeys, dtype=wp.int32, device=state.device)
        self.key_bits = max(1, int(cells.nkeys).bit_length())
        self.held = 0

    def kernels(self) -> list:
        """Kernels this object launches (for wp.load_module before step 0)."""
        return [compute_keys, compute_begin] + [GATHER[f.dtype] for f in self.state.sorted_fields()]

    def hold_boundary(self) -> int:
        """Leave the boundary block in place from now on; returns its size (one host read of ``npb``).

        Call right after a sort, and only when no boundary particle can move (every one is fixed): a fixed
        particle's key never changes, and the radix sort is stable, so every later sort would put the block
        ``[0, npb)`` back where it is, in the same order. Sorting only the rows after it gives the same order and the
        same ``begin[]`` with fewer rows to key, sort and gather (SPHERIC Test 2: 39 % of the particles are walls).
        The boundary keys' ``begin[0..nct]`` stay as this sort left them.
        """
        self.held = int(self.begin[self.cells.nct:self.cells.nct + 1].numpy()[0])
        return self.held

    def release(self) -> None:
        """Sort every row again (undoes :meth:`hold_boundary`)."""
        self.held = 0

    def sort(self, check_stop: bool = True) -> None:
        """Re-sort every state array (from row :attr:`held` on) by cell and rebuild begin[] (np, npb on the device).

        Args:
            check_stop: apply the MinFluidStop rule (only at step ends, never between Symplectic stages).
        """
        st = self.state
        base = min(self.held, st.n)
        m = st.n - base
        L = self.launcher
        if m > 0:
            L.launch(compute_keys, m, [self.cells.grid, st.pos, st.code, base, st.sortkey, st.sortval])
            L.call(wp.utils.radix_sort_pairs, st.sortkey, st.sortval, m, end_bit=self.key_bits)
        # the sorted keys are used here for the last time: the gathers below reuse their bytes (solver.state)
        kfirst = self.cells.nct if base > 0 else 0
        L.launch(compute_begin, self.cells.nkeys - kfirst, [st.sortkey, m, base, kfirst, self.cells.nct,
                                                             self.min_fluid, int(check_stop), self.begin, self.ctl_i])
        if m > 0:
            for f in st.sorted_fields():
                arr = getattr(st, f.name)
                tmp = st.scratch_view(f.dtype)
                L.launch(GATHER[f.dtype], m, [arr, st.sortval, tmp])
                L.call(wp.copy, arr, tmp, dest_offset=base, count=m)

# ruff: noqa: UP018, RUF046  (Warp kernels: typed literals declare dynamic loop variables)
