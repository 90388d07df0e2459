"""Kernel factories of the neighbour passes: the chosen physics pieces fused into one kernel per variant.

:func:`force_pass` builds the interaction kernel (continuity for boundary and fluid particles, momentum, viscosity,
density diffusion, SPS strain/stress and the shifting sums) for one combination of option classes; the key of the
combination caches it, and each variant lives in its own Warp module (``module="unique"``), so building a new one
recompiles nothing else. Numbers are runtime struct fields, so a sweep over alpha or dp never recompiles.

The small per-particle kernels (pre-interaction: cell-local positions and pressure; shifting displacement; SPS tau
hand-over) have no variants and share this module.
"""

# no `from __future__ import annotations`: Warp resolves the kernel annotations (closure types) at definition time
import dataclasses
import os
from dataclasses import dataclass
from typing import Any

import warp as wp

from formats.errors import ConfigError

from .loads import load_vec4, recip_once
from .neighbours import (
    Grid,
    cell_corner,
    cell_of,
    cursor_frame,
    cursor_next,
    in_any_box,
    periodic_mask,
    stencil_range,
    stencil_unit,
    stencil_window,
    unit_cursor,
    unit_frame,
)
from .physics.ddt import DdtParams
from .physics.eos import TaitParams, tait_pressure
from .physics.shifting import ShiftParams, shift_displacement
from .physics.viscosity import ViscoParams
from .state import CF_DT, CI_FROZEN, CI_NP, CI_NPB, vec6

# forward-only kernels: no adjoint code (compiles ~4x faster on the CPU backend)
wp.set_module_options({"enable_backward": False})


@wp.struct
class ForceParams:
    """Scalars shared by every force variant: masses [kg], (2h)^2 and eta2 [m^2], dimension as float."""

    massf: float
    massb: float
    ks2: float
    eta2: float
    dimf: float


