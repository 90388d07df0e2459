"""The force pass that computes each pair once (``ForceTuning.pairs = "once"``) and scatters the partner's share.

The gather pass (:func:`solver.passes.force_pass`) has every particle sum all its neighbours, so each fluid pair is
evaluated twice. Here a fluid particle a takes only the fluid neighbours b ahead of it (the stencil rows above its
own in (z, y), and in its own row the particles after it: the row's keys ascend with x), adds the pair's terms to
its own sums and adds b's share to b's accumulators with atomics (equal masses: b's acceleration is minus a's; its
continuity and DDT summands follow from the same pair data). A fluid particle also takes every wall neighbour and
adds the wall's continuity summand to it, so wall particles compute nothing. The accumulators must be zero before
the pass (:func:`solver.run.Simulation.interact` clears them) and :data:`finish_pairs_once` completes them.

Where the arrays go (no bytes beyond the gather pass's, but one bit per cell):
- ``acerho`` as before. A partner's DDT summand, times delta 2h c0, rides in the same atomic as its continuity
  summand. With DBC and Molteni or Fourtakas a wall neighbour cancels a particle's DDT; a partner in a cell with a
  wall in reach (``wall_cells``, marked once by :data:`mark_wall_cells`) gets its DDT summand apart, in the
  ``viscdt`` array, which :data:`finish_pairs_once` adds unless the partner has a wall neighbour.
- The viscous dt term's maximum goes straight into the dt reduction ``red[2]`` (one atomic per warp: only the maximum
  over all particles is used, sph-core.md 6).
- The flag "a has a wall neighbour" (DBC with Molteni or Fourtakas) is bit 7 of ``code``, which the finishing kernel
  clears again.

With ``ForceTuning.once_rows`` other than ``"all"`` only the fluid pairs of some stencil rows are computed once
(:func:`once_row_mask`); a row outside the set, and its mirror, is summed from both sides as in the gather pass, without
atomics: fewer reductions for more pair terms. With ``ForceTuning.rotate`` each thread takes every cell of
candidates from its own place (its index mod 8, then the cell's start): the lanes of one cell, which walk the same
candidates, then add to different partners at once instead of ~3.7 to each.

Supported: artificial viscosity, no SPS, no shifting, a kernel without tensile correction (Wendland), DBC, the row
loop, no periodic axis (:func:`pairs_once_unsupported` says why not otherwise).
"""

# no `from __future__ import annotations`: Warp resolves the kernel annotations (closure types) at definition time
import warp as wp

from .loads import load_vec4, recip_once
from .neighbours import (
    Grid,
    UnitWindow,
    cell_of,
    cursor_frame,
    cursor_next,
    stencil_range,
    stencil_window,
    unit_cursor,
    unit_frame,
)
from .passes import DEFAULT_TUNING, ForceParams, ForceTuning, candidate_offset, in_support, key_space, own_state
from .physics.ddt import DdtParams
from .physics.viscosity import ViscoParams
from .state import CI_FROZEN, CI_NP, CI_NPB

wp.set_module_options({"enable_backward": False})

#: bit of ``code`` set by the pass on a fluid particle with a wall neighbour (cleared by :data:`finish_pairs_once`)
NEAR_WALL_BIT = wp.constant(0x80)

_SCATTER_VEC4 = """
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ >= 900
    atomicAdd(reinterpret_cast<float4*>(arr.data) + i, make_float4(v[0], v[1], v[2], v[3]));
#elif defined(__CUDA_ARCH__)
    float* p = reinterpret_cast<float*>(arr.data + i);
    atomicAdd(p, v[0]); atomicAdd(p + 1, v[1]); atomicAdd(p + 2, v[2]); atomicAdd(p + 3, v[3]);
#else
    arr.data[i] = arr.data[i] + v;
#endif
"""


@wp.func_native(_SCATTER_VEC4)
def scatter_vec4(arr: wp.array(dtype=wp.vec4), i: int, v: wp.vec4):
    """arr[i] += v, atomically on CUDA (one 128-bit reduction on sm_90; Warp's CPU launches run one thread at a
    time)."""


_SCATTER_W = """
#if defined(__CUDA_ARCH__)
    atomicAdd(reinterpret_cast<float*>(arr.data + i) + 3, v);
#else
    arr.data[i][3] = arr.data[i][3] + v;
#endif
"""


@wp.func_native(_SCATTER_W)
def scatter_w(arr: wp.array(dtype=wp.vec4), i: int, v: float):
    """arr[i][3] += v, atomically on CUDA (a wall's continuity summand)."""


_SCATTER_F32 = """
#if defined(__CUDA_ARCH__)
    atomicAdd(arr.data + i, v);
#else
    arr.data[i] = arr.data[i] + v;
#endif
"""


