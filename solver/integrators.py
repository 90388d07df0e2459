"""Time integrators (sph-core.md 6.1, 6.2): update kernels and the per-step pass schedule of Verlet and Symplectic.

Updates are evaluated in double (``double(old) + dt*double(rate)``) and rounded to float for velocity and density;
positions stay double. Boundary particles: density with the DBC clamp rho >= rho0 in every update, velocity 0
(Verlet, Symplectic corrector) or kept (predictor), position never advanced. Inlet/outlet particles (zone field of
``code`` non-zero) are left to their zone. Every fluid update applies the exclusion tests in DualSPHysics's priority
(position out of the real domain or NaN, density outside RhopOut, displacement component > MovLimit) and wraps
periodic axes.
"""

# no `from __future__ import annotations`: Warp resolves kernel annotations at definition time
import warp as wp

from .neighbours import Grid
from .state import (
    CF_DT,
    CF_DTC,
    CF_DTHI,
    CF_DTLO,
    CF_DTP,
    CF_DTSUM,
    CF_T,
    CF_TMAX,
    CF_TOUT,
    CI_EULER,
    CI_FROZEN,
    CI_NP,
    CI_NSTEP,
    CI_NSUB,
    OUT_MOV,
    OUT_POS,
    OUT_RHO,
    OUT_SHIFT,
    TYPE_FLUID,
    TYPE_MASK,
    ZONE_MASK,
)

# forward-only kernels: no adjoint code (compiles ~4x faster on the CPU backend)
wp.set_module_options({"enable_backward": False})


@wp.struct
class UpdateParams:
    """Update constants: gravity [m/s^2] (y = 0 in 2-D), rho0, RhopOut limits (check flag), MovLimit [m]."""

    gravity: wp.vec3d
    rho0: float
    rhop_min: float
    rhop_max: float
    rhop_check: int
    movlimit: wp.float64


@wp.func
def out_reason(grid: Grid, p: wp.vec3d, rho: wp.float64, d: wp.vec3d, up: UpdateParams) -> int:
    """Exclusion reason of a new fluid state (0 none, 1 position/NaN, 2 density, 3 movement), in that priority."""
    for ax in range(3):
        if wp.isnan(p[ax]):
            return OUT_POS
    if grid.px == 0 and (p[0] < grid.dmin[0] or p[0] >= grid.dmax[0]):
        return OUT_POS
    if grid.dim == 3 and grid.py == 0 and (p[1] < grid.dmin[1] or p[1] >= grid.dmax[1]):
        return OUT_POS
    if grid.pz == 0 and (p[2] < grid.dmin[2] or p[2] >= grid.dmax[2]):
        return OUT_POS
    if up.rhop_check != 0:
        if rho < wp.float64(up.rhop_min) or rho > wp.float64(up.rhop_max) or wp.isnan(rho):
            return OUT_RHO
    if wp.abs(d[0]) > up.movlimit or wp.abs(d[1]) > up.movlimit or wp.abs(d[2]) > up.movlimit:
        return OUT_MOV
    return 0


@wp.func
def wrap_periodic(grid: Grid, p: wp.vec3d) -> wp.vec3d:
    """Wrap a position through the periodic faces: x < min -> x + L, x >= max -> x - L (zero offsets)."""
    q = p
    if grid.px != 0:
        if q[0] < grid.dmin[0]:
            q = wp.vec3d(q[0] + (grid.dmax[0] - grid.dmin[0]), q[1], q[2])
        elif q[0] >= grid.dmax[0]:
            q = wp.vec3d(q[0] - (grid.dmax[0] - grid.dmin[0]), q[1], q[2])
    if grid.py != 0:
        if q[1] < grid.dmin[1]:
            q = wp.vec3d(q[0], q[1] + (grid.dmax[1] - grid.dmin[1]), q[2])
        elif q[1] >= grid.dmax[1]:
            q = wp.vec3d(q[0], q[1] - (grid.dmax[1] - grid.dmin[1]), q[2])
    if grid.pz != 0:
        if q[2] < grid.dmin[2]:
            q = wp.vec3d(q[0], q[1], q[2] + (grid.dmax[2] - grid.dmin[2]))
        elif q[2] >= grid.dmax[2]:
            q = wp.vec3d(q[0], q[1], q[2] - (grid.dmax[2] - grid.dmin[2]))
    return q


@wp.func
def vec3d_of(v: wp.vec4) -> wp.vec3d:
    """xyz of a float vec4 as double."""
    return wp.vec3d(wp.float64(v[0]), wp.float64(v[1]), wp.float64(v[2]))


@wp.func
def store_fluid(i: int, c: int, pn: wp.vec3d, vn: wp.vec3d, rhon: wp.float64, d: wp.vec3d, grid: Grid,
                up: UpdateParams, pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4),
                code: wp.array(dtype=wp.uint32)):
    """Exclusion marks, periodic wrap and the float rounding of a new fluid state."""
    reason = out_reason(grid, pn, rhon, d, up)
    pos[i] = wrap_periodic(grid, pn)
    velrho[i] = wp.vec4(float(vn[0]), float(vn[1]), float(vn[2]), float(rhon))
    if reason != 0:
        code[i] = wp.uint32(c | (reason << OUT_SHIFT))