@dataclass(frozen=True)
class ForceTuning:
    """How the force pass is compiled and iterates (no physics; benchmarks/spheric_test2.py compares the choices).

    Attributes:
        loop: ``"cells"``: one loop per stencil cell, whose offset is constant over the loop; ``"rows"``: one loop
            per stencil row (consecutive keys), the neighbour's x cell offset from the row's cell boundaries.
        fast_math: CUDA fast math (approximate division, sqrt, exp/log) in the force pass; no effect on the CPU.
        min_blocks: CUDA ``__launch_bounds__(256, min_blocks)``: caps the registers so that ``min_blocks`` blocks of
            256 threads fit on one SM (0: the compiler's choice; -1, the default: per variant, :func:`launch_blocks`).
        cull: skip the stencil cells (cell loop) or row ends (row loop) that the cell bounds put out of reach of the
            particle, before loading their begin[] entries (same neighbours; fewer candidates).
        grid: ``"case"``: the search cells cover the case's particle limits (the domain's empty room, e.g. the
            +50 % in z of DualSPHysics's examples, costs no cell table); ``"domain"``: the whole domain. The same
            pairs either way (solver.neighbours.CellGrid).
        pairs: ``"all"``: every particle sums all its neighbours (gather, no atomics); ``"once"``: each pair is
            computed once and the partner's share added by atomics (``solver.passes_once``; options it does not
            support use the gather pass); ``"auto"``: both, the faster one by timing them in the run every few
            thousand steps (``solver.pass_choice``; which is faster depends on the card and the flow).
        once_rows: with ``pairs="once"``, the stencil rows (y, z cell offsets) whose fluid pairs are computed once;
            the others are summed from both sides as in the gather pass, without atomics. ``"all"``: every row;
            ``"z"``: the rows of the other z planes (~64 % of the pairs at 2h = 2 cells); ``"outer"``: the rows with
            |oy| + |oz| >= 2 (~50 %). Trades the atomics' L2 traffic against the pair terms computed twice.
        rotate: with ``pairs="once"``, each thread starts every cell of its candidates at its own place (its index
            mod 8, wrapping round): the lanes of a warp in one cell then add to different partners at the same time.
            Without it ~3.7 lanes add to each partner of a warp's reduction (SPHERIC at dp 0.02), all at one L2
            address. The same pairs in another order; each cell in two ranges. Without spills in the loops only at
            ``min_blocks=4``. Slower on an H100 (SPHERIC at dp 0.006: interaction 7.74 ms, 6.49 at
            ``min_blocks=4``, against 6.21 without it).
        search_div: cells per 2h of the neighbour-search grid: 2 (cells of h), 1 (cells of 2h) or 0 (as CellMode).
            The neighbour set is the same; only the candidates visited change. CellMode keeps its own meaning
            (MovLimit = 0.9 Scell). A periodic axis too short for cells of h falls back to cells of 2h.

    The defaults are the fastest combination measured (docs/PERFORMANCE.md, SPHERIC Test 2 on an H100): on CUDA the
    pair-once pass with the "z" split, which adds by atomics, so two CUDA runs agree to float rounding, not bit for bit
    (:func:`reproducible`).
    """

    loop: str = "rows"
    fast_math: bool = True
    min_blocks: int = -1
    search_div: int = 2
    cull: bool = True
    grid: str = "case"
    pairs: str = "once"
    once_rows: str = "z"
    rotate: bool = False

    def __post_init__(self) -> None:
        if self.loop not in ("cells", "rows"):
            raise ValueError(f"force tuning loop {self.loop!r}: expected 'cells' or 'rows'")
        if self.search_div not in (0, 1, 2):
            raise ValueError(f"force tuning search_div {self.search_div}: expected 0, 1 or 2")
        if self.grid not in ("case", "domain"):
            raise ValueError(f"force tuning grid {self.grid!r}: expected 'case' or 'domain'")
        if self.pairs not in ("all", "once", "auto"):
            raise ValueError(f"force tuning pairs {self.pairs!r}: expected 'all', 'once' or 'auto'")
        if self.once_rows not in ("all", "z", "outer"):
            raise ValueError(f"force tuning once_rows {self.once_rows!r}: expected 'all', 'z' or 'outer'")

    @classmethod
    def parse(cls, text: str, base: "ForceTuning | None" = None) -> "ForceTuning":
        """From ``"loop=rows,fast_math=1,min_blocks=4,search_div=2"`` (benchmark command lines); unnamed fields keep
        those of ``base`` (default: the dataclass defaults)."""
        kw: dict[str, object] = dict(dataclasses.asdict(base)) if base is not None else {}
        for item in filter(None, (t.strip() for t in text.split(","))):
            key, _, val = item.partition("=")
            if key in ("loop", "grid", "pairs", "once_rows"):
                kw[key] = val
            elif key in ("fast_math", "cull", "rotate"):
                kw[key] = val.lower() in ("1", "true", "yes", "on")
            elif key in ("min_blocks", "search_div"):
                kw[key] = int(val)
            else:
                raise ValueError(f"force tuning {key!r}: expected loop, fast_math, min_blocks, search_div, cull, "
                                 "grid, pairs, once_rows or rotate")
        return cls(**kw)


def launch_blocks(tuning: ForceTuning, visc, shift) -> int:
    """The blocks of 256 threads per SM the force pass is compiled for: ``tuning.min_blocks``, or with -1 (default)
    the most whose register cap keeps the unrolled neighbour loop free of spills (SASS, ``benchmarks/force_pass_ptx.py
    --sass``): 6 (40 registers) for SPHERIC Test 2's kind of variant, measured on an H100 (interaction 5.24 ms
    against 5.40 with 5, 5.92 with 4, 6.35 with 7 or 8, whose 32 registers spill in the loop; docs/PERFORMANCE.md);
    5 (48 registers) with the shifting sums, whose loop spills at 40 (not timed); 4 with SPS, whose six extra
    accumulators spill even at 64 (not timed either)."""
    if tuning.min_blocks >= 0:
        return int(tuning.min_blocks)
    if visc.has_sps:
        return 4
    return 5 if shift.enabled else 6