@wp.func_native(_SCATTER_F32)
def scatter_f32(arr: wp.array(dtype=float), i: int, v: float):
    """arr[i] += v, atomically on CUDA."""


_WARP_MAX = """
#if defined(__CUDA_ARCH__)
    const unsigned m = __activemask();
    const unsigned bits = __reduce_max_sync(m, __float_as_uint(v));
    if ((threadIdx.x & 31) == __ffs(m) - 1)
        atomicMax(reinterpret_cast<unsigned int*>(arr.data) + k, bits);
#else
    if (v > arr.data[k]) arr.data[k] = v;
#endif
"""


@wp.func_native(_WARP_MAX)
def warp_max_into(arr: wp.array(dtype=float), k: int, v: float):
    """arr[k] = max(arr[k], v) for v >= 0 and arr[k] >= 0: on CUDA one atomic per warp, on the bit patterns (which
    order as the values for non-negative floats, so Warp's float atomic_max on the same entry stays consistent)."""


def pairs_once_unsupported(smooth, visc, ddt, shift, boundary, tuning: ForceTuning, periodic) -> str | None:
    """Why the options cannot use the pair-once pass, or None when they can."""
    if not getattr(visc, "along_dx", False) or visc.has_sps:
        return f"viscosity {visc.name!r} (only the artificial one)"
    if shift.enabled:
        return "shifting"
    if smooth.has_tensile:
        return f"kernel {smooth.name!r} with tensile correction"
    if boundary.wall_kind != "dbc":
        return f"boundary {boundary.name!r}"
    if ddt.wall_rule(boundary.wall_kind) == "include":
        return f"DDT {ddt.name!r} with wall pairs"
    if tuning.loop != "rows":
        return f"loop {tuning.loop!r}"
    if any(periodic):
        return "periodic axes"
    return None


_PASSES: dict[tuple, object] = {}