@wp.kernel
def verlet_update(ctl_i: wp.array(dtype=wp.int32), ctl_f: wp.array(dtype=wp.float64), up: UpdateParams, grid: Grid,
                  acerho: wp.array(dtype=wp.vec4), shift: wp.array(dtype=wp.vec4), use_shift: int,
                  code: wp.array(dtype=wp.uint32), pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4),
                  velrho_m1: wp.array(dtype=wp.vec4)):
    """Verlet: leap-frog (rho^{n-1} + 2dt R) or, when the counter says so, Euler; x += dt v + dt^2/2 a + ds."""
    i = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    if i >= ctl_i[CI_NP]:
        return
    dt = ctl_f[CF_DT]
    euler = ctl_i[CI_EULER]
    c = int(code[i])
    vr = velrho[i]
    vm1 = velrho_m1[i]
    ar = acerho[i]
    rate = wp.float64(ar[3])
    if (c & TYPE_MASK) != TYPE_FLUID:
        rho = wp.float64(vm1[3]) + wp.float64(2.0) * dt * rate
        if euler != 0:
            rho = wp.float64(vr[3]) + dt * rate
        velrho_m1[i] = vr
        velrho[i] = wp.vec4(0.0, 0.0, 0.0, wp.max(float(rho), up.rho0))
        return
    if (c & ZONE_MASK) != 0:
        return
    a = vec3d_of(ar) + up.gravity
    v = vec3d_of(vr)
    vn = vec3d_of(vm1) + wp.float64(2.0) * dt * a
    rhon = wp.float64(vm1[3]) + wp.float64(2.0) * dt * rate
    if euler != 0:
        vn = v + dt * a
        rhon = wp.float64(vr[3]) + dt * rate
    d = dt * v + wp.float64(0.5) * dt * dt * a
    if use_shift != 0:
        d = d + vec3d_of(shift[i])
    velrho_m1[i] = vr
    store_fluid(i, c, pos[i] + d, vn, rhon, d, grid, up, pos, velrho, code)


@wp.kernel
def symplectic_predictor(ctl_i: wp.array(dtype=wp.int32), ctl_f: wp.array(dtype=wp.float64), up: UpdateParams,
                         grid: Grid, acerho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32),
                         pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4),
                         pos_pre: wp.array(dtype=wp.vec3d), velrho_pre: wp.array(dtype=wp.vec4)):
    """Symplectic predictor: state n saved to *_pre; rho, v, x advanced by dt/2 (no shifting)."""
    i = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    if i >= ctl_i[CI_NP]:
        return
    dt05 = wp.float64(0.5) * ctl_f[CF_DT]
    c = int(code[i])
    vr = velrho[i]
    p = pos[i]
    ar = acerho[i]
    velrho_pre[i] = vr
    pos_pre[i] = p
    rhon = wp.float64(vr[3]) + dt05 * wp.float64(ar[3])
    if (c & TYPE_MASK) != TYPE_FLUID:
        velrho[i] = wp.vec4(vr[0], vr[1], vr[2], wp.max(float(rhon), up.rho0))
        return
    if (c & ZONE_MASK) != 0:
        return
    v = vec3d_of(vr)
    vn = v + dt05 * (vec3d_of(ar) + up.gravity)
    d = dt05 * v
    store_fluid(i, c, p + d, vn, rhon, d, grid, up, pos, velrho, code)


@wp.kernel
def symplectic_corrector(ctl_i: wp.array(dtype=wp.int32), ctl_f: wp.array(dtype=wp.float64), up: UpdateParams,
                         grid: Grid, acerho: wp.array(dtype=wp.vec4), shift: wp.array(dtype=wp.vec4), use_shift: int,
                         code: wp.array(dtype=wp.uint32), pos: wp.array(dtype=wp.vec3d),
                         velrho: wp.array(dtype=wp.vec4), pos_pre: wp.array(dtype=wp.vec3d),
                         velrho_pre: wp.array(dtype=wp.vec4)):
    """Symplectic corrector: rho^{n+1} = rho^n (2-eps)/(2+eps), eps = -R dt / rho^{n+1/2}; v, x from state n."""
    i = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    if i >= ctl_i[CI_NP]:
        return
    dt = ctl_f[CF_DT]
    c = int(code[i])
    vr = velrho[i]
    vp = velrho_pre[i]
    ar = acerho[i]
    eps = -(wp.float64(ar[3]) / wp.float64(vr[3])) * dt
    rhon = wp.float64(vp[3]) * (wp.float64(2.0) - eps) / (wp.float64(2.0) + eps)
    if (c & TYPE_MASK) != TYPE_FLUID:
        velrho[i] = wp.vec4(0.0, 0.0, 0.0, wp.max(float(rhon), up.rho0))
        return
    if (c & ZONE_MASK) != 0:
        return
    v0 = vec3d_of(vp)
    vn = v0 + dt * (vec3d_of(ar) + up.gravity)
    d = wp.float64(0.5) * dt * (v0 + vn)
    if use_shift != 0:
        d = d + vec3d_of(shift[i])
    store_fluid(i, c, pos_pre[i] + d, vn, rhon, d, grid, up, pos, velrho, code)


