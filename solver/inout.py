"""Inlet/outlet buffer zones of a run: setup, the per-step stage after the integrator, flow accounting, control.

:class:`InOutZones` is a zone object of ``solver.run.Simulation`` (``setup(sim)``, ``before_step(sim, dt)``,
``after_step(sim, dt)``). It owns the device zone arrays and launches the kernels of ``inout_kernels.py`` and
``inout_extrap.py``; the core only has to treat particles with a non-zero zone field in ``code`` as fluid
neighbours that its integrator does not move (state.py).

Two behaviours (docs/INOUT.md):

* ``compat``: DualSPHysics 5.4 (inout.md sections 1-3) - p = 0 or clamped hydrostatic buffer, the XML input
  treatment, flow -> velocity by the point count times dp^(dim-1) ratio.
* ``deliver`` (default): the imposed flow is delivered - buffer density extrapolated from the domain
  (imposerhop 0 -> 2) or hydrostatic without the rho >= rho0 clamp; fluid entering an inlet is converted and
  re-released without a refill (never deleted), so every return is counted; flow -> velocity by the zone's actual
  point area (N_act m/(rho0 dp)); a PI correction of the buffer speed on the measured net flux.

Per zone and per step the counters (created, released, returned, removed, ...) are summed on the host; at every
TimeOut a row goes to ``InOut_Flow.csv`` and to the log (inout.md 4.4 item 2, 4.5).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from formats.atomic import atomic_write
from formats.errors import CaseError, ConfigError, SimulationError
from formats.inoutxml import (
    NOT_SUPPORTED,
    InOutDef,
    InOutZoneDef,
    ParticlesShape,
    ZoneGeometry,
    flow_to_si,
    parse_inout,
    zone_geometry,
)
from formats.units import m3s_to_lps
from solver import inout_kernels as K
from solver.compaction import exclusive_slots
from solver.inout_extrap import extrapolate_kernel, flag_near, gather_near, gauge_kernel
from solver.launch import LaunchCache
from solver.physics.profiles import (
    RHO_CONSTANT,
    RHO_EXTRAPOLATED,
    RHO_HYDROSTATIC,
    VEL_EXTRAPOLATED,
    VEL_GRID,
    VEL_JET,
    VEL_POLY,
)
from solver.physics.shifting import ConfinedShifting, ShiftFull
from solver.state import CF_T, INACTIVE_BIT, TYPE_FLUID, make_code

log = logging.getLogger(__name__)

MODES = ("deliver", "compat")
ZSURF_UNDEFINED = 1.0e30
CSV_NAME = "InOut_Flow.csv"
CSV_HEADER = ("time;zone;behaviour;created;released;returned_converted;returned_removed;removed_back;"
              "removed_zsurf;net_particles;net_volume_m3;flow_m3s;flow_ls;mean_flow_m3s;mean_flow_ls;zsurf;"
              "speed_factor;target_flow_m3s")


@dataclass(frozen=True)
class DeliverOptions:
    """Settings of the deliver mode (solver-side extensions, outside <inout>: DualSPHysics rejects unknown elements).

    Attributes:
        feedback: enable the PI correction of the buffer speed on the measured net flux.
        kp: gain of the deficit tracking (1 = eps follows the windowed deficit with time constant T_w).
        ki: unused (kept for configuration compatibility).
        window: averaging window T_w [s]; 0 = max(0.1 s, 20 dp / v).
        start: time after which the correction acts [s]; negative = one window.
        eps_min, eps_max: clamp of the relative correction.
        rate: largest change of the correction per second [1/s].
        suction: hydrostatic density without the rho >= rho0 clamp (allows p < 0).
        release_shift: depth [dp] downstream of each inlet plane in which the fluid is shifted (Shifting 3,
            ShiftCoef -2, ShiftTFS 1.5 in 2-D / 2.75 in 3-D) when the run has no shifting of its own; 0 = off.
            Without it the fluid released by a kinematic buffer clumps into close pairs right after the plane and
            its speed and density noise grows with the back pressure until particles blow up (docs/INOUT.md 10).
    """

    feedback: bool = True
    kp: float = 1.0
    ki: float = 0.0
    window: float = 0.0
    start: float = -1.0
    eps_min: float = -0.2
    eps_max: float = 0.5
    rate: float = 2.0
    suction: bool = True
    release_shift: float = 10.0


class ZoneFlow:
    """Host-side counters and the flow correction of one zone."""

    def __init__(self, zone: InOutZoneDef, volume: float, target: float | None, window: float):
        self.zone = zone
        self.volume = volume  # particle volume m/rho0 [m^3] (2-D: m^2)
        self.target = target  # nominal inflow of the lattice release [m^3/s] (2-D m^2/s); None for outlets
        self.totals = np.zeros(K.N_COUNT, dtype=np.int64)
        self.window = window
        self.hist_t: list[float] = []
        self.hist_deficit: list[int] = []
        self.eps = 0.0
        self.last_out_t = 0.0
        self.last_out_net = 0
        self.zsurf = math.inf

    @property
    def net(self) -> int:
        """Net particles delivered into the fluid: released - returned (converted or removed)."""
        t = self.totals
        return int(t[K.C_RELEASED] - t[K.C_CONVERTED] - t[K.C_REMOVED_FLUID])

    @property
    def deficit(self) -> int:
        """Particles of the lattice release not delivered: returned (converted or removed) minus re-released."""
        t = self.totals
        return int(t[K.C_CONVERTED] + t[K.C_REMOVED_FLUID] - t[K.C_RELEASED_EXTRA])

    def add(self, t: float, counts: np.ndarray) -> None:
        self.totals += counts
        self.hist_t.append(t)
        self.hist_deficit.append(self.deficit)
        while len(self.hist_t) > 2 and self.hist_t[1] < t - 2.0 * self.window:  # keep two windows
            self.hist_t.pop(0)
            self.hist_deficit.pop(0)

    def window_deficit(self, t: float) -> float | None:
        """Relative deficit d = (deficit rate x V_p) / Q over the last window; None before one window exists."""
        if not self.hist_t or t - self.hist_t[0] < self.window or not self.target:
            return None
        idx = int(np.searchsorted(np.asarray(self.hist_t), t - self.window))
        idx = max(0, min(idx, len(self.hist_t) - 1))
        dt = t - self.hist_t[idx]
        if dt <= 0:
            return None
        return (self.hist_deficit[-1] - self.hist_deficit[idx]) * self.volume / dt / self.target

    def control(self, t: float, dt: float, opts: DeliverOptions, start: float) -> None:
        """Speed correction eps: a first-order tracking of the measured relative deficit d over the window.

        The lattice release of the buffer is exactly Q (1 + eps) (kinematic conveyor), and the delivered flow is
        that minus the deficit (returns not re-released, removals): Q_net = Q (1 + eps - d). The error
        e = 1 - Q_net / Q = d - eps is driven to zero by d(eps)/dt = K_p e / T_w (clamped, rate-limited), which
        counts only whole returns and so carries none of the phase noise of the conveyor's column bursts.
        """
        if self.target is None or self.target <= 0 or t < start:
            return
        d = self.window_deficit(t)
        if d is None:
            return
        e = d - self.eps
        want = self.eps + min(1.0, max(opts.kp, 1e-6) * dt / self.window) * e
        want = min(max(want, opts.eps_min), opts.eps_max)
        step = opts.rate * dt
        self.eps += min(max(want - self.eps, -step), step)


class InOutZones:
    """The inlet/outlet zones of one run (a ``Simulation`` zone object).

    Args:
        definition: parsed ``<inout>`` (see :func:`from_case_xml`).
        mode: ``"deliver"`` (default) or ``"compat"``.
        options: deliver-mode settings.
        mk_points: positions of the mk fluid particles for ``<particles mkfluid>`` zones, by mkfluid.
        dirout: folder of ``InOut_Flow.csv`` (None: no file).
    """

    #: after_step ends with ``sim.sort()``, which the core then uses as the step's closing sort
    resorts_after_step = True

    def __init__(self, definition: InOutDef, mode: str = "deliver", options: DeliverOptions | None = None,
                 mk_points: dict[int, np.ndarray] | None = None, dirout: str | Path | None = None, config=None,
                 mk_ranges: dict[int, tuple[int, int]] | None = None):
        if mode not in MODES:
            raise ConfigError(f'inout mode "{mode}" is not supported; expected one of {", ".join(MODES)}')
        self.definition = definition
        self.mode = mode
        self.options = options or DeliverOptions()
        self.mk_points = mk_points or {}
        self.mk_ranges = mk_ranges or {}  # mkfluid -> (first id, count) of the particles a zone takes over
        self.dirout = Path(dirout) if dirout is not None else None
        self._refuse_unsupported()
        self.geoms: list[ZoneGeometry] = []
        self.flows: list[ZoneFlow] = []
        self.rows: list[dict] = []
        self.t = 0.0
        self.nstep = 0
        self._ready = False
        self._restore: dict | None = None
        self.extra_capacity = 0
        if config is not None:
            self._prepare(config)

    def _prepare(self, cfg) -> None:
        """Geometry of every zone and the particle capacity the zones need (read by Simulation before setup).

        Capacity = initial buffer + memoryresize size0 N0 + the particles the inlets can release up to TimeMax
        (all of them staying in the domain), since the core cannot grow its arrays during a run.
        """
        if self.geoms:
            return
        c = cfg.constants
        for z in self.definition.zones:
            pts = None
            if isinstance(z.shape, ParticlesShape):
                pts = self.mk_points.get(z.shape.mkfluid)
                if pts is None:
                    raise ConfigError(z.where() + f"<particles mkfluid=\"{z.shape.mkfluid}\"> zones need the mk "
                                      "fluid particles (InOutZones.from_case_xml reads them from Case.bi4, or pass "
                                      "mk_points)")
            self.geoms.append(zone_geometry(z, c.dp, c.dim, c.posy2d, pts))
        n0 = sum(len(g.points) * z.layers for z, g in zip(self.definition.zones, self.geoms, strict=True))
        tmax = float(getattr(cfg, "time_max", 0.0) or 0.0)
        released = 0.0
        for z, g in zip(self.definition.zones, self.geoms, strict=True):
            vmax = max(abs(z.velocity.vmax), abs(z.velocity.vmin))
            if z.velocity.flow is not None:
                q = flow_to_si(vmax, z.velocity.flow.units, c.dim)
                vmax = q / max(g.n_active() * (c.massfluid / c.rho0) / c.dp, 1e-30)
            if z.velocity.mode == 2:
                vmax = 0.0
            released += len(g.points) * vmax * (1.0 + self.options.eps_max) * tmax / c.dp
        self.n0 = n0
        self.extra_capacity = int(n0 * (1.0 + self.definition.memoryresize_size0) + 1.2 * released) + 64

    def shift_regions(self, cfg) -> ConfinedShifting | None:
        """The release shifting the core applies in a run without shifting (DeliverOptions.release_shift): full
        shifting, ShiftCoef -2, ShiftTFS 1.5 (2-D) / 2.75 (3-D), in one box per inlet zone in deliver mode (the
        zone's points swept ``release_shift`` dp downstream along its direction, widened by 2h); None in compat
        mode, with ``release_shift`` 0 or without inlets."""
        if self.mode != "deliver" or self.options.release_shift <= 0:
            return None
        self._prepare(cfg)
        c = cfg.constants
        depth = float(self.options.release_shift) * c.dp
        boxes = []
        for z, g in zip(self.definition.zones, self.geoms, strict=True):
            if z.behaviour != "inlet" or len(g.points) == 0:
                continue
            pts = np.vstack([g.points, g.points + depth * np.asarray(g.direction, float)])
            lo = pts.min(axis=0) - 2.0 * c.h
            hi = pts.max(axis=0) + 2.0 * c.h
            if c.dim == 2:
                lo[1], hi[1] = -1e30, 1e30
            boxes.append((lo, hi))
        if not boxes:
            return None
        return ConfinedShifting(ShiftFull, -2.0, 1.5 if c.dim == 2 else 2.75, boxes)

    # -- construction -------------------------------------------------------------------------------------------------
    @classmethod
    def from_case_xml(cls, path: str | Path, dim: int, mode: str | None = None, **kw) -> InOutZones | None:
        """Parse ``<execution><special><inout>`` of a Case.xml; None when the case has no active inout.

        Args:
            path: the Case.xml.
            dim: 2 or 3.
            mode: ``deliver``/``compat``; None reads ``<parameter key="InOutMode">`` (default deliver).
            **kw: the other constructor arguments (options, mk_points, dirout, config).
        """
        from lxml import etree

        path = Path(path)
        try:
            parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
            root = etree.parse(str(path), parser).getroot()
        except (OSError, etree.XMLSyntaxError) as exc:
            raise CaseError(f"{path.name}: cannot parse XML: {exc}") from None
        elem = root.find("execution/special/inout")
        if elem is None:
            return None
        d = parse_inout(elem, file=path.name, dim=dim, base_dir=path.parent)
        if d is None or not d.zones:
            return None
        params = {p.get("key"): p.get("value") for p in root.iterfind("execution/parameters/parameter")
                  if p.get("key") is not None and (p.get("active") or "true").lower() not in ("false", "0")}
        if any(isinstance(z.shape, ParticlesShape) for z in d.zones) and "mk_points" not in kw:
            kw["mk_points"], kw["mk_ranges"] = _mk_fluid_points(path, d)
        if "InOutReleaseShift" in params and "options" not in kw:
            kw["options"] = DeliverOptions(release_shift=_release_shift(params["InOutReleaseShift"], path.name))
        return cls(d, mode=mode_from_parameters(params, mode), **kw)

    def _refuse_unsupported(self) -> None:
        for z in self.definition.zones:
            for name in z.velocity.unsupported:
                raise ConfigError(z.where() + f"{name} is not supported yet ({NOT_SUPPORTED[name]})")
        if self.definition.freecentre is not None:
            log.info("<freecentre> only saves time in DualSPHysics; it is not needed here and ignored")

    # -- helpers on the simulation object ------------------------------------------------------------------------------
    @staticmethod
    def _state(sim):
        return sim.state

    @staticmethod
    def _config(sim):
        return sim.config

    @staticmethod
    def _device_time(sim) -> float:
        """Simulated time from the core's control block (one synchronisation)."""
        ctl = getattr(sim, "ctl_f", None)
        if ctl is None:
            return float(getattr(sim, "time", 0.0) or 0.0)
        return float(ctl.numpy()[CF_T])

    # -- setup ----------------------------------------------------------------------------------------------------------
    def setup(self, sim) -> None:
        """Build the zone geometry, create the initial buffer layers and impose their data at t0."""
        cfg = self._config(sim)
        st = self._state(sim)
        c = cfg.constants
        self.dim, self.dp, self.rho0, self.mass = c.dim, c.dp, c.rho0, c.massfluid
        self.h = c.h
        self.kernel_size = 2.0 * c.h
        self.coef_hydro = c.rho0 * abs(c.gravity[2]) / c.b
        self.inv_gamma = 1.0 / c.gamma
        self.smoothing = cfg.smoothing
        self.t = self._device_time(sim)
        self.time_out = float(cfg.time_out)
        self.next_out = (math.floor(self.t / self.time_out + 1e-9) + 1) * self.time_out
        if abs(c.gravity[0]) > 0 or abs(c.gravity[1]) > 0:
            log.warning("inout: only the z component of gravity is used for hydrostatic buffer density")
        zones = self.definition.zones
        self._prepare(cfg)
        if st.n:
            code0 = st.download("code")
            fl = (code0 & 0x3) == TYPE_FLUID
            self.fluid_block = int(np.min(code0[fl] >> 16)) if np.any(fl) else 0
        self._warn_setup(zones)
        # particle volume for the flow accounting: m / rho0
        vol = c.massfluid / c.rho0
        new_pos = []
        new_zone = []
        for z, g in zip(zones, self.geoms, strict=True):
            zs = z.zsurf.value_at(self.t)
            layer_zsurf = math.inf if (z.refilling == 0 or not z.zsurf.defined) else zs
            p = g.layer_positions(layer_zsurf)
            new_pos.append(p)
            new_zone.append(np.full(len(p), z.index + 1, dtype=np.uint32))
            self._check_inside_domain(sim, z, g, p)
        window = self.options.window
        for z, g in zip(zones, self.geoms, strict=True):
            target = None
            if z.velocity.flow is not None:
                target = flow_to_si(float(z.velocity.coefs[:, 0].max()), z.velocity.flow.units, self.dim)
            w = window
            if w <= 0:
                vref = max(abs(z.velocity.vmax), abs(z.velocity.vmin), 1e-6)
                if target is not None:
                    vref = max(target / max(g.n_active() * vol / self.dp, 1e-30), 1e-6)
                w = max(0.1, 20.0 * self.dp / vref)
            self.flows.append(ZoneFlow(z, vol, target, w))
        self._build_device_arrays(st)
        if self._restore is not None:
            self._apply_restore(st)
            self._ready = True
            log.info("inout: %d zone(s) restored at t=%.9g s, mode %s", len(zones), self.t, self.mode)
            return
        self._ignore_mk_particles(st)
        pos = np.concatenate(new_pos) if new_pos else np.zeros((0, 3))
        zid = np.concatenate(new_zone) if new_zone else np.zeros(0, np.uint32)
        self._exclude_close_fluid(st, pos)
        self._ensure_capacity(sim, st.n + len(pos))
        st = self._state(sim)
        idp = st.download("idp") if st.n else np.zeros(0, np.uint32)
        self.next_id = int(idp.max()) + 1 if len(idp) else 0
        m = len(pos)
        if m:
            code = make_code(np.full(m, TYPE_FLUID), self._buffer_block_per(zid), zid)
            start = st.n
            st.upload("pos", pos.astype(np.float64), start)
            vr = np.zeros((m, 4), np.float32)
            vr[:, 3] = self.rho0
            st.upload("velrho", vr, start)
            st.upload("code", code.astype(np.uint32), start)
            st.upload("idp", (self.next_id + np.arange(m)).astype(np.uint32), start)
            st.n += m
            self.next_id += m
            self._init_new_rows(st, start, m)
        self.n_initial_buffer = m
        self._update_coefs(self.t, st)
        self._refresh(sim)
        self._ready = True
        log.info("inout: %d zone(s), %d buffer particles, mode %s", len(zones), m, self.mode)

    def _warn_setup(self, zones) -> None:
        """Suspicious-but-valid settings (inout.md 4.4 item 5)."""
        for z, g in zip(zones, self.geoms, strict=True):
            if z.layers * self.dp < self.kernel_size + self.dp:
                log.warning("%szone width L dp = %.4g m is below 2h + dp = %.4g m: the first fluid layers do not see "
                            "a full buffer support (use L >= %d)", z.where(), z.layers * self.dp,
                            self.kernel_size + self.dp, math.ceil(self.kernel_size / self.dp) + 1)
            if z.velocity.flow is not None:
                area = _geometric_area(z, self.dim)
                point_area = g.n_active(z.zsurf.value_at(0.0)) * self.dp ** (self.dim - 1)
                if area and abs(point_area / area - 1.0) > 0.01:
                    log.warning("%sflow zone: the points represent %.4g m%s but the shape's area is %.4g (%+.1f %%); "
                                "the flow is converted with the points' area", z.where(), point_area,
                                "^2" if self.dim == 3 else "", area, 100 * (point_area / area - 1.0))

    def _ignore_mk_particles(self, st) -> None:
        """The GenCase particles of a ``<particles mkfluid>`` zone become its points: they leave the run (inactive)."""
        if not self.mk_ranges or st.n == 0:
            return
        idp = st.download("idp")
        code = st.download("code")
        hit = np.zeros(len(idp), bool)
        for begin, count in self.mk_ranges.values():
            hit |= (idp >= begin) & (idp < begin + count)
        if hit.any():
            code[hit] |= np.uint32(INACTIVE_BIT)
            st.upload("code", code)
            log.info("inout: %d mk fluid particles of <particles> zones became zone points (ignored)", int(hit.sum()))

    def _check_inside_domain(self, sim, z: InOutZoneDef, g: ZoneGeometry, p: np.ndarray) -> None:
        """Buffer layers must lie strictly inside the real domain (inout.md 1.3), which the core fixed already."""
        cells = getattr(sim, "cells", None)
        if cells is None or len(p) == 0:
            return
        lo = np.asarray(cells.dmin, float)
        hi = np.asarray(cells.dmax, float)
        axes = [0, 2] if self.dim == 2 else [0, 1, 2]
        bad = np.any((p[:, axes] <= lo[axes]) | (p[:, axes] >= hi[axes]), axis=1)
        if np.any(bad):
            raise CaseError(z.where() + f"{int(bad.sum())} buffer particles lie outside the simulation domain "
                            f"[{', '.join(f'{v:g}' for v in lo)}] - [{', '.join(f'{v:g}' for v in hi)}]; "
                            "extend the walls or <simulationdomain> around the zone")

    def _buffer_block_per(self, zid: np.ndarray) -> np.ndarray:
        blocks = np.array([self._zone_block(z) for z in self.definition.zones], dtype=np.uint32)
        return blocks[np.asarray(zid, int) - 1] if len(zid) else np.zeros(0, np.uint32)

    def _zone_block(self, z: InOutZoneDef) -> int:
        """mk block index given to the zone's particles: the first fluid block (DualSPHysics 'new fluid' code)."""
        return int(getattr(self, "fluid_block", 0))

    def _exclude_close_fluid(self, st, buffer_pos: np.ndarray) -> None:
        """Exclude ordinary fluid closer than 0.7 dp to a buffer particle (inout.md 2.2 step 5), with a warning."""
        if st.n == 0 or len(buffer_pos) == 0:
            return
        code = st.download("code")
        pos = st.download("pos")
        ftype = (code & 0x3) == TYPE_FLUID
        self.fluid_block = int(np.min(code[ftype] >> 16)) if np.any(ftype) else 0
        lim = 0.7 * self.dp
        close = np.zeros(len(pos), bool)
        bound_close = 0
        for g in self.geoms:
            lo = g.box_min - self.dp
            hi = g.box_max + self.dp
            near = np.nonzero(np.all((pos >= lo) & (pos <= hi), axis=1))[0]
            if len(near) == 0:
                continue
            inside = np.all((buffer_pos >= lo) & (buffer_pos <= hi), axis=1)
            bp = buffer_pos[inside]
            for s in range(0, len(near), 2048):
                idx = near[s:s + 2048]
                d2 = ((pos[idx, None, :] - bp[None, :, :]) ** 2).sum(axis=2)
                hit = (d2 < lim * lim).any(axis=1)
                f = ftype[idx]
                close[idx[hit & f]] = True
                bound_close += int(np.count_nonzero(hit & ~f))
        if bound_close:
            raise CaseError(f"inout: {bound_close} boundary particles lie closer than 0.7 dp to buffer particles; "
                            "move the zone away from the walls")
        k = int(np.count_nonzero(close))
        if k:
            log.warning("inout: %d fluid particles closer than 0.7 dp to buffer particles are excluded", k)
            code = code.copy()
            code[close] = (code[close] & ~np.uint32(0xC)) | np.uint32(1 << 2)
            st.upload("code", code)

    def _build_device_arrays(self, st) -> None:
        dev = st.device
        #: the per-step launches, recorded once (solver.launch.LaunchCache: ~40 us of Python saved per launch)
        self.launches = LaunchCache(dev)
        #: the imposed-speed rows last copied to ``za.coef`` (host)
        self._coef_rows: np.ndarray | None = None
        zones = self.definition.zones
        nz = len(zones)
        opt = np.zeros((nz, K.N_OPT), np.int32)
        self.vel_kind = []
        self.rho_kind = []
        for z in zones:
            i = z.index
            treat = z.inputtreatment
            rho_mode = z.rhop.mode
            if self.mode == "deliver":
                if z.behaviour == "inlet":
                    treat = K.TREAT_CONVERT
                if rho_mode == 0:
                    rho_mode = 2
            vk = {2: VEL_EXTRAPOLATED, 3: VEL_GRID}.get(z.velocity.mode,
                                                         VEL_JET if z.velocity.profile == "jetcircle" else VEL_POLY)
            rk = {0: RHO_CONSTANT, 1: RHO_HYDROSTATIC, 2: RHO_EXTRAPOLATED}[rho_mode]
            self.vel_kind.append(vk)
            self.rho_kind.append(rk)
            opt[i, K.OPT_REFILLING] = z.refilling
            opt[i, K.OPT_TREATMENT] = treat
            opt[i, K.OPT_REMOVE] = int(z.zsurf.remove)
            opt[i, K.OPT_INPUT_CHECK] = int(treat != K.TREAT_FREE or z.zsurf.remove)
            opt[i, K.OPT_VEL_KIND] = vk
            opt[i, K.OPT_RHO_KIND] = rk
            opt[i, K.OPT_CLAMP] = 0 if (self.mode == "deliver" and self.options.suction) else 1
            opt[i, K.OPT_EXTRA_ON_CONVERT] = int(self.mode == "deliver")
            opt[i, K.OPT_ZERO_ABOVE] = int(z.refilling == 0 and z.zsurf.defined)
            opt[i, K.OPT_BOXLIMIT] = int(self.definition.useboxlimit)
            opt[i, K.OPT_NEW_BLOCK] = self._zone_block(z)
            opt[i, K.OPT_BUFFER_BLOCK] = self._zone_block(z)
            opt[i, K.OPT_PROJECT] = int(vk in (VEL_JET, VEL_GRID))
        self.iopt_host = opt
        za = K.ZoneArgs()
        za.nzones = nz
        za.plane = wp.array([wp.vec3d(*g.plane_point) for g in self.geoms], dtype=wp.vec3d, device=dev)
        za.normal = wp.array([wp.vec3d(*g.direction) for g in self.geoms], dtype=wp.vec3d, device=dev)
        za.width = wp.array(np.array([g.width for g in self.geoms], np.float64), dtype=wp.float64, device=dev)
        za.bmin = wp.array([wp.vec3d(*g.box_min) for g in self.geoms], dtype=wp.vec3d, device=dev)
        za.bmax = wp.array([wp.vec3d(*g.box_max) for g in self.geoms], dtype=wp.vec3d, device=dev)
        za.iopt = wp.array(opt, dtype=wp.int32, device=dev)
        za.coef = wp.zeros(nz, dtype=wp.vec4, device=dev)
        za.center = wp.array([wp.vec3d(*g.points.mean(axis=0)) for g in self.geoms], dtype=wp.vec3d, device=dev)
        jets = []
        for z in zones:
            if z.velocity.jet is not None:
                r_zone = float(getattr(z.shape, "radius", 1.0))
                jets.append(wp.vec4(z.velocity.jet[1], z.velocity.jet[2] / r_zone, self.dp, 0.0))
            else:
                jets.append(wp.vec4(0.0, 0.0, self.dp, 0.0))
        za.jet = wp.array(jets, dtype=wp.vec4, device=dev)
        meta, dims, off = [], [], 0
        for z in zones:
            gdat = z.velocity.grid
            if gdat is None:
                meta.append(wp.vec4(0.0, 0.0, 1.0, 1.0))
                dims.append(wp.vec3i(0, 1, 1))
                continue
            nxg, nzg = gdat.velx.shape[1:]
            meta.append(wp.vec4(gdat.x0, gdat.z0, gdat.dpx, gdat.dpz))
            dims.append(wp.vec3i(off, nxg, nzg))
            off += nxg * nzg
        za.grid_meta = wp.array(meta, dtype=wp.vec4, device=dev)
        za.grid_dims = wp.array(dims, dtype=wp.vec3i, device=dev)
        self.grid_size = off
        za.grid_vals = wp.zeros(max(off, 1), dtype=wp.float32, device=dev)
        za.zs_cols = wp.zeros(1, dtype=wp.float32, device=dev)
        za.zs_meta = wp.zeros(nz, dtype=wp.vec4, device=dev)
        za.zs_tan = wp.array([wp.vec3d(1.0, 0.0, 0.0)] * nz, dtype=wp.vec3d, device=dev)
        # the per-step counters and the two new-particle counts share one buffer: one memset and one read per step
        self._count_buf = wp.zeros(nz * K.N_COUNT + 2, dtype=wp.int32, device=dev)
        za.counters = self._count_buf[:nz * K.N_COUNT].reshape((nz, K.N_COUNT))
        za.newcount = self._count_buf[nz * K.N_COUNT:]
        self.za = za
        # ghost regions: the zone box mirrored across the plane, widened by 2h (for the extrapolation gather)
        gmin, gmax = [], []
        for g in self.geoms:
            corners = np.array([[x, y, zz] for x in (g.box_min[0], g.box_max[0]) for y in (g.box_min[1], g.box_max[1])
                                for zz in (g.box_min[2], g.box_max[2])])
            d = (corners - g.plane_point) @ g.direction
            mirrored = corners - 2.0 * np.outer(d, g.direction)
            allc = np.vstack([corners, mirrored])
            lo = allc.min(axis=0) - self.kernel_size
            hi = allc.max(axis=0) + self.kernel_size
            if self.dim == 2:
                lo[1], hi[1] = -1e30, 1e30
            gmin.append(wp.vec3d(*lo))
            gmax.append(wp.vec3d(*hi))
        self.gmin = wp.array(gmin, dtype=wp.vec3d, device=dev)
        self.gmax = wp.array(gmax, dtype=wp.vec3d, device=dev)
        self.needs_extrap = any(k == RHO_EXTRAPOLATED for k in self.rho_kind) or any(
            k == VEL_EXTRAPOLATED for k in self.vel_kind)
        self._build_gauges(dev)
        self._build_advanced(dev)
        if self.needs_extrap or self.gauge_points is not None:
            self.kparams = self.smoothing.Params()
            self.smoothing.fill(self.kparams, self.h, self.dim)
            self.extrap = extrapolate_kernel(self.smoothing, self.dim)
            self.gauge = gauge_kernel(self.smoothing)
            dims = (64, 1, 64) if self.dim == 2 else (32, 32, 32)
            self.grid = wp.HashGrid(*dims, device=dev)
            self.near_cap = 1024
            self.near_pos = wp.zeros(self.near_cap, dtype=wp.vec3, device=dev)
            self.near_vr = wp.zeros(self.near_cap, dtype=wp.vec4, device=dev)
            self.near_count = wp.zeros(1, dtype=wp.int32, device=dev)

    # -- capacity -------------------------------------------------------------------------------------------------------
    def _ensure_capacity(self, sim, needed: int) -> None:
        """Grow the state arrays (memoryresize: needed + size N0) when ``needed`` exceeds the capacity."""
        st = self._state(sim)
        if needed <= st.capacity:
            return
        if self.definition.memoryresize_size == 0 and self._ready:
            raise SimulationError(f"inout: {needed} particles exceed the capacity {st.capacity} and "
                                  "<memoryresize size=\"0\"> forbids resizing")
        new_cap = needed + int(self.definition.memoryresize_size * self.n0)
        grow = getattr(sim, "grow_capacity", None)
        if grow is None:
            raise SimulationError(f"inout: {needed} particles exceed the state capacity {st.capacity} and the "
                                  "simulation offers no grow_capacity(); allocate more capacity")
        grow(new_cap)

    # -- per step -------------------------------------------------------------------------------------------------------
    def _update_coefs(self, t: float, st) -> None:
        """Imposed speed coefficients and zsurf at time t for every zone (host, a few numbers per zone)."""
        rows = np.zeros((len(self.flows), 4), np.float32)
        for f, g in zip(self.flows, self.geoms, strict=True):
            z = f.zone
            zs = z.zsurf.value_at(t)
            if z.zsurf.mode == 2 and getattr(self, "zsurf_measured", None) and self.zsurf_measured[z.index] is not None:
                zs = self.zsurf_measured[z.index]
            f.zsurf = zs
            c = z.velocity.coefs_at(t)
            if z.velocity.flow is not None:
                c = self._flow_coefs(z, g, c, zs)
            if z.behaviour == "inlet" and z.velocity.mode in (0, 1) and z.velocity.profile != "jetcircle":
                # nominal lattice release: sum over the fed points of v(z_k) A_p, A_p = V_p / dp
                pz = g.points[:, 2][g.points[:, 2] <= zs]
                vk = np.maximum(c[0] + c[1] * pz + c[2] * pz * pz, 0.0)
                f.target = float(vk.sum() * f.volume / self.dp)
            if self.mode == "deliver":
                c = c * (1.0 + f.eps)
            rows[z.index, :3] = c
            rows[z.index, 3] = zs if math.isfinite(zs) else ZSURF_UNDEFINED
        if self._coef_rows is None or not np.array_equal(rows, self._coef_rows):  # a copy to the device only on change
            self.za.coef.assign(rows)
            self._coef_rows = rows
        if self.grid_size:
            vals = np.concatenate([z.velocity.grid.at(t).ravel() for z in self.definition.zones
                                   if z.velocity.grid is not None]).astype(np.float32)
            self.za.grid_vals.assign(vals)

    def _flow_coefs(self, z: InOutZoneDef, g: ZoneGeometry, c: np.ndarray, zs: float) -> np.ndarray:
        """Flow -> uniform speed: v = Q / (N_act A_p) (inout.md 1.4 and 2.8)."""
        q = flow_to_si(float(c[0]), z.velocity.flow.units, self.dim)
        nact = g.n_active(zs)
        if nact == 0:
            return np.zeros(3)
        if self.mode == "compat":
            area = self.dp ** (self.dim - 1) * z.velocity.flow.ratio
        else:
            area = (self.mass / self.rho0) / self.dp  # the area one column releases per unit advance
        return np.array([q / (nact * area), 0.0, 0.0])

    def before_step(self, sim, dt: float) -> None:
        """Nothing before the step: buffer data were imposed at the end of the previous one (one-step lag)."""

    def after_step(self, sim, dt) -> None:
        """Move the buffer, classify/refill, update counters, impose buffer data at t + dt, log at TimeOut.

        ``dt`` may be the core's device dt array; the step length is taken from the advance of the device time
        instead, so that the no-op launches the core makes after an output time in a batch are skipped. The state
        arrives unsorted (the core leaves its closing sort to this hook, ``resorts_after_step``; no kernel here
        depends on the particle order); at the end it is sorted (``sim.sort()``) so that new, released and deleted
        particles and the refreshed buffer pressure are in the cell lists of the next interaction.
        """
        t_new = self._device_time(sim)
        if t_new <= self.t:
            return
        dt = t_new - self.t
        st = self._state(sim)
        n = st.n
        self.launches.launch(K.move_buffer, max(n, 1), [st.pos, st.velrho, st.code, n, float(dt), self.za])
        nbuf = self._buffer_count_estimate()
        self._ensure_capacity(sim, n + nbuf)
        st = self._state(sim)
        self._update_coefs(t_new, st)
        self._count_buf.zero_()
        self.launches.launch(K.classify, max(n, 1), [st.pos, st.code, n, self.za, st.flag, st.flag_code])
        self._advanced_refill(st, n)
        both = self._count_buf.numpy()
        counts = both[:-2].reshape(-1, K.N_COUNT)
        refills, advanced = int(both[-2]), int(both[-1])
        new = refills + advanced
        if n + new > st.capacity:
            raise SimulationError(f"inout: {n + new - st.capacity} new buffer particles did not fit "
                                  f"the capacity {st.capacity}; raise <memoryresize size0>")
        if refills:
            exclusive_slots(st.flag, st.slot, n)
            self.launches.launch(K.append_refills, n, [st.pos, st.velrho, st.code, st.idp, n, self.next_id,
                                                       self.rho0, self.za, st.flag, st.slot, st.flag_code])
        if advanced:
            self._append_advanced(st, n + refills, self.next_id + refills)
        if new:
            self._init_new_rows(st, n, new)
            st.n = n + new
            self.next_id += new
        self.t = t_new
        self.nstep += 1
        for f in self.flows:
            f.add(self.t, counts[f.zone.index].astype(np.int64))
            if self.mode == "deliver" and self.options.feedback:
                start = self.options.start if self.options.start >= 0 else f.window
                f.control(self.t, dt, self.options, start)
        self._refresh(sim)
        if hasattr(sim, "sort"):
            sim.sort()
        if self.t >= self.next_out - 1e-9 * self.time_out:
            self.record(self.t)
            while self.next_out <= self.t + 1e-9 * self.time_out:
                self.next_out += self.time_out

    def _buffer_count_estimate(self) -> int:
        """Upper bound of the creations in one step: the current buffer count (tracked on the host)."""
        created = sum(int(f.totals[K.C_CREATED] + f.totals[K.C_CONVERTED]) for f in self.flows)
        gone = sum(int(f.totals[K.C_RELEASED] + f.totals[K.C_REMOVED_BACK] + f.totals[K.C_REMOVED_ZSURF])
                   for f in self.flows)
        adv = self.adv_points.shape[0] if getattr(self, "adv_points", None) is not None else 0
        return max(self.n_initial_buffer + created - gone, 0) + adv + 16

    def _init_new_rows(self, st, start: int, m: int) -> None:
        """Fill the integrator's history rows of appended particles (Verlet n-1, Symplectic n) and zero the rest."""
        if st.has("velrho_m1"):
            wp.copy(st.velrho_m1, st.velrho, dest_offset=start, src_offset=start, count=m)
        if st.has("pos_pre"):
            wp.copy(st.pos_pre, st.pos, dest_offset=start, src_offset=start, count=m)
        if st.has("velrho_pre"):
            wp.copy(st.velrho_pre, st.velrho, dest_offset=start, src_offset=start, count=m)
        for name in ("tau",):
            if st.has(name):
                getattr(st, name)[start:start + m].zero_()

    def _refresh(self, sim) -> None:
        """Impose buffer velocity and density (analytic kinds, then ghost-node extrapolation)."""
        st = self._state(sim)
        n = st.n
        self.launches.launch(K.refresh_buffer, max(n, 1),
                             [st.pos, st.velrho, st.code, n, self.rho0, self.coef_hydro, self.inv_gamma, self.za])
        if self.needs_extrap or self.gauge_points is not None:
            self._extrapolate(st)
        if st.has("velrho_m1"):
            # Verlet keeps (u, rho) of buffer particles in its n-1 copy too (inout.md 2.3 step 7.5)
            self.launches.launch(K.copy_buffer_velrho, max(n, 1), [st.code, st.velrho, st.velrho_m1, n])

    def _extrapolate(self, st) -> None:
        dev = st.device
        n = st.n
        self.near_count.zero_()
        self.launches.launch(flag_near, max(n, 1), [st.pos, st.code, n, self.gmin, self.gmax, len(self.geoms),
                                                    st.flag, self.near_count])
        cnt = int(self.near_count.numpy()[0])
        if cnt > self.near_cap:
            self.near_cap = int(cnt * 1.5) + 64
            self.near_pos = wp.zeros(self.near_cap, dtype=wp.vec3, device=dev)
            self.near_vr = wp.zeros(self.near_cap, dtype=wp.vec4, device=dev)
        if cnt == 0:
            return
        exclusive_slots(st.flag, st.slot, n)
        self.launches.launch(gather_near, n, [st.pos, st.velrho, n, st.flag, st.slot, self.near_pos, self.near_vr])
        self.grid.build(self.near_pos[:cnt], self.kernel_size)
        if self.gauge_points is not None:
            self._measure_zsurf()
        if not self.needs_extrap:
            return
        self.launches.launch(self.extrap, max(n, 1),
                             [st.pos, st.velrho, st.code, n, self.za, self.grid.id, self.near_pos, self.near_vr,
                              self.kparams, float(self.kernel_size), float(self.mass),
                              float(self.definition.determlimit)])

    # -- advanced refilling (inout.md 2.3 step 4) ---------------------------------------------------------------------
    def _build_advanced(self, dev) -> None:
        """Plane points Q_k = P_k + dp/2 n of the refilling-2 zones and the compact buffer list."""
        q, qz = [], []
        for z, g in zip(self.definition.zones, self.geoms, strict=True):
            if z.refilling == 2:
                q.append(g.points + 0.5 * self.dp * g.direction)
                qz.append(np.full(len(g.points), z.index, np.int32))
        self.adv_points = None
        if not q:
            return
        self.adv_points = wp.array(np.concatenate(q), dtype=wp.vec3d, device=dev)
        self.adv_zone = wp.array(np.concatenate(qz), dtype=wp.int32, device=dev)
        self.adv_cap = 4 * sum(len(g.points) * z.layers for z, g in zip(self.definition.zones, self.geoms, strict=True)
                               if z.refilling == 2) + 64
        self.adv_buf_pos = wp.zeros(self.adv_cap, dtype=wp.vec3d, device=dev)
        self.adv_buf_zone = wp.zeros(self.adv_cap, dtype=wp.int32, device=dev)
        self.adv_count = wp.zeros(1, dtype=wp.int32, device=dev)
        nq = self.adv_points.shape[0]
        self.adv_due = wp.zeros(nq, dtype=wp.int32, device=dev)
        self.adv_slot = wp.zeros(nq, dtype=wp.int32, device=dev)
        self.adv_due_pos = wp.zeros(nq, dtype=wp.vec3d, device=dev)

    def _advanced_refill(self, st, n: int) -> None:
        """One advanced-refilling call (every ``refillingrate`` steps; 0 = every step): marks the plane points due
        for a particle (``zones.newcount[1]`` counts them; :meth:`_append_advanced` creates them). The buffer list
        it reads is in atomic order, which does not matter: only its maximum depth per point is used."""
        rate = self.definition.refillingrate
        if self.adv_points is None or (rate > 0 and self.nstep % rate != 0):
            return
        dev = st.device
        while True:
            self.adv_count.zero_()
            self.launches.launch(K.gather_advanced, max(n, 1), [st.pos, st.code, n, self.za, self.adv_buf_pos,
                                                                self.adv_buf_zone, self.adv_count])
            nbuf = int(self.adv_count.numpy()[0])
            if nbuf <= self.adv_cap:
                break
            self.adv_cap = int(nbuf * 1.5) + 64
            self.adv_buf_pos = wp.zeros(self.adv_cap, dtype=wp.vec3d, device=dev)
            self.adv_buf_zone = wp.zeros(self.adv_cap, dtype=wp.int32, device=dev)
        self.launches.launch(K.advanced_refill, self.adv_points.shape[0],
                             [self.adv_points, self.adv_zone, self.adv_buf_pos, self.adv_buf_zone, nbuf,
                              float(self.dp), self.za, self.adv_due, self.adv_due_pos])

    def _append_advanced(self, st, first: int, first_id: int) -> None:
        """Create the particles :meth:`_advanced_refill` marked, in plane-point order, from row ``first`` with ids
        from ``first_id`` (after the step's conveyor refills)."""
        nq = self.adv_points.shape[0]
        exclusive_slots(self.adv_due, self.adv_slot, nq)
        fluid_code = int(make_code(np.array([TYPE_FLUID]))[0])
        self.launches.launch(K.append_advanced, nq, [self.adv_zone, nq, self.adv_due, self.adv_slot, self.adv_due_pos,
                                                     st.pos, st.velrho, st.code, st.idp, first, first_id, self.rho0,
                                                     fluid_code, self.za])

    # -- calculated zsurf (inout.md 2.7) --------------------------------------------------------------------------------
    def _build_gauges(self, dev) -> None:
        """Gauge columns 2h downstream of each calculated-zsurf zone, from zsurfmin to the top of its points."""
        pts, self.gauge_slices = [], []
        nzn = len(self.geoms)
        zs_meta = np.zeros((nzn, 4))
        zs_tan = np.tile([1.0, 0.0, 0.0], (nzn, 1))
        zs_init: list[float] = []
        zs_off = 0
        for z, g in zip(self.definition.zones, self.geoms, strict=True):
            if z.zsurf.mode != 2:
                self.gauge_slices.append(None)
                continue
            if abs(g.direction[2]) > 1e-6:
                raise ConfigError(z.where() + "calculated zsurf (<imposezsurf mode=\"2\">) needs a horizontal "
                                  "direction")
            zmin_pts = float(g.points[:, 2].min())
            zmax = float(g.points[:, 2].max())
            zlo = max(z.zsurf.zsurfmin if z.zsurf.zsurfmin is not None else zmin_pts, zmin_pts)
            levels = np.arange(zlo, zmax + 0.5 * self.dp, self.dp)
            # columns: one in 2-D; in 3-D one per dp along the zone's horizontal in-plane direction
            if self.dim == 2:
                cols = [g.plane_point + self.kernel_size * g.direction]
            else:
                t = np.cross(g.direction, [0.0, 0.0, 1.0])
                t /= np.linalg.norm(t)
                s = (g.points - g.plane_point) @ t
                offs = np.arange(s.min(), s.max() + 0.5 * self.dp, self.dp)
                cols = [g.plane_point + self.kernel_size * g.direction + o * t for o in offs]
            start = sum(len(p) for p in pts)
            block = np.array([[c[0], c[1], lv] for c in cols for lv in levels])
            pts.append(block)
            self.gauge_slices.append((start, len(cols), len(levels), levels))
            if self.dim == 3 and len(cols) > 1:
                zs_meta[z.index] = (float(offs[0]), self.dp, float(zs_off), float(len(cols)))
                zs_tan[z.index] = t
                zs_init.extend([z.zsurf.value_at(0.0)] * len(cols))
                zs_off += len(cols)
        if not pts:
            self.gauge_points = None
            return
        allp = np.concatenate(pts).astype(np.float32)
        self.gauge_points = wp.array(allp, dtype=wp.vec3, device=dev)
        self.zs_cols_host = np.array(zs_init or [0.0], np.float32)
        self.za.zs_cols = wp.array(self.zs_cols_host, dtype=wp.float32, device=dev)
        self.za.zs_meta = wp.array([wp.vec4(*r) for r in zs_meta], dtype=wp.vec4, device=dev)
        self.za.zs_tan = wp.array([wp.vec3d(*r) for r in zs_tan], dtype=wp.vec3d, device=dev)
        self.zs_offsets = {i: (int(m[2]), int(m[3])) for i, m in enumerate(zs_meta) if m[3] > 1}
        self.gauge_out = wp.zeros(len(allp), dtype=wp.float32, device=dev)
        self.zsurf_measured = [None] * len(self.geoms)

    def _measure_zsurf(self) -> None:
        """Level where the interpolated fluid fraction sum V W first drops below 0.4 (2-D) / 0.5 (3-D) going up
        each column after having been above it (linear interpolation); wet column -> top, dry -> zsurfmin. In 3-D
        each particle uses the level of the nearest column (non-uniform zsurf, as DualSPHysics); the mean over the
        columns is the zone's reported zsurf (and its uniform value in 2-D)."""
        self.launches.launch(self.gauge, self.gauge_points.shape[0],
                             [self.gauge_points, self.grid.id, self.near_pos, self.near_vr, self.kparams,
                              float(self.kernel_size), float(self.mass), self.gauge_out])
        vals = self.gauge_out.numpy()
        thr = 0.4 if self.dim == 2 else 0.5
        for k, sl in enumerate(self.gauge_slices):
            if sl is None:
                continue
            start, ncol, nlev, levels = sl
            col = vals[start:start + ncol * nlev].reshape(ncol, nlev)
            res = []
            for c in col:
                above = c >= thr
                if above.all():
                    res.append(levels[-1])
                    continue
                if not above.any():
                    res.append(levels[0])
                    continue
                first = int(np.argmax(above))
                drop = first + int(np.argmax(~above[first:]))
                if drop == first:  # never dropped after being above
                    res.append(levels[-1])
                    continue
                a, b = c[drop - 1], c[drop]
                f = (a - thr) / (a - b) if a != b else 0.0
                res.append(levels[drop - 1] + f * (levels[drop] - levels[drop - 1]))
            self.zsurf_measured[k] = float(np.mean(res))
            if k in self.zs_offsets:
                o, nc = self.zs_offsets[k]
                self.zs_cols_host[o:o + nc] = res
        if self.zs_offsets:
            self.za.zs_cols.assign(self.zs_cols_host)

    # -- restart ------------------------------------------------------------------------------------------------------
    RESTART_VERSION = 1

    @staticmethod
    def restart_file(dirdata: Path, cpart: int) -> Path:
        """The zones' state beside ``Part_<cpart>.bi4``."""
        return Path(dirdata) / f"InOut_Rst_{cpart:04d}.json"

    def save_restart(self, path: Path) -> None:
        """Write the host state and the run-time device coefficients of the zones (atomically) for a restart.

        Together with the PART's particle codes (``RstCode``) this is everything the zones carry from one step to the
        next: counters and the flow-correction history of each zone, the next particle id, the imposed speed and
        zsurf coefficients as the last step left them, the measured zsurf columns and the accounting rows so far.
        """
        import json

        za = self.za
        state = {
            "version": self.RESTART_VERSION, "mode": self.mode, "t": self.t, "nstep": self.nstep,
            "next_id": self.next_id, "next_out": self.next_out, "n_initial_buffer": self.n_initial_buffer,
            "vtk_count": getattr(self, "_vtk_count", -1), "rows": self.rows,
            "coef": za.coef.numpy().tolist(), "grid_vals": za.grid_vals.numpy().tolist(),
            "zsurf_measured": list(getattr(self, "zsurf_measured", None) or []),
            "zs_cols": za.zs_cols.numpy().tolist(),
            "flows": [{"totals": f.totals.tolist(), "hist_t": f.hist_t, "hist_deficit": f.hist_deficit,
                       "eps": f.eps, "last_out_t": f.last_out_t, "last_out_net": f.last_out_net, "zsurf": f.zsurf,
                       "target": f.target} for f in self.flows],
        }
        with atomic_write(Path(path), mode="w") as fh:
            json.dump(state, fh)

    def load_restart(self, path: Path, time: float) -> None:
        """Read :meth:`save_restart`'s file for a restart at ``time`` (applied in :meth:`setup`).

        Raises:
            ReadError: the file is missing or unreadable; CaseError: it belongs to another case or time.
        """
        import json

        from formats.errors import ReadError

        path = Path(path)
        try:
            state = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ReadError(f"{path}: not found; a restart with inout zones needs the zones' state written beside "
                            "the PART (runs of this version write it with every PART that has restart extras)") from None
        except (OSError, ValueError) as exc:
            raise ReadError(f"{path}: cannot read the inout restart state: {exc}") from None
        if state.get("version") != self.RESTART_VERSION:
            raise CaseError(f"{path}: inout restart state version {state.get('version')!r}; expected "
                            f"{self.RESTART_VERSION}")
        if len(state.get("flows", [])) != len(self.definition.zones):
            raise CaseError(f"{path}: {len(state.get('flows', []))} zones saved, the case has "
                            f"{len(self.definition.zones)}")
        if abs(float(state["t"]) - float(time)) > 1e-9 * max(1.0, abs(time)):
            raise CaseError(f"{path}: saved at t={state['t']!r} s, the PART is at t={time!r} s")
        if state.get("mode") != self.mode:
            log.warning("inout restart: the run was in %s mode, it continues in %s mode", state.get("mode"), self.mode)
        self._restore = state

    def _apply_restore(self, st) -> None:
        r = self._restore
        self.t, self.nstep = float(r["t"]), int(r["nstep"])
        self.next_id, self.next_out = int(r["next_id"]), float(r["next_out"])
        self.n_initial_buffer = int(r["n_initial_buffer"])
        self._vtk_count = int(r["vtk_count"])
        self.rows = [dict(row) for row in r["rows"]]
        for f, fr in zip(self.flows, r["flows"], strict=True):
            f.totals = np.asarray(fr["totals"], dtype=np.int64)
            f.hist_t, f.hist_deficit = [float(v) for v in fr["hist_t"]], [int(v) for v in fr["hist_deficit"]]
            f.eps, f.last_out_t, f.last_out_net = float(fr["eps"]), float(fr["last_out_t"]), int(fr["last_out_net"])
            f.zsurf = float(fr["zsurf"])
            f.target = None if fr["target"] is None else float(fr["target"])
        self.za.coef.assign(np.asarray(r["coef"], np.float32).reshape(-1, 4))
        self._coef_rows = None
        self.za.grid_vals.assign(np.asarray(r["grid_vals"], np.float32))
        if r["zsurf_measured"] and getattr(self, "zsurf_measured", None) is not None:
            self.zsurf_measured = [None if v is None else float(v) for v in r["zsurf_measured"]]
        cols = np.asarray(r["zs_cols"], np.float32)
        if getattr(self, "zs_cols_host", None) is not None and len(cols) == len(self.zs_cols_host):
            self.zs_cols_host = cols.copy()
            self.za.zs_cols.assign(cols)
        self._restore = None

    def finish(self, sim=None) -> None:
        """Record a last accounting row at the current time when the run did not end on an output time."""
        last = self.rows[-1]["time"] if self.rows else None
        if self.t > 0 and (last is None or self.t > last + 1e-12):
            self.record(self.t)

    # -- accounting -----------------------------------------------------------------------------------------------------
    def record(self, t: float) -> list[dict]:
        """Append one accounting row per zone at time t (CSV + log) and return them."""
        out = []
        for f in self.flows:
            tot = f.totals
            net = f.net
            dt_out = t - f.last_out_t
            flow = (net - f.last_out_net) * f.volume / dt_out if dt_out > 0 else 0.0
            mean = net * f.volume / t if t > 0 else 0.0
            row = {
                "time": t, "zone": f.zone.index, "behaviour": f.zone.behaviour,
                "created": int(tot[K.C_CREATED]), "released": int(tot[K.C_RELEASED]),
                "returned_converted": int(tot[K.C_CONVERTED]), "returned_removed": int(tot[K.C_REMOVED_FLUID]),
                "removed_back": int(tot[K.C_REMOVED_BACK]), "removed_zsurf": int(tot[K.C_REMOVED_ZSURF]),
                "net_particles": net, "net_volume_m3": net * f.volume, "flow_m3s": flow,
                "flow_ls": m3s_to_lps(flow) if self.dim == 3 else flow * 100.0,
                "mean_flow_m3s": mean, "mean_flow_ls": m3s_to_lps(mean) if self.dim == 3 else mean * 100.0,
                "zsurf": f.zsurf, "speed_factor": 1.0 + f.eps, "target_flow_m3s": f.target,
            }
            f.last_out_t, f.last_out_net = t, net
            out.append(row)
            log.info("inout zone %d (%s) t=%.4f: created %d released %d returned %d removed %d net %d "
                     "flow %.6g m3/s (%.4g l/s) factor %.4f", f.zone.index, f.zone.behaviour, t, row["created"],
                     row["released"], row["returned_converted"], row["returned_removed"] + row["removed_back"],
                     net, flow, row["flow_ls"], 1.0 + f.eps)
        self.rows.extend(out)
        if self.dirout is not None:
            self.write_csv(self.dirout / CSV_NAME)
            self._save_zsurf_vtk()
        return out

    def _save_zsurf_vtk(self) -> None:
        """``InOut_Zsurf_XXXX.vtk`` at each output for zones with ``<savevtk value="true">``: the zone points lifted
        to zsurf (one point per first-layer point), with the zone index."""
        zs = [(z, g, f) for z, g, f in zip(self.definition.zones, self.geoms, self.flows, strict=True)
              if z.zsurf.savevtk]
        if not zs:
            return
        from formats.vtk import write_points

        pts, ids = [], []
        for z, g, f in zs:
            p = g.points.copy()
            if math.isfinite(f.zsurf):
                p[:, 2] = f.zsurf
            pts.append(p)
            ids.append(np.full(len(p), z.index, np.int32))
        self._vtk_count = getattr(self, "_vtk_count", -1) + 1
        write_points(self.dirout / f"InOut_Zsurf_{self._vtk_count:04d}.vtk", np.concatenate(pts),
                     {"Zone": np.concatenate(ids)})

    def write_csv(self, path: Path) -> None:
        """Write every accounting row so far (atomically: the file is always complete)."""
        keys = CSV_HEADER.split(";")
        with atomic_write(path, mode="w") as fh:
            fh.write(CSV_HEADER + "\n")
            for r in self.rows:
                vals = []
                for k in keys:
                    v = r[k]
                    vals.append("" if v is None else (f"{v:.9g}" if isinstance(v, float) else str(v)))
                fh.write(";".join(vals) + "\n")


def _release_shift(value: str, file: str) -> float:
    """``<parameter key="InOutReleaseShift" value="...">``: the release-shifting depth in dp (>= 0)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = -1.0
    if not v >= 0.0 or not math.isfinite(v):
        raise ConfigError(f'{file}: <parameter key="InOutReleaseShift" value="{value}">: expected a depth in dp >= 0 '
                          "(0 switches the release shifting of deliver-mode inlets off)")
    return v


def mode_from_parameters(parameters, override: str | None = None) -> str:
    """The inout mode from Case.xml ``<parameter key="InOutMode">`` (text) and a CLI override (wins).

    Args:
        parameters: mapping key -> text of the Case.xml parameters (keys compared case-insensitively), or None.
        override: ``-inoutmode:`` value, if given.

    Raises:
        ConfigError: a value other than ``deliver`` / ``compat``.
    """
    value = override
    if value is None and parameters is not None:
        for k, v in dict(parameters).items():
            if str(k).lower() == "inoutmode":
                value = str(v)
    if value is None:
        return "deliver"
    key = value.strip().lower()
    if key not in MODES:
        raise ConfigError(f'InOutMode "{value}" is not supported; expected one of {", ".join(MODES)}')
    return key


def _mk_fluid_points(xml_path: Path, d: InOutDef) -> tuple[dict[int, np.ndarray], dict[int, tuple[int, int]]]:
    """Positions and id ranges of the mk fluid blocks used by ``<particles mkfluid>`` zones (Case.xml + Case.bi4)."""
    from formats.casexml import read_case_xml
    from formats.partdata import read_case_bi4

    case = read_case_xml(xml_path)
    _, part = read_case_bi4(xml_path.with_suffix(".bi4"))
    idp = np.asarray(part.idp)
    pts, ranges = {}, {}
    for z in d.zones:
        if not isinstance(z.shape, ParticlesShape):
            continue
        mk = z.shape.mkfluid
        blk = next((b for b in case.particles.blocks if b.kind == "fluid" and b.mktype == mk), None)
        if blk is None:
            raise CaseError(z.where() + f"mkfluid={mk} is not a fluid block of {xml_path.name}")
        sel = (idp >= blk.begin) & (idp < blk.begin + blk.count)
        pts[mk] = np.asarray(part.pos, float)[sel]
        ranges[mk] = (blk.begin, blk.count)
    return pts, ranges


def _geometric_area(z: InOutZoneDef, dim: int) -> float | None:
    """Area (3-D) or length (2-D) of the zone shape, for the flow-area warning; None when not defined."""
    from formats.inoutxml import BoxShape, CircleShape, LineShape

    sh = z.shape
    if isinstance(sh, CircleShape):
        return math.pi * sh.radius**2
    if isinstance(sh, BoxShape):
        nz = [abs(v) for v in sh.size if v != 0]
        return float(np.prod(nz)) if len(nz) == 2 else None
    if isinstance(sh, LineShape):
        return math.hypot(sh.point2[0] - sh.point[0], sh.point2[1] - sh.point[1])
    return None