def once_row_mask(once_rows: str, dim: int, sdiv: int) -> int:
    """Bit u set for every stencil row u (:func:`solver.neighbours.row_offset`'s order) whose fluid pairs the pass
    computes once (``ForceTuning.once_rows``); symmetric: row u and its mirror (-oy, -oz), row nrows - 1 - u, are
    both in the set or both out, so a pair is computed once from one side or by both for itself."""
    w = 2 * sdiv + 1
    nrows = w * w if dim == 3 else w
    mask = 0
    for u in range(nrows):
        oy, oz = (u % w - sdiv, u // w - sdiv) if dim == 3 else (0, u - sdiv)
        take = {"all": True, "z": oz != 0, "outer": abs(oy) + abs(oz) >= 2}[once_rows]
        mask |= int(take) << u
    return mask


def once_launch_blocks(tuning: ForceTuning) -> int:
    """The blocks of 256 threads per SM the pass is compiled for: ``tuning.min_blocks``, or with -1 (default) 5 (48
    registers): at 6 (40 registers) its neighbour loops spill (SASS, ``benchmarks/force_pass_ptx.py --sass``)."""
    return int(tuning.min_blocks) if tuning.min_blocks >= 0 else 5


def pairs_once_pass(smooth, visc, ddt, boundary, dim: int, cell_div: int = 2, tuning: ForceTuning = DEFAULT_TUNING):
    """Return the pair-once interaction kernel for the option classes (see the module docstring for which).

    Kernel arguments: ``grid, begin, pos, ctl_i, posl, velrho, fp, kp, vp, dp, acerho, dsum, code, red,
    wall_cells``; launch it over at least n - npb threads, thread t taking particle npb + t (walls compute nothing).
    """
    key = ("once", smooth.name, visc.name, ddt.name, boundary.name, int(dim), int(cell_div), tuning)
    if key in _PASSES:
        return _PASSES[key]
    sdiv = int(cell_div)
    cull_i = int(tuning.cull)
    rot_i = int(tuning.rotate)
    kernel_options = {"module": "unique", "enable_backward": False}
    if tuning.fast_math:
        kernel_options["module_options"] = {"fast_math": True}
    blocks = once_launch_blocks(tuning)
    if blocks > 0:
        kernel_options["launch_bounds"] = (256, blocks)
    ddt_on = bool(ddt.enabled)
    ddt_wall_cancel = ddt_on and ddt.wall_rule(boundary.wall_kind) == "cancel"
    zero_i = int(bool(getattr(smooth, "finite_at_zero", False)))
    SmoothParams = smooth.Params
    fac_fn = smooth.fac
    visc_dx_fn = visc.pair_dx
    visc_scale_fn = visc.dx_scale
    ddt_fn = ddt.pair
    w = 2 * sdiv + 1
    center = (w * w - 1) // 2 if dim == 3 else sdiv  # the row (oy, oz) = (0, 0) in row_offset's order
    once_mask = once_row_mask(tuning.once_rows, dim, sdiv)

    @wp.kernel(**kernel_options)
    def compute_forces_once(grid: Grid, begin: wp.array(dtype=wp.int32), pos: wp.array(dtype=wp.vec3d),
                            ctl_i: wp.array(dtype=wp.int32), posl: wp.array(dtype=wp.vec4),
                            velrho: wp.array(dtype=wp.vec4), fp: ForceParams, kp: SmoothParams, vp: ViscoParams,
                            dp: DdtParams, acerho: wp.array(dtype=wp.vec4), dsum: wp.array(dtype=float),
                            code: wp.array(dtype=wp.uint32), red: wp.array(dtype=float),
                            wall_cells: wp.array(dtype=wp.uint32)):
        if ctl_i[CI_FROZEN] != 0:
            return
        i = ctl_i[CI_NPB] + wp.tid()
        if i >= ctl_i[CI_NP]:
            return
        pl, va, rhoa, pressa = own_state(posl, velrho, i)
        orhoa = recip_once(rhoa)
        cell = cell_of(grid, pos[i])
        ace = wp.vec3(0.0)
        arho = float(0.0)
        vdt = float(0.0)
        ddt_sum = float(0.0)
        near_wall = int(0)
        mfa = fp.massf * orhoa  # V_a, for b's continuity and DDT summands
        for u in range(grid.nrows):
            win = stencil_window(grid, u, 1, wp.static(cull_i), pl, fp.ks2, wp.static(sdiv), 0)
            once_u = ((wp.static(once_mask) >> u) & 1) != 0
            for side in range(2):
                wall = side == 1
                if not wall and once_u and u < wp.static(center):
                    continue  # the rows behind: their particles take the pair
                scatter = (not wall) and once_u  # b's share goes to b (else b sums the pair itself)
                space, massb, viscof = key_space(side, grid, fp, vp)
                vscale = wp.static(visc_scale_fn)(massb, viscof, vp)
                ahead = scatter and u == wp.static(center)
                wu = win
                if ahead:
                    wu = UnitWindow(win[0], win[1], 0, win[3], win[4])  # a's own cell on: the keys ahead of a
                su = stencil_range(grid, begin, cell, wu, space, 1, 0)
                pu = unit_frame(grid, su, pl)
                cur = unit_cursor(su)
                if ahead:
                    cur[0] = i + 1
                # the fluid cells of this row (an empty row never enters the loop below)
                rowk = grid.ncx * ((cell[1] + win[0]) + grid.ncy * (cell[2] + win[1])) + cell[0]
                while cur[0] < cur[5]:
                    pu = cursor_frame(grid, cur, pl, pu)
                    near_cell = int(0)  # the partners' cell has a wall in reach: their DDT may be cancelled
                    if wp.static(ddt_wall_cancel):
                        if scatter:
                            k = rowk + cur[6]
                            near_cell = int((wall_cells[k >> 5] >> wp.uint32(k & 31)) & wp.uint32(1))
                    s_rot = int(0)
                    if wp.static(rot_i):
                        # each lane starts the cell at its own place (wrapping round): lanes of one cell then add
                        # to different partners at once, not 3-4 to the same one (L2 reductions to one address)
                        s_rot = i & 7
                        nc = cur[1] - cur[0]
                        if s_rot >= nc:
                            s_rot = s_rot - nc
                        if s_rot >= nc:
                            s_rot = 0
                    # two ranges when rotated: from the lane's place to the cell's end, then the cell's start
                    for half in range(1 + int(s_rot > 0)):
                        lo = cur[0] + s_rot
                        hi = cur[1]
                        if half == 1:
                            lo = cur[0]
                            hi = cur[0] + s_rot
                        for j in range(lo, hi):
                            pb, dx, r2 = candidate_offset(posl, j, pu)
                            if not in_support(r2, fp.ks2, wp.static(zero_i)):
                                continue
                            fac = wp.static(fac_fn)(wp.sqrt(r2), kp)
                            vb4 = load_vec4(velrho, j)
                            rhob = vb4[3]
                            dvel = wp.vec3(va[0] - vb4[0], va[1] - vb4[1], va[2] - vb4[2])
                            orhob = 1.0 / rhob
                            ore2 = 1.0 / (r2 + fp.eta2)
                            vfac = (massb * orhob) * fac
                            dot = wp.dot(dvel, dx)
                            arho += vfac * dot
                            vdt = wp.max(vdt, dot * ore2)
                            if wall:
                                near_wall = 1
                                # the wall's continuity summand m_a (v_ba . F r_ba) rho_b / rho_a: the same dot product
                                scatter_w(acerho, j, (mfa * fac) * dot * rhob)
                            pf = (pressa + pb[3]) * (vfac * orhoa)
                            cvisc = wp.static(visc_dx_fn)(ore2, dot, rhoa, rhob, vscale)
                            fa = (cvisc * fac - pf) * dx
                            ace = ace + fa
                            if not wall:
                                if wp.static(ddt_on):
                                    ddt_sum += wp.static(ddt_fn)(dx[2], r2, ore2, vfac, rhoa, rhob, dp)
                            if scatter:
                                arhob = (mfa * fac) * dot * rhob  # b's continuity summand, as a wall's
                                if wp.static(ddt_on):
                                    ddtb = wp.static(ddt_fn)(-dx[2], r2, ore2, mfa * fac, rhob, rhoa, dp)
                                    if near_cell != 0:
                                        scatter_f32(dsum, j, ddtb)  # kept apart: b's walls may cancel it
                                    else:
                                        arhob += dp.coef * ddtb
                                # equal masses: b's acceleration is -fa
                                scatter_vec4(acerho, j, wp.vec4(-fa[0], -fa[1], -fa[2], arhob))
                    cur = cursor_next(cur)
        arho = arho * rhoa
        if wp.static(ddt_on):
            if near_wall == 0 or wp.static(not ddt_wall_cancel):
                arho += dp.coef * ddt_sum
        scatter_vec4(acerho, i, wp.vec4(ace[0], ace[1], ace[2], arho))
        if wp.static(ddt_wall_cancel):
            if near_wall != 0:
                code[i] = code[i] | wp.uint32(NEAR_WALL_BIT)
        warp_max_into(red, 2, vdt)

    _PASSES[key] = compute_forces_once
    return compute_forces_once


@wp.kernel
def mark_wall_cells(grid: Grid, pos: wp.array(dtype=wp.vec3d), ctl_i: wp.array(dtype=wp.int32),
                    wall_cells: wp.array(dtype=wp.uint32)):
    """Set bit k of ``wall_cells`` for every cell k within the stencil (sdiv cells per axis) of a wall particle: a
    fluid particle in an unmarked cell has no wall within 2h, so its DDT is never cancelled. Once per run, for fixed
    walls (cell k counts fluid keys from 0; no periodic axes)."""
    i = wp.tid()
    if i >= ctl_i[CI_NPB]:
        return
    c = cell_of(grid, pos[i])
    s = grid.sdiv
    sy = s
    if grid.dim == 2:
        sy = 0
    for oz in range(-s, s + 1):
        for oy in range(-sy, sy + 1):
            for ox in range(-s, s + 1):
                x = c[0] + ox
                y = c[1] + oy
                z = c[2] + oz
                if x >= 0 and x < grid.ncx and y >= 0 and y < grid.ncy and z >= 0 and z < grid.ncz:
                    k = x + grid.ncx * (y + grid.ncy * z)
                    wp.atomic_or(wall_cells, k >> 5, wp.uint32(1) << wp.uint32(k & 31))


@wp.kernel
def finish_pairs_once(ctl_i: wp.array(dtype=wp.int32), dp: DdtParams, ddt_cancel: int, two_d: int,
                      acerho: wp.array(dtype=wp.vec4), dsum: wp.array(dtype=float), code: wp.array(dtype=wp.uint32)):
    """After :func:`pairs_once_pass`: drho/dt += delta 2h c0 D_a (the partners' DDT summands kept apart, those of a
    particle in a cell with a wall in reach) unless a has a wall neighbour (the flag is cleared); a_y = 0 in 2-D;
    ``dsum`` (the ``viscdt`` array) is set to 0, below the pass's maximum in the dt reduction. ``ddt_cancel``: the
    variant's DDT is cancelled by wall neighbours (else no summand was kept apart)."""
    i = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    if i >= ctl_i[CI_NP]:
        return
    if i < ctl_i[CI_NPB]:
        return
    c = code[i]
    ar = acerho[i]
    w = ar[3]
    if ddt_cancel != 0:
        if (c & wp.uint32(NEAR_WALL_BIT)) == wp.uint32(0):
            w += dp.coef * dsum[i]
        else:
            code[i] = c & ~wp.uint32(NEAR_WALL_BIT)
    ay = ar[1]
    if two_d != 0:
        ay = 0.0
    acerho[i] = wp.vec4(ar[0], ay, ar[2], w)
    dsum[i] = 0.0


# ruff: noqa: UP018, RUF046, SIM102  (Warp kernels: typed literals declare dynamic loop variables)