@wp.kernel
def advance_time(ctl_i: wp.array(dtype=wp.int32), ctl_f: wp.array(dtype=wp.float64), symplectic: int):
    """One thread: t += dt, step counters, dt statistics; Symplectic next dt = min(dt_p, dt_c); freeze at output."""
    if ctl_i[CI_FROZEN] != 0:
        return
    dt = ctl_f[CF_DT]
    t = ctl_f[CF_T] + dt
    ctl_f[CF_T] = t
    ctl_i[CI_NSTEP] = ctl_i[CI_NSTEP] + 1
    ctl_i[CI_NSUB] = ctl_i[CI_NSUB] + 1
    ctl_f[CF_DTSUM] = ctl_f[CF_DTSUM] + dt
    ctl_f[CF_DTLO] = wp.min(ctl_f[CF_DTLO], dt)
    ctl_f[CF_DTHI] = wp.max(ctl_f[CF_DTHI], dt)
    if symplectic != 0:
        ctl_f[CF_DT] = wp.min(ctl_f[CF_DTP], ctl_f[CF_DTC])
    if t >= ctl_f[CF_TOUT] or t >= ctl_f[CF_TMAX]:
        ctl_i[CI_FROZEN] = 1


def fill_update_params(p: UpdateParams, config) -> None:
    """Fill :class:`UpdateParams` from a :class:`~solver.config.SolverConfig`."""
    c = config.constants
    g = list(c.gravity)
    if c.dim == 2:
        g[1] = 0.0
    p.gravity = wp.vec3d(*g)
    p.rho0 = float(c.rho0)
    p.rhop_min = float(config.rhop_out_min)
    p.rhop_max = float(config.rhop_out_max)
    p.rhop_check = int(config.rhop_out_min < config.rhop_out_max)
    p.movlimit = float(config.mov_limit)


class Integrator:
    """Base of the two schedules: holds the update parameters and launches the update kernels."""

    name = ""
    symplectic = 0

    def __init__(self, sim) -> None:
        self.sim = sim
        self.params = UpdateParams()
        fill_update_params(self.params, sim.config)

    def kernels(self) -> list:
        """Kernels launched (for wp.load_module)."""
        return [advance_time]

    def _advance(self) -> None:
        s = self.sim
        s.launcher.launch(advance_time, 1, [s.ctl_i, s.ctl_f, self.symplectic])


class Verlet(Integrator):
    """Verlet (StepAlgorithm 1): interaction at n, dt from these forces, update, sort."""

    name = "verlet"
    symplectic = 0

    def kernels(self) -> list:
        return super().kernels() + [verlet_update]

    def step(self) -> None:
        """Launch one step (no host synchronisation)."""
        s = self.sim
        s.interact()
        s.timestep.compute(s.state, CF_DT)
        self.update()
        s.end_step_sort()

    def update(self) -> None:
        """The step's update from the interaction and dt already on the device: shifting, positions, velocities,
        densities, time (the step's piece between the dt reduction and the sort; benchmarks time it alone)."""
        s = self.sim
        st = s.state
        s.shift_displacement()
        s.launcher.launch(verlet_update, st.n, [s.ctl_i, s.ctl_f, self.params, s.cells.grid, st.acerho, s.shift_array,
                                                s.use_shift, st.code, st.pos, st.velrho, st.velrho_m1])
        self._advance()


class Symplectic(Integrator):
    """Symplectic (StepAlgorithm 2): predictor (dt/2), re-sort, corrector (dt), next dt = min(dt_p, dt_c)."""

    name = "symplectic"
    symplectic = 1

    def kernels(self) -> list:
        return super().kernels() + [symplectic_predictor, symplectic_corrector]

    def step(self) -> None:
        """Launch one step (no host synchronisation)."""
        s = self.sim
        st = s.state
        s.interact()
        s.timestep.compute(st, CF_DTP)
        s.launcher.launch(symplectic_predictor, st.n, [s.ctl_i, s.ctl_f, self.params, s.cells.grid, st.acerho, st.code,
                                                       st.pos, st.velrho, st.pos_pre, st.velrho_pre])
        s.sort(step_end=False)
        s.interact()
        s.timestep.compute(st, CF_DTC)
        s.shift_displacement()
        s.launcher.launch(symplectic_corrector, st.n, [s.ctl_i, s.ctl_f, self.params, s.cells.grid, st.acerho,
                                                       s.shift_array, s.use_shift, st.code, st.pos, st.velrho,
                                                       st.pos_pre, st.velrho_pre])
        self._advance()
        s.end_step_sort()


INTEGRATORS = {1: Verlet, 2: Symplectic}

# ruff: noqa: SIM102  (Warp kernels: typed literals declare dynamic loop variables)