#: the measured-fastest tuning on CUDA (the dataclass defaults): the pair-once pass with the "z" split. SPHERIC Test 2
#: at dp 0.006 on an H100, interaction 5.26 -> 4.81 ms over the first steps and 7.00 -> 6.04 from the 0.75-s PART
#: against the gather pass on the same machine; the run through the command line 7.20 ms per step over 0-2 s (the gather
#: pass on another H100: 8.06; docs/PERFORMANCE.md)
DEFAULT_TUNING = ForceTuning()
#: on Warp's CPU device: no culling (its square root and divisions per row cost more there than the skipped
#: candidates save: pump case at dp 0.02 133 -> 110 ms per step, SPHERIC at dp 0.04 71-87 -> 64-69; same pairs), and
#: each pair of every row computed once where the options allow it (no atomics to pay on the CPU: SPHERIC at dp 0.04
#: interaction 73.8 -> 37.2 ms, and 44.3 -> 24.3 on a quieter run after 73a7861; the 2-D dam break at dp 0.02 5.6 ->
#: 4.0 ms per step)
CPU_TUNING = dataclasses.replace(DEFAULT_TUNING, cull=False, pairs="once", once_rows="all")


def reproducible(device: Any, tuning: ForceTuning | None = None) -> ForceTuning:
    """``tuning`` (default: :func:`default_tuning` of ``device``) with a force pass whose sums come in a fixed order
    on ``device``, so that two runs (or a run and its restart) are bit-identical: on CUDA the gather pass instead of
    the pair-once pass, whose atomics add a partner's share in whatever order the threads come. Warp's CPU device runs
    one thread at a time, so every pass is reproducible there and ``tuning`` is returned as it is.
    (``WARPSPH_FORCE_TUNING=pairs=all`` does the same for a command-line run.)"""
    tuning = default_tuning(device) if tuning is None else tuning
    if wp.get_device(device).is_cpu or tuning.pairs == "all":
        return tuning
    return dataclasses.replace(tuning, pairs="all")


def default_tuning(device: Any = None) -> ForceTuning:
    """The tuning a run on ``device`` uses unless told otherwise (:data:`CPU_TUNING` on the CPU, else
    :data:`DEFAULT_TUNING`): WARPSPH_FORCE_TUNING (ForceTuning.parse syntax) over it, for benchmark sweeps through the
    normal command line (docs/PERFORMANCE.md).

    Raises:
        ConfigError: the variable does not parse.
    """
    text = os.environ.get("WARPSPH_FORCE_TUNING", "")
    base = CPU_TUNING if device is not None and wp.get_device(device).is_cpu else DEFAULT_TUNING
    try:
        return ForceTuning.parse(text, base)
    except ValueError as exc:
        raise ConfigError(f"WARPSPH_FORCE_TUNING={text!r}: {exc}") from None

_FORCE_PASSES: dict[tuple, object] = {}


@wp.func
def candidate_offset(posl: wp.array(dtype=wp.vec4), j: int, pu: wp.vec3):
    """Candidate j of a neighbour loop: its ``posl`` entry (cell-local position, pressure), the pair offset r_ab from
    a's position ``pu`` in the frame of j's cell, and |r_ab|^2 (one 16-byte load; inlined, the same code as written
    in the loop)."""
    pb = load_vec4(posl, j)
    dx = wp.vec3(pu[0] - pb[0], pu[1] - pb[1], pu[2] - pb[2])
    return pb, dx, wp.dot(dx, dx)


@wp.func
def own_state(posl: wp.array(dtype=wp.vec4), velrho: wp.array(dtype=wp.vec4), i: int):
    """Particle i's cell-local position, velocity, density and pressure, as a pass's neighbour loop uses them."""
    pa = posl[i]
    va4 = velrho[i]
    return wp.vec3(pa[0], pa[1], pa[2]), wp.vec3(va4[0], va4[1], va4[2]), va4[3], pa[3]


@wp.func
def key_space(side: int, grid: Grid, fp: ForceParams, vp: ViscoParams):
    """A fluid particle's neighbours of one key space: side 0 the fluid (keys from nct, the fluid mass, Visco), side
    1 the walls (keys from 0, the boundary mass, Visco * ViscoBoundFactor)."""
    if side == 1:
        return 0, fp.massb, vp.visco_bound
    return grid.nct, fp.massf, vp.visco


