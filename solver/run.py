"""The time loop: builds the state, grid, passes and integrator of a run and drives them; no physics, no file formats.

``Simulation.run`` saves PART 0, then launches batches of steps with no host round trip: when a step ends at or past
the next output time (or TimeMax, or MinFluidStop triggers), a device flag turns the remaining launches of the batch
into no-ops, and the host reads the control block once per batch. Output times follow DualSPHysics: a part is
written after the first step whose end time is >= the next output time, and the next output time is the first
multiple of TimeOut strictly greater than t.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import warp as wp

from formats.arrays import column_bounds
from formats.errors import CaseError, ConfigError, SimulationError

from . import diagnostics
from .config import SolverConfig
from .diagnostics import Excluded
from .integrators import INTEGRATORS
from .launch import Launcher, replay
from .loads import check_contiguous
from .neighbours import CellGrid, CellSort
from .passes import (
    ForceParams,
    ForceTuning,
    default_tuning,
    force_pass,
    hand_over_tau,
    launch_blocks,
    prepare_interaction,
    shifting_displacement,
)
from .pass_choice import GATHER, ONCE, ONCE_Z, PassChooser
from .passes_once import (
    finish_pairs_once,
    mark_wall_cells,
    once_launch_blocks,
    pairs_once_pass,
    pairs_once_unsupported,
)
from .periodic import default_limits, resolve_domain
from .physics.ddt import DdtParams
from .physics.eos import Tait
from .physics.shifting import ShiftParams
from .physics.viscosity import ViscoParams
from .state import (
    CF_DT,
    CF_DTHI,
    CF_DTLO,
    CF_DTSUM,
    CF_SIZE,
    CF_T,
    CF_TMAX,
    CF_TOUT,
    CI_FROZEN,
    CI_NAN,
    CI_NDTMIN,
    CI_NP,
    CI_NPB,
    CI_NSTEP,
    CI_NSUB,
    CI_SIZE,
    CI_STOP,
    CI_VCOUNT,
    TYPE_FIXED,
    TYPE_FLOATING,
    TYPE_FLUID,
    TYPE_MOVING,
    ParticleState,
    fit_problem,
    make_code,
    vec6,
)
from .timestep import TimeStep

log = logging.getLogger(__name__)

#: most steps launched between two reads of the control block
MAX_BATCH = 256


@dataclass
class InitialState:
    """Particles at the start of a run (Case.bi4 or a restart PART), host numpy.

    Attributes:
        idp: (N,) uint32; pos: (N, 3) float64 [m]; vel: (N, 3) float32 [m/s]; rhop: (N,) float32 [kg/m^3].
        time: start time [s]; step: step count; symplectic_dtpre: dt of the first Symplectic step (0 = DtIni).
        case_bounds: the case's particle limits (Case.bi4 ``CasePosMin/Max``; None: those of ``pos``), which the
            cells cover: a restart must give those of the case, not of its PART, to keep the uninterrupted run's cells.
        extra: exact-restart arrays from :attr:`Snapshot.extra` (same row order as idp): ``velrho_m1`` (N, 4),
            ``tau`` (N, 6), ``verlet_count`` (1,).
    """

    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    time: float = 0.0
    step: int = 0
    symplectic_dtpre: float = 0.0
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    case_bounds: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        self.idp = np.ascontiguousarray(self.idp, dtype=np.uint32)
        self.pos = np.ascontiguousarray(self.pos, dtype=np.float64).reshape(-1, 3)
        self.vel = np.ascontiguousarray(self.vel, dtype=np.float32).reshape(-1, 3)
        self.rhop = np.ascontiguousarray(self.rhop, dtype=np.float32).reshape(-1)
        n = len(self.idp)
        for name in ("pos", "vel", "rhop"):
            if len(getattr(self, name)) != n:
                raise CaseError(f"initial state: {name} has {len(getattr(self, name))} rows, idp has {n}")

    @classmethod
    def from_part(cls, info: Any, part: Any) -> InitialState:
        """From ``formats.partdata`` (CaseInfo, PartData) of Case.bi4 or a Part file."""
        extra = dict(getattr(part, "extra_arrays", None) or {})
        values = dict(getattr(part, "extra_values", None) or {})
        dtpre = values.get("SymplecticDtPre", values.get("symplectic_dtpre", 0.0)) or 0.0
        time = getattr(part, "time_step", getattr(part, "time", 0.0))
        return cls(idp=part.idp, pos=part.pos, vel=part.vel, rhop=part.rhop, time=float(time or 0.0),
                   step=int(getattr(part, "step", 0)), symplectic_dtpre=float(dtpre),
                   extra={k: np.asarray(v) for k, v in extra.items() if k in ("velrho_m1", "tau", "verlet_count")})


@dataclass
class Snapshot:
    """State at an output time (host numpy copies of the valid particles, in the engine's cell order).

    Attributes:
        time, step: simulated time [s] and step count.
        idp, pos, vel, rhop: valid particles ((N,) uint32, (N, 3) float64, (N, 3) float32, (N,) float32).
        excluded: particles excluded since the previous snapshot.
        nsteps, dt_mean, dt_min, dt_max: steps and dt statistics since the previous snapshot.
        dtmin_adjusted: steps (total) whose dt was raised to DtMin.
        npok, nbound, nfluid: valid particle counts; nout_total: excluded since the start.
        symplectic_dtpre: dt of the next Symplectic step.
        extra: exact-restart state: ``velrho_m1`` (N, 4) Verlet, ``tau`` (N, 6) SPS, ``verlet_count`` (1,), ``code``
            (N,) uint32 when the run has inout zones.
    """

    time: float
    step: int
    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    excluded: Excluded
    nsteps: int
    dt_mean: float
    dt_min: float
    dt_max: float
    dtmin_adjusted: int
    npok: int
    nbound: int
    nfluid: int
    nout_total: int
    symplectic_dtpre: float
    extra: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class _Record:
    """Recorded launches (solver.launch) valid for ``key`` (the particle count, ...), with their CUDA graph once
    captured and the number of times they have run."""

    key: Any
    ops: list
    graph: Any = None
    uses: int = 0


def particle_types(idp: np.ndarray, config: SolverConfig) -> np.ndarray:
    """Particle type (0 fixed, 1 moving, 2 floating, 3 fluid) from the id ranges of the case (DualSPHysics B.8)."""
    p = config.particles
    t = np.full(len(idp), TYPE_FLUID, dtype=np.uint32)
    t[idp < p.nfixed + p.nmoving + p.nfloat] = TYPE_FLOATING
    t[idp < p.nfixed + p.nmoving] = TYPE_MOVING
    t[idp < p.nfixed] = TYPE_FIXED
    return t


def _search_grid(dmin: np.ndarray, dmax: np.ndarray, config: SolverConfig, tuning: ForceTuning,
                 initial: InitialState) -> CellGrid:
    """The neighbour-search grid: cells of 2h / search_div (CellMode's divisor when 0) over the case's particle
    limits plus the default domain border (``tuning.grid`` "case"; "domain": the whole domain); a periodic axis too
    short for cells of h falls back to cells of 2h (the neighbour set is the same either way)."""
    div = tuning.search_div or config.cell_div
    size = 2.0 * config.constants.h / div
    extent = None
    if tuning.grid == "case":
        bounds = initial.case_bounds if initial.case_bounds is not None else column_bounds(initial.pos)
        extent = default_limits(config, *bounds)
    try:
        return CellGrid(dmin, dmax, size, config.constants.dim, config.periodic.axes, div, extent)
    except ConfigError:
        if div == 1:
            raise
        log.info("periodic axis too short for search cells of h; using cells of 2h")
        return CellGrid(dmin, dmax, 2.0 * config.constants.h, config.constants.dim, config.periodic.axes, 1, extent)


def _force_passes(config: SolverConfig, shifting: Any, cells: CellGrid, tuning: ForceTuning,
                  pairs_once: bool) -> dict[str, tuple[Any, bool]]:
    """The force passes a run builds, by name (solver.pass_choice's names, in its order): (kernel, whether it is a
    pair-once pass). The gather pass "all" unless the pair-once pass "once" (``tuning.once_rows``) replaces it; with
    ``tuning.pairs`` "auto" both, and the "z" split "once_z" when "once" computes every row once."""
    args = (config.smoothing, config.viscosity, config.ddt)
    dim, div = config.constants.dim, cells.cell_div
    auto = pairs_once and tuning.pairs == "auto"
    passes: dict[str, tuple[Any, bool]] = {}
    if not pairs_once or auto:
        passes[GATHER] = (force_pass(*args, shifting, config.boundary_option, dim, div, tuning, cells.periodic), False)
    if pairs_once:
        passes[ONCE] = (pairs_once_pass(*args, config.boundary_option, dim, div, tuning), True)
        if auto and tuning.once_rows == "all":
            split = dataclasses.replace(tuning, once_rows="z")
            passes[ONCE_Z] = (pairs_once_pass(*args, config.boundary_option, dim, div, split), True)
    return passes


class Simulation:
    """One run of the engine on a Warp device.

    Reachable from hooks (inlet/outlet zones, tests): ``config``, ``device``, ``state`` (:class:`ParticleState`),
    ``cells`` (:class:`CellGrid`), ``neighbours`` (:class:`CellSort`, with ``begin``), ``ctl_i``/``ctl_f`` (device
    control block, indices in :mod:`solver.state`), ``dt_array`` (1-element float64 device view of the current dt),
    ``passes`` (the force passes built, by name; ``pass_now``: the one the next step runs; ``chooser`` with
    ForceTuning.pairs "auto") and the parameter structs ``force_params``, ``kernel_params``, ``visco_params``,
    ``ddt_params``, ``shift_params``, ``eos_params``, ``integrator``, ``timestep``.

    Zones: objects with optional ``extra_capacity`` (int, particles they may add), ``setup(sim)`` (after allocation,
    before the first sort), ``before_step(sim, dt)`` and ``after_step(sim, dt)`` (``dt`` = ``dt_array``, read on the
    device; in ``before_step`` it still holds the previous step's dt). A zone that appends particles writes rows
    ``[state.n, state.n + k)`` and sets ``state.n``; a zone particle has its zone in ``code`` bits 8-15.
    """

    def __init__(self, config: SolverConfig, initial: InitialState, device: str = "cpu",
                 zones: Sequence[Any] = (), tuning: ForceTuning | None = None) -> None:
        self.config = config
        self.device = wp.get_device(device)
        self.tuning = tuning if tuning is not None else default_tuning(self.device)
        self.zones = tuple(zones)
        self.stop_reason: str | None = None
        c = config.constants
        n = len(initial.idp)
        if n == 0:
            raise CaseError("the case has no particles")
        ptype = particle_types(initial.idp, config)
        fluid = ptype == TYPE_FLUID
        if config.rhop_out_min < config.rhop_out_max and fluid.any():
            r = initial.rhop[fluid]
            bad = (r < config.rhop_out_min) | (r > config.rhop_out_max)
            if bad.any():
                raise CaseError(f"{int(bad.sum())} initial fluid densities are outside RhopOutMin/Max "
                                f"[{config.rhop_out_min:g}, {config.rhop_out_max:g}]")
        self.nfluid_initial = int(config.particles.nfluid or fluid.sum())
        #: boundary particles (their count never changes: an excluded one stops the run); the pair-once pass runs
        #: one thread per row after them
        self.nbound = int(n - fluid.sum())
        capacity = n + sum(int(getattr(z, "extra_capacity", 0)) for z in self.zones)

        dmin, dmax = resolve_domain(config, initial.pos)
        self.cells = _search_grid(dmin, dmax, config, self.tuning, initial)
        shifting, shift_coef, shift_tfs = config.shifting_option, config.shift_coef, config.shift_tfs
        #: boxes that confine the shifting of a run without its own (the zones' release regions), or None
        self.shift_boxes = None
        confined = None if shifting.enabled else next(
            (r for z in self.zones if hasattr(z, "shift_regions") and (r := z.shift_regions(config)) is not None), None)
        if confined is not None:
            shifting, shift_coef, shift_tfs = confined.option, confined.coef, confined.tfs
            lo, hi = (np.array([b[k] for b in confined.boxes], dtype=np.float64) for k in (0, 1))
            self.shift_boxes = (wp.array(lo, dtype=wp.vec3d, device=self.device),
                                wp.array(hi, dtype=wp.vec3d, device=self.device))
        options = config.state_options() | ({"shifting"} if shifting.enabled else set())
        device_info = wp.get_device(self.device)
        problem = fit_problem(capacity, options, self.cells.nkeys,
                              int(device_info.free_memory) if device_info.is_cuda else 0, str(device_info))
        if problem:
            raise SimulationError(problem)
        self.state = st = ParticleState(capacity, options, self.device)
        st.n = n
        velrho = np.concatenate([initial.vel.astype(np.float32), initial.rhop[:, None].astype(np.float32)], axis=1)
        velrho[~fluid, :3] = 0.0
        st.upload("idp", initial.idp)
        code = initial.extra.get("code")
        st.upload("code", make_code(ptype) if code is None else np.asarray(code, np.uint32))
        st.upload("pos", initial.pos)
        st.upload("velrho", velrho)
        if st.has("velrho_m1"):
            st.upload("velrho_m1", initial.extra.get("velrho_m1", velrho).astype(np.float32))
        if st.has("pos_pre"):
            st.upload("pos_pre", initial.pos)
            st.upload("velrho_pre", velrho)
        if st.has("tau") and "tau" in initial.extra:
            st.upload("tau", initial.extra["tau"].astype(np.float32))

        # control block
        ci = np.zeros(CI_SIZE, dtype=np.int32)
        ci[CI_NSTEP] = initial.step
        ci[CI_VCOUNT] = int(np.asarray(initial.extra.get("verlet_count", [0])).ravel()[0])
        cf = np.zeros(CF_SIZE, dtype=np.float64)
        cf[CF_T] = initial.time
        cf[CF_DT] = initial.symplectic_dtpre if initial.symplectic_dtpre > 0 else config.dt_ini
        cf[CF_DTLO] = math.inf
        cf[CF_TMAX] = config.time_max
        cf[CF_TOUT] = math.inf
        self.ctl_i = wp.array(ci, dtype=wp.int32, device=self.device)
        self.ctl_f = wp.array(cf, dtype=wp.float64, device=self.device)
        self.dt_array = self.ctl_f[CF_DT:CF_DT + 1]
        self._nout_total = 0
        self._thresholds: set[float] = set()

        # physics parameters (numbers only: no recompilation when they change)
        self.force_params = fp = ForceParams()
        fp.massf, fp.massb = float(c.massfluid), float(c.massbound)
        fp.ks2 = float(c.kernel_size) ** 2
        fp.eta2 = float(c.eta2)
        fp.dimf = float(c.dim)
        self.kernel_params = config.smoothing.Params()
        config.smoothing.fill(self.kernel_params, c.h, c.dim)
        self.visco_params = ViscoParams()
        config.viscosity.fill(self.visco_params, c.h, c.cs0, config.visco, config.visco_bound_factor, c.dp, c.dim)
        self.ddt_params = DdtParams()
        config.ddt.fill(self.ddt_params, config.density_dt_value, c.h, c.cs0, c.rho0, c.gravity[2], c.b, c.gamma)
        self.shift_params = ShiftParams()
        shifting.fill(self.shift_params, shift_coef, shift_tfs, c.h, c.dp, c.dim)
        self.eos_params = Tait.Params()
        Tait.fill(self.eos_params, c.b, c.rho0, c.gamma)

        #: the pair-once pass is built (ForceTuning.pairs "once" or "auto", where the options allow it:
        #: solver.passes_once)
        self.pairs_once = False
        if self.tuning.pairs in ("once", "auto"):
            why = pairs_once_unsupported(config.smoothing, config.viscosity, config.ddt, shifting,
                                         config.boundary_option, self.tuning, self.cells.periodic)
            self.pairs_once = why is None
            if why is not None:
                log.info("force tuning pairs=%s does not support %s: every particle sums its neighbours",
                         self.tuning.pairs, why)
        #: the pair-once pass's DDT is cancelled by wall neighbours (DBC with Molteni or Fourtakas)
        self.pairs_once_cancel = self.pairs_once and config.ddt.enabled and config.ddt.wall_rule(
            config.boundary_option.wall_kind) == "cancel"
        #: the force passes built, by name (:func:`_force_passes`); ``pass_now`` names the next step's; with
        #: "auto" the ``chooser`` picks it by timing (solver.pass_choice)
        self.passes = _force_passes(config, shifting, self.cells, self.tuning, self.pairs_once)
        self.chooser = PassChooser(tuple(self.passes)) if len(self.passes) > 1 else None
        self.pass_now = next(iter(self.passes))
        self.once_blocks = once_launch_blocks(self.tuning) if self.pairs_once else 0
        self.gather_blocks = launch_blocks(self.tuning, config.viscosity, shifting)
        self.use_shift = int(shifting.enabled)
        dummy4 = wp.zeros(1, dtype=wp.vec4, device=self.device)
        self._no_box = wp.zeros(1, dtype=wp.vec3d, device=self.device)
        dummy6 = wp.zeros(1, dtype=vec6, device=self.device)
        self.shift_array = st.shift if st.has("shift") else dummy4
        self._tau = st.tau if st.has("tau") else dummy6
        self._tau_new = st.tau_new if st.has("tau_new") else dummy6
        self.launcher = Launcher(self.device)
        #: the recorded step of each pass (by name), and the sort's
        self._step_records: dict[str, _Record] = {}
        self._sort_record: _Record | None = None
        #: CUDA graphs captured so far (a batch that captured one is not timed by the chooser)
        self.captures = 0
        #: capture the recorded step (and a zone's re-sort) into CUDA graphs (CUDA only)
        self.use_graph = True
        #: replays of a record before it is captured: 0 without zones; with zones 1, since their particle count may
        #: change from one step to the next (an inlet releases a layer every ~dp / v), and a graph captured for one
        #: step would cost more than it saves
        self.graph_after = 1 if self.zones else 0
        self.neighbours = CellSort(st, self.cells, self.ctl_i,
                                   diagnostics.min_fluid_count(config.min_fluid_stop, self.nfluid_initial),
                                   self.launcher)
        check_contiguous(st.posl, st.velrho, self.neighbours.begin)  # read through solver.loads in the passes
        self.timestep = TimeStep(config, self.device, self.ctl_i, self.ctl_f, self.launcher)
        self.integrator = INTEGRATORS[config.step_algorithm](self)
        self._load_modules()
        self._hooks_before = [z for z in self.zones if hasattr(z, "before_step")]
        self._hooks_after = [z for z in self.zones if hasattr(z, "after_step")]
        #: a zone re-sorts the state after every step (inout: new, released and deleted particles): that sort is
        #: then the step's closing sort too
        self.zone_resorts = any(getattr(z, "resorts_after_step", False) for z in self._hooks_after)
        for z in self.zones:
            if hasattr(z, "setup"):
                z.setup(self)
        self.sort()
        walls_fixed = not np.isin(ptype, (TYPE_MOVING, TYPE_FLOATING)).any()
        if walls_fixed:
            # fixed walls keep their rows: later sorts order only what can move (same order, fewer rows)
            self.neighbours.hold_boundary()
        if self.pairs_once:
            # the cells with a wall in reach (one bit each), where the pair-once pass keeps a partner's DDT summand
            # apart; with walls that move, every cell
            nwords = (self.cells.nct + 31) // 32
            if walls_fixed:
                self.wall_cells = wp.zeros(nwords, dtype=wp.uint32, device=self.device)
                if self.nbound:
                    wp.launch(mark_wall_cells, self.nbound, [self.cells.grid, st.pos, self.ctl_i, self.wall_cells],
                              device=self.device)
            else:
                self.wall_cells = wp.full(nwords, 0xFFFFFFFF, dtype=wp.uint32, device=self.device)
        self._part0_done = False

    @property
    def once_now(self) -> bool:
        """Whether the next step's force pass is a pair-once pass (its viscous dt maximum is then in the dt
        reduction, not in ``viscdt``)."""
        return self.passes[self.pass_now][1]

    # --- building blocks (launch only, no synchronisation) -----------------------------------------------------
    def kernels(self) -> list:
        """Every kernel the run launches."""
        ks = [k for k, _ in self.passes.values()]
        ks += [prepare_interaction, shifting_displacement, hand_over_tau, diagnostics.mark_dead, finish_pairs_once]
        return ks + self.neighbours.kernels() + self.timestep.kernels() + self.integrator.kernels()

    def _load_modules(self) -> None:
        """Compile and load every module before step 0 (nothing compiles inside the loop)."""
        seen = set()
        for k in self.kernels():
            if id(k.module) not in seen:
                seen.add(id(k.module))
                wp.load_module(k.module, device=self.device)

    def sort(self, step_end: bool = True) -> None:
        """Cell sort + pre-interaction arrays (cell-local positions, pressure); MinFluidStop only at step ends.

        Inside a step it is part of the step's record. Called on its own (by the inout zones after every step, which
        changes the particles) its ~10 launches are replayed from a record of the same particle count, as the step
        is: packing each launch's arguments anew costs ~40 us of Python per launch.
        """
        if self.launcher.recording:
            self._sort_launches(step_end)
            return
        key = (self.state.n, step_end, self.neighbours.held)
        if self._sort_record is None or self._sort_record.key != key:
            self._sort_record = _Record(key, self.launcher.record(lambda: self._sort_launches(step_end)))
        # a graph pays off only for the zones' re-sort after every step (else: the first sort, PARTs with exclusions)
        self._run_record(self._sort_record, graph=self.zone_resorts)

    def end_step_sort(self) -> None:
        """The step's closing sort, left to the zone that re-sorts after the step when there is one (one sort per
        step instead of two; the zone's kernels do not depend on the particle order)."""
        if not self.zone_resorts:
            self.sort()

    def _sort_launches(self, step_end: bool) -> None:
        st = self.state
        self.neighbours.sort(check_stop=step_end)
        if st.n:
            self.launcher.launch(prepare_interaction, st.n, [self.cells.grid, st.pos, st.velrho, self.eos_params,
                                                             self.ctl_i, st.posl])

    def interact(self) -> None:
        """Force/continuity pass over the sorted state (and the SPS tau hand-over)."""
        st = self.state
        if st.n == 0:
            return
        L = self.launcher
        kernel, once = self.passes[self.pass_now]
        if once:
            # the pass adds into the accumulators (atomics), so they start at zero; its viscous dt maximum goes
            # straight into the dt reduction
            L.call(st.acerho.zero_)
            L.call(st.viscdt.zero_)
            # one thread per row after the walls (they compute nothing): at dp 0.006 39 % fewer blocks
            L.launch(kernel, max(st.n - self.nbound, 1),
                     [self.cells.grid, self.neighbours.begin, st.pos, self.ctl_i, st.posl, st.velrho, self.force_params,
                      self.kernel_params, self.visco_params, self.ddt_params, st.acerho, st.viscdt, st.code,
                      self.timestep.red, self.wall_cells])
            two_d = self.config.constants.dim == 2
            if self.pairs_once_cancel or two_d:  # else nothing is left to finish (the DDT sums are all in acerho)
                L.launch(finish_pairs_once, st.n, [self.ctl_i, self.ddt_params, int(self.pairs_once_cancel),
                                                   int(two_d), st.acerho, st.viscdt, st.code])
            return
        L.launch(kernel, st.n, [self.cells.grid, self.neighbours.begin, st.pos, self.ctl_i, st.posl, st.velrho,
                                self._tau, self.force_params, self.kernel_params, self.visco_params, self.ddt_params,
                                st.acerho, st.viscdt, self._tau_new, self.shift_array])
        if st.has("tau"):
            L.launch(hand_over_tau, st.n, [self.ctl_i, self._tau_new, self._tau])

    def shift_displacement(self) -> None:
        """Shifting pass (after dt is known), when shifting is on."""
        if self.use_shift and self.state.n:
            lo, hi = self.shift_boxes if self.shift_boxes is not None else (self._no_box, self._no_box)
            nbox = lo.shape[0] if self.shift_boxes is not None else 0
            self.launcher.launch(shifting_displacement, self.state.n,
                                 [self.ctl_i, self.ctl_f, self.state.velrho, self.shift_params, self.state.pos, lo, hi,
                                  nbox, self.shift_array])

    def _run_record(self, rec: _Record, graph: bool = True) -> None:
        """Run a record: from its CUDA graph, captured once it has been replayed ``graph_after`` times (``graph``:
        whether this record may have one), or replayed."""
        if (graph and rec.graph is None and rec.uses >= self.graph_after and self.use_graph
                and self.device.is_cuda):
            rec.graph = self._capture(rec.ops)
            self.captures += 1
        rec.uses += 1
        if rec.graph is not None:
            wp.capture_launch(rec.graph)
        else:
            replay(rec.ops)

    def _capture(self, ops: list) -> Any:
        """Capture a recorded step into a CUDA graph (None, and graphs off, if the capture fails)."""
        try:
            with wp.ScopedCapture(device=self.device) as cap:
                replay(ops)
            return cap.graph
        except Exception as e:  # noqa: BLE001 - any capture failure falls back to plain replay
            log.warning("CUDA graph capture of a step failed (%s); replaying launches instead", e)
            self.use_graph = False
            return None

    def invalidate(self) -> None:
        """Drop the recorded step: call after changing a parameter struct or reallocating an array."""
        self._step_records.clear()
        self._sort_record = None

    def _launch_step(self) -> None:
        """Launch one step: hooks, then the integrator's schedule, replayed from a record while n is unchanged."""
        for z in self._hooks_before:
            z.before_step(self, self.dt_array)
        key = (self.state.n, self.neighbours.held)
        rec = self._step_records.get(self.pass_now)
        if rec is None or rec.key != key:
            rec = self._step_records[self.pass_now] = _Record(key, self.launcher.record(self.integrator.step))
        self._run_record(rec)
        for z in self._hooks_after:
            z.after_step(self, self.dt_array)

    # --- host-side control ---------------------------------------------------------------------------------
    def _read_ctl(self) -> tuple[np.ndarray, np.ndarray]:
        return self.ctl_i.numpy().copy(), self.ctl_f.numpy().copy()

    def _write_ctl(self, ci: np.ndarray, cf: np.ndarray) -> None:
        self.ctl_i.assign(ci)
        self.ctl_f.assign(cf)

    def _check_flags(self, ci: np.ndarray, cf: np.ndarray) -> None:
        if ci[CI_NAN]:
            raise SimulationError(f"t={cf[CF_T]:.6g} s, step {ci[CI_NSTEP]}: the time step is NaN or infinite")
        if ci[CI_STOP] and self.stop_reason is None:
            nf = int(ci[CI_NP] - ci[CI_NPB])
            self.stop_reason = ("no fluid particles left" if nf == 0 else
                                f"fluid particles ({nf}) below MinFluidStop={self.config.min_fluid_stop:g} "
                                f"of {self.nfluid_initial}")

    @property
    def time(self) -> float:
        """Simulated time [s] (synchronises with the device)."""
        return float(self.ctl_f.numpy()[CF_T])

    @property
    def nstep(self) -> int:
        """Steps done (synchronises with the device)."""
        return int(self.ctl_i.numpy()[CI_NSTEP])

    def step(self) -> None:
        """Advance exactly one step, ignoring the output schedule (synchronises; for tests and debugging)."""
        ci, cf = self._read_ctl()
        if ci[CI_STOP]:
            raise SimulationError(f"the run has stopped: {self.stop_reason or 'MinFluidStop'}")
        tout, tmax = cf[CF_TOUT], cf[CF_TMAX]
        ci[CI_FROZEN] = 0
        cf[CF_TOUT] = math.inf
        cf[CF_TMAX] = math.inf
        self._write_ctl(ci, cf)
        self._launch_step()
        ci, cf = self._read_ctl()
        self._check_flags(ci, cf)
        cf[CF_TOUT], cf[CF_TMAX] = tout, tmax
        self.ctl_f.assign(cf)

    def snapshot(self) -> Snapshot:
        """Host copy of the current state; records and drops the excluded particles, drops the zones' deleted (dead)
        ones (synchronises)."""
        st = self.state
        ci, cf = self._read_ctl()
        npok, npb = int(ci[CI_NP]), int(ci[CI_NPB])
        nct = self.cells.nct
        # begin[2 nct ..]: starts of the excluded, inactive and dead ranges, and the end (solver.neighbours)
        b = self.neighbours.begin[2 * nct:2 * nct + 4].numpy()
        n_excl = int(b[1] - b[0])
        n_dead = int(b[3] - b[2])  # deleted by inout zones since the last snapshot (never reported), at the tail
        exc = diagnostics.collect_excluded(st, npok, n_excl)
        velrho = st.download("velrho", 0, npok)
        snap = Snapshot(time=float(cf[CF_T]), step=int(ci[CI_NSTEP]), idp=st.download("idp", 0, npok),
                        pos=st.download("pos", 0, npok), vel=velrho[:, :3].copy(), rhop=velrho[:, 3].copy(),
                        excluded=exc, nsteps=int(ci[CI_NSUB]),
                        dt_mean=float(cf[CF_DTSUM] / ci[CI_NSUB]) if ci[CI_NSUB] else 0.0,
                        dt_min=float(cf[CF_DTLO]) if ci[CI_NSUB] else 0.0, dt_max=float(cf[CF_DTHI]),
                        dtmin_adjusted=int(ci[CI_NDTMIN]), npok=npok, nbound=npb, nfluid=npok - npb,
                        nout_total=self._nout_total + len(exc),
                        symplectic_dtpre=float(cf[CF_DT]) if self.config.step_algorithm == 2 else 0.0)
        if st.has("velrho_m1"):
            snap.extra["velrho_m1"] = st.download("velrho_m1", 0, npok)
            snap.extra["verlet_count"] = np.array([ci[CI_VCOUNT]], dtype=np.int32)
        if st.has("tau"):
            snap.extra["tau"] = st.download("tau", 0, npok)
        if self.zones:  # zone membership of buffer particles (code bits) for a restart with zones
            snap.extra["code"] = st.download("code", 0, npok)
        diagnostics.check_finite(snap.time, snap.pos, snap.vel, snap.rhop)
        diagnostics.warn_excluded(len(exc), self.nfluid_initial, self._thresholds)
        self._nout_total += len(exc)
        ci[CI_NSUB] = 0
        cf[CF_DTSUM] = 0.0
        cf[CF_DTLO] = math.inf
        cf[CF_DTHI] = 0.0
        self._write_ctl(ci, cf)
        if n_excl:
            self.sort()  # the excluded ones, now dead too, join the dead tail
        st.n -= n_excl + n_dead
        return snap

    def run(self, on_part: Callable[[Snapshot], None], on_progress: Callable[[float, int], None] | None = None,
            tmax: float | None = None) -> None:
        """Run to ``tmax`` (default TimeMax), calling ``on_part`` with PART 0 and at every output time.

        Raises:
            SimulationError: NaN time step or values, or a boundary particle excluded.
        """
        tmax = self.config.time_max if tmax is None else float(tmax)
        tout = self.config.time_out
        if not self._part0_done:
            on_part(self.snapshot())
            self._part0_done = True
        ci, cf = self._read_ctl()
        while self.stop_reason is None and cf[CF_T] < tmax:
            t = float(cf[CF_T])
            nxt = (math.floor(t / tout) + 1) * tout
            while nxt <= t:
                nxt += tout
            ci[CI_FROZEN] = 0
            cf[CF_TOUT] = nxt
            cf[CF_TMAX] = tmax
            self._write_ctl(ci, cf)
            while True:
                dt = max(float(cf[CF_DT]), 1e-30)
                batch = int(min(MAX_BATCH, max(1, math.ceil((min(nxt, tmax) - cf[CF_T]) / dt))))
                if self.chooser is not None:
                    mode, cap = self.chooser.mode()
                    self.pass_now = mode
                    batch = min(batch, cap or batch)
                    step0, captures0, t0 = int(ci[CI_NSTEP]), self.captures, time.perf_counter()
                for _ in range(batch):
                    self._launch_step()
                ci, cf = self._read_ctl()
                if self.chooser is not None:  # the read synchronised: the batch's wall time
                    self.chooser.report(mode, int(ci[CI_NSTEP]) - step0, time.perf_counter() - t0,
                                        complete=not ci[CI_FROZEN] and self.captures == captures0,
                                        step=int(ci[CI_NSTEP]))
                self._check_flags(ci, cf)
                if on_progress is not None:
                    on_progress(float(cf[CF_T]), int(ci[CI_NSTEP]))
                if ci[CI_FROZEN]:
                    break
            on_part(self.snapshot())
            ci, cf = self._read_ctl()
        if self.stop_reason is None:
            self.stop_reason = "TimeMax"