@wp.func
def in_support(r2: float, ks2: float, keep_self: int) -> bool:
    """Whether a candidate at squared distance r2 is a neighbour: r^2 <= (2h)^2 and, unless ``keep_self`` (a
    compile-time 1 for kernels whose F(0) is finite: every pair term is exactly 0 for r_ab = 0, so the self-pair
    needs no test), r^2 >= 1e-18 as in DualSPHysics."""
    return r2 <= ks2 and (keep_self != 0 or r2 >= 1.0e-18)


def force_key(smooth, visc, ddt, shift, boundary, dim: int, cell_div: int = 1,
              tuning: ForceTuning = DEFAULT_TUNING, periodic: tuple = (False, False, False)) -> tuple:
    """Cache key of a force variant: option names, dimension, cell mode, tuning and periodic axes (structure only,
    no numbers)."""
    return ("force", smooth.name, visc.name, ddt.name, shift.name, boundary.name, int(dim), int(cell_div), tuning,
            periodic_mask(periodic))


def force_pass(smooth, visc, ddt, shift, boundary, dim: int, cell_div: int = 1,
               tuning: ForceTuning = DEFAULT_TUNING, periodic: tuple = (False, False, False)):
    """Return the interaction kernel for option classes (smoothing, viscosity, DDT, shifting, boundary), dim, cell
    mode (``cell_div`` 1 = full, 2 = half), :class:`ForceTuning` and the grid's periodic axes (x, y, z flags: a
    compile-time part of the neighbour loop, so a grid without periodic axes pays no wrap tests).

    Kernel arguments: ``grid, begin, pos, ctl_i, posl, velrho, tau, fp, kp, vp, dp, acerho, viscdt, tau_new,
    shift``. Gather form (sph-core.md 8.3): each particle sums its own neighbours, no atomics. Boundary particles
    (the first npb) get only the continuity rate over fluid neighbours; fluid particles get a (no gravity, a_y = 0
    in 2-D), drho/dt with DDT, the viscous dt term, SPS tau (written to ``tau_new``) and the shifting sums.
    """
    key = force_key(smooth, visc, ddt, shift, boundary, dim, cell_div, tuning, periodic)
    if key in _FORCE_PASSES:
        return _FORCE_PASSES[key]
    per = periodic_mask(periodic)
    rows = tuning.loop == "rows"
    rows_i = int(rows)
    cull_i = int(tuning.cull)
    sdiv = int(cell_div)  # the grid's sdiv, a compile-time constant of the pass
    kernel_options = {"module": "unique", "enable_backward": False}
    if tuning.fast_math:
        kernel_options["module_options"] = {"fast_math": True}
    blocks = launch_blocks(tuning, visc, shift)
    if blocks > 0:
        kernel_options["launch_bounds"] = (256, blocks)

    wall_ddt = ddt.wall_rule(boundary.wall_kind)
    ddt_on = bool(ddt.enabled)
    ddt_wall_cancel = ddt_on and wall_ddt == "cancel"
    ddt_wall_include = ddt_on and wall_ddt == "include"
    sh_on = bool(shift.enabled)
    sh_wall_cancel = sh_on and shift.wall_rule == "cancel"
    sh_wall_include = sh_on and shift.wall_rule == "include"
    sps = bool(visc.has_sps)
    tensile = bool(smooth.has_tensile)
    zero_i = int(bool(getattr(smooth, "finite_at_zero", False)))
    two_d = dim == 2
    SmoothParams = smooth.Params
    fac_fn = smooth.fac
    tensile_fn = smooth.tensile
    visc_fn = visc.pair
    visc_dx = bool(getattr(visc, "along_dx", False))
    visc_dx_fn = getattr(visc, "pair_dx", None)
    visc_scale_fn = getattr(visc, "dx_scale", None)
    ddt_fn = ddt.pair
    strain_fn = getattr(visc, "strain_pair", None)
    stress_fn = getattr(visc, "stress_pair", None)
    tau_fn = getattr(visc, "tau", None)

    @wp.func
    def fluid_pair(j: int, dx: wp.vec3, r2: float, pb: wp.vec4, va: wp.vec3, rhoa: float, pressa: float, wall: bool,
                   massb: float, viscof: float, orhoa: float, vscale: float, taua: vec6, velrho: wp.array(dtype=wp.vec4),
                   tau: wp.array(dtype=vec6), fp: ForceParams, kp: SmoothParams, vp: ViscoParams, dp: DdtParams,
                   ace: wp.vec3, arho: float, vdt: float, ddt_sum: float, ddt_cancel: int, gradc: wp.vec3,
                   divr: float, sh_cancel: int, g6: vec6):
        """The pair terms of fluid particle a and its neighbour j (offset dx = r_ab, r2 = |dx|^2, pb = j's cell-local
        position and pressure): the accumulators, updated (a Warp function returns values, so they go in and come
        out; inlined, it compiles to the same code as terms written in the loop)."""
        r = wp.sqrt(r2)
        fac = wp.static(fac_fn)(r, kp)
        fr = fac * dx
        vb4 = load_vec4(velrho, j)
        rhob = vb4[3]
        pressb = pb[3]
        dvel = wp.vec3(va[0] - vb4[0], va[1] - vb4[1], va[2] - vb4[2])
        # the pair's two reciprocals, shared by every term below: a division is a special-function op on the GPU,
        # and the terms would otherwise divide seven times
        orhob = 1.0 / rhob
        ore2 = 1.0 / (r2 + fp.eta2)
        volb = massb * orhob
        vfac = volb * fac  # V_b F, shared by the continuity, pressure and DDT terms
        dot = wp.dot(dvel, dx)
        # continuity, rho_a V_b form (sph-core.md 3.1): m_b (v_ab . F r_ab) rho_a / rho_b, the factor rho_a applied
        # once after the loop
        arho += vfac * dot
        vdt = wp.max(vdt, dot * ore2)
        # pressure term (+ tensile correction with the cubic kernel) and, with artificial viscosity, the viscous
        # term: both along r_ab, so one coefficient and one vector product; m_b (p_a + p_b) / (rho_a rho_b) F is
        # (p_a + p_b) V_b F / rho_a, with 1/rho_a taken out of the loop
        pf = (pressa + pressb) * (vfac * orhoa)
        if wp.static(tensile):
            pf = pf + (massb * fac) * wp.static(tensile_fn)(r, pressa, rhoa, pressb, rhob, kp)
        cvisc = float(0.0)
        if wp.static(visc_dx):
            cvisc = wp.static(visc_dx_fn)(ore2, dot, rhoa, rhob, vscale)
        ace = ace + (cvisc * fac - pf) * dx
        if wp.static(not visc_dx):
            ace = ace + wp.static(visc_fn)(dx, r2, ore2, dot, dvel, fac, rhoa, rhob, massb, viscof, vp)
        if wp.static(sps):
            g6 = g6 + wp.static(strain_fn)(dvel, fr, volb)
            tpair = taua
            if not wall:
                tpair = taua + tau[j]
            ace = ace + wp.static(stress_fn)(tpair, fr, massb)
        if wp.static(ddt_on):
            if wall:
                if wp.static(ddt_wall_cancel):
                    ddt_cancel = 1
                if wp.static(ddt_wall_include):
                    ddt_sum += wp.static(ddt_fn)(dx[2], r2, ore2, vfac, rhoa, rhob, dp)
            else:
                ddt_sum += wp.static(ddt_fn)(dx[2], r2, ore2, vfac, rhoa, rhob, dp)
        if wp.static(sh_on):
            if wall:
                if wp.static(sh_wall_cancel):
                    sh_cancel = 1
                if wp.static(sh_wall_include):
                    gradc = gradc + volb * fr
                    divr -= volb * wp.dot(dx, fr)
            else:
                gradc = gradc + volb * fr
                divr -= volb * wp.dot(dx, fr)
        return ace, arho, vdt, ddt_sum, ddt_cancel, gradc, divr, sh_cancel, g6

    @wp.kernel(**kernel_options)
    def compute_forces(grid: Grid, begin: wp.array(dtype=wp.int32), pos: wp.array(dtype=wp.vec3d),
                       ctl_i: wp.array(dtype=wp.int32), posl: wp.array(dtype=wp.vec4),
                       velrho: wp.array(dtype=wp.vec4), tau: wp.array(dtype=vec6), fp: ForceParams,
                       kp: SmoothParams, vp: ViscoParams, dp: DdtParams, acerho: wp.array(dtype=wp.vec4),
                       viscdt: wp.array(dtype=float), tau_new: wp.array(dtype=vec6),
                       shift: wp.array(dtype=wp.vec4)):
        i = wp.tid()
        if ctl_i[CI_FROZEN] != 0:
            return
        if i >= ctl_i[CI_NP]:
            return
        npb = ctl_i[CI_NPB]
        pl, va, rhoa, pressa = own_state(posl, velrho, i)
        cell = cell_of(grid, pos[i])
        nunits = grid.nstencil
        if wp.static(rows):
            nunits = grid.nrows * grid.nseg
        arho = float(0.0)
        vdt = float(0.0)
        if i < npb:
            # wall particle: continuity over fluid neighbours only, m_b = m_f (sph-core.md 3.1)
            for u in range(nunits):
                su = stencil_unit(grid, begin, cell, u, grid.nct, wp.static(rows_i), wp.static(cull_i), pl, fp.ks2,
                                  wp.static(sdiv), wp.static(per))
                pu = unit_frame(grid, su, pl)  # the pair offset to candidate b is pu - posl_b
                cur = unit_cursor(su)
                while cur[0] < cur[5]:  # one inner loop per cell of the unit, whose frame is fixed over it
                    pu = cursor_frame(grid, cur, pl, pu)
                    for j in range(cur[0], cur[1]):
                        pb, dx, r2 = candidate_offset(posl, j, pu)
                        if not in_support(r2, fp.ks2, wp.static(zero_i)):
                            continue
                        fac = wp.static(fac_fn)(wp.sqrt(r2), kp)
                        vb4 = load_vec4(velrho, j)
                        dvel = wp.vec3(va[0] - vb4[0], va[1] - vb4[1], va[2] - vb4[2])
                        dot = wp.dot(dvel, dx)
                        arho += dot * fac / vb4[3]  # m_f rho_a applied once after the loop
                        vdt = wp.max(vdt, dot / (r2 + fp.eta2))
                    cur = cursor_next(cur)
            acerho[i] = wp.vec4(0.0, 0.0, 0.0, arho * (fp.massf * rhoa))
            viscdt[i] = vdt
            if wp.static(sps):
                tau_new[i] = vec6()
            if wp.static(sh_on):
                shift[i] = wp.vec4(0.0)
            return

        orhoa = recip_once(rhoa)
        ace = wp.vec3(0.0)
        ddt_sum = float(0.0)
        ddt_cancel = int(0)
        gradc = wp.vec3(0.0)
        divr = float(0.0)
        sh_cancel = int(0)
        g6 = vec6()
        taua = vec6()
        if wp.static(sps):
            taua = tau[i]
        for u in range(nunits):
            # the unit's reach once for both key spaces, then its fluid and its boundary particles
            win = stencil_window(grid, u, wp.static(rows_i), wp.static(cull_i), pl, fp.ks2, wp.static(sdiv),
                                 wp.static(per))
            for side in range(2):
                wall = side == 1
                space, massb, viscof = key_space(side, grid, fp, vp)
                vscale = float(0.0)
                if wp.static(visc_dx):
                    vscale = wp.static(visc_scale_fn)(massb, viscof, vp)
                su = stencil_range(grid, begin, cell, win, space, wp.static(rows_i), wp.static(per))
                pu = unit_frame(grid, su, pl)  # the pair offset to candidate b is pu - posl_b
                cur = unit_cursor(su)
                while cur[0] < cur[5]:  # one inner loop per cell of the unit, whose frame is fixed over it
                    pu = cursor_frame(grid, cur, pl, pu)
                    for j in range(cur[0], cur[1]):
                        pb, dx, r2 = candidate_offset(posl, j, pu)
                        # a miss leaves the loop body at once: with the terms under an `if`, Warp merges every
                        # accumulator after it (one select each per candidate)
                        if not in_support(r2, fp.ks2, wp.static(zero_i)):
                            continue
                        ace, arho, vdt, ddt_sum, ddt_cancel, gradc, divr, sh_cancel, g6 = fluid_pair(
                            j, dx, r2, pb, va, rhoa, pressa, wall, massb, viscof, orhoa, vscale, taua, velrho, tau, fp,
                            kp, vp, dp, ace, arho, vdt, ddt_sum, ddt_cancel, gradc, divr, sh_cancel, g6)
                    cur = cursor_next(cur)
        if wp.static(two_d):
            ace = wp.vec3(ace[0], 0.0, ace[2])
        arho = arho * rhoa
        if wp.static(ddt_on):
            if ddt_cancel == 0:
                arho += dp.coef * ddt_sum
        acerho[i] = wp.vec4(ace[0], ace[1], ace[2], arho)
        viscdt[i] = vdt
        if wp.static(sps):
            tau_new[i] = wp.static(tau_fn)(g6, rhoa, vp)
        if wp.static(sh_on):
            if sh_cancel != 0:
                shift[i] = wp.vec4(0.0, 0.0, 0.0, fp.dimf)
            else:
                shift[i] = wp.vec4(gradc[0], gradc[1], gradc[2], divr)

    _FORCE_PASSES[key] = compute_forces
    return compute_forces


@wp.kernel
def prepare_interaction(grid: Grid, pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), ep: TaitParams,
                        ctl_i: wp.array(dtype=wp.int32), posl: wp.array(dtype=wp.vec4)):
    """Pre-interaction: cell-local float position and Tait pressure of every valid particle (after each sort)."""
    i = wp.tid()
    if i >= ctl_i[CI_NP]:
        return
    p = pos[i]
    corner = cell_corner(grid, cell_of(grid, p))
    posl[i] = wp.vec4(float(p[0] - corner[0]), float(p[1] - corner[1]), float(p[2] - corner[2]),
                      tait_pressure(velrho[i][3], ep))


@wp.kernel
def shifting_displacement(ctl_i: wp.array(dtype=wp.int32), ctl_f: wp.array(dtype=wp.float64),
                          velrho: wp.array(dtype=wp.vec4), sp: ShiftParams, pos: wp.array(dtype=wp.vec3d),
                          box_lo: wp.array(dtype=wp.vec3d), box_hi: wp.array(dtype=wp.vec3d), nbox: int,
                          shift: wp.array(dtype=wp.vec4)):
    """Shifting pass: turn gradC/divr into the displacement ds (xyz) with the step dt and the interaction |v|;
    with nbox > 0 only fluid inside one of the boxes moves (the inlets' release regions), elsewhere ds = 0."""
    i = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    if i >= ctl_i[CI_NP] or i < ctl_i[CI_NPB]:
        return
    s = shift[i]
    ds = wp.vec3(0.0)
    if nbox == 0 or in_any_box(pos[i], box_lo, box_hi, nbox):
        v = velrho[i]
        ds = shift_displacement(wp.vec3(s[0], s[1], s[2]), s[3], wp.vec3(v[0], v[1], v[2]), float(ctl_f[CF_DT]), sp)
    shift[i] = wp.vec4(ds[0], ds[1], ds[2], s[3])


@wp.kernel
def hand_over_tau(ctl_i: wp.array(dtype=wp.int32), tau_new: wp.array(dtype=vec6), tau: wp.array(dtype=vec6)):
    """SPS lag: the stress of this interaction becomes the one the next interaction uses."""
    i = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    if i >= ctl_i[CI_NP]:
        return
    tau[i] = tau_new[i]

# ruff: noqa: UP018, RUF046, SIM102  (Warp kernels: typed literals declare dynamic loop variables)
