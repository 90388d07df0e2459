"""Variable time step by device reductions (sph-core.md 6.3); dt never leaves the device.

``reduce_maxima`` (grid-stride, one atomic per thread) gives AceMax^2 (fluid, no gravity, inlet particles
excluded), VelMax^2 (fluid, or all particles with DtAllParticles) and ViscDtMax; ``compute_dt`` (one thread) applies

    dt1 = sqrt(h / AceMax)  (DBL_MAX if AceMax = 0),   dt2 = h / (max(c0, 10 VelMax) + h ViscDtMax)
    dt  = CFL min(dt1, dt2);  DtFixed replaces it;  NaN/inf -> stop flag;  dt < DtMin -> DtMin (counted)

in double and writes dt into the control block slot the integrator asks for (CF_DT for Verlet, CF_DTP / CF_DTC for
the Symplectic predictor / corrector). It also advances the Verlet counter (Euler form every VerletSteps steps).
"""

# no `from __future__ import annotations`: Warp resolves kernel annotations at definition time
import warp as wp

from .state import CI_EULER, CI_FROZEN, CI_NAN, CI_NDTMIN, CI_NP, CI_NPB, CI_VCOUNT, ZONE_MASK

# forward-only kernels: no adjoint code (compiles ~4x faster on the CPU backend)
wp.set_module_options({"enable_backward": False})

#: threads of the grid-stride reduction, one atomic each: 256 blocks of 256, about two per SM of an H100 (8,192
#: threads, 32 blocks, took 0.62 ms at 5 M particles: a quarter of the SMs, each thread walking 600 particles)
REDUCE_THREADS = 65536


@wp.struct
class DtParams:
    """dt law constants: h [m], c0 [m/s], CFL, DtMin [s], DtFixed [s] (0 = off), VerletSteps, DtAllParticles."""

    h: wp.float64
    cs0: wp.float64
    cfl: wp.float64
    dtmin: wp.float64
    dtfixed: wp.float64
    verlet_steps: int
    all_particles: int


@wp.kernel
def reduce_maxima(ctl_i: wp.array(dtype=wp.int32), acerho: wp.array(dtype=wp.vec4), velrho: wp.array(dtype=wp.vec4),
                  viscdt: wp.array(dtype=float), code: wp.array(dtype=wp.uint32), nthreads: int, all_particles: int,
                  red: wp.array(dtype=float)):
    """red[0] = max |a|^2 (fluid, not inout), red[1] = max |v|^2, red[2] = max viscdt (all particles)."""
    t = wp.tid()
    if ctl_i[CI_FROZEN] != 0:
        return
    np_ = ctl_i[CI_NP]
    npb = ctl_i[CI_NPB]
    amax = float(0.0)
    vmax = float(0.0)
    dmax = float(0.0)
    i = t
    while i < np_:
        dmax = wp.max(dmax, viscdt[i])
        v = velrho[i]
        v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        if i >= npb:
            if (int(code[i]) & ZONE_MASK) == 0:
                a = acerho[i]
                amax = wp.max(amax, a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
            vmax = wp.max(vmax, v2)
        elif all_particles != 0:
            vmax = wp.max(vmax, v2)
        i += nthreads
    wp.atomic_max(red, 0, amax)
    wp.atomic_max(red, 1, vmax)
    wp.atomic_max(red, 2, dmax)


@wp.kernel
def compute_dt(ctl_i: wp.array(dtype=wp.int32), ctl_f: wp.array(dtype=wp.float64), red: wp.array(dtype=float),
               p: DtParams, slot: int, verlet: int):
    """One thread: dt from the reductions into ctl_f[slot]; resets the reductions; Verlet counter."""
    if ctl_i[CI_FROZEN] != 0:
        return
    acemax = wp.sqrt(wp.float64(red[0]))
    velmax = wp.sqrt(wp.float64(red[1]))
    viscdtmax = wp.float64(red[2])
    red[0] = 0.0
    red[1] = 0.0
    red[2] = 0.0
    dt1 = wp.float64(1.7976931348623157e308)
    if acemax > wp.float64(0.0):
        dt1 = wp.sqrt(p.h / acemax)
    dt2 = p.h / (wp.max(p.cs0, wp.float64(10.0) * velmax) + p.h * viscdtmax)
    dt = p.cfl * wp.min(dt1, dt2)
    if p.dtfixed > wp.float64(0.0):
        dt = p.dtfixed
    if wp.isnan(dt) or wp.isinf(dt):
        ctl_i[CI_NAN] = 1
        ctl_i[CI_FROZEN] = 1
    if dt < p.dtmin:
        dt = p.dtmin
        ctl_i[CI_NDTMIN] = ctl_i[CI_NDTMIN] + 1
    ctl_f[slot] = dt
    if verlet != 0:
        c = ctl_i[CI_VCOUNT] + 1
        if c >= p.verlet_steps:
            ctl_i[CI_EULER] = 1
            c = 0
        else:
            ctl_i[CI_EULER] = 0
        ctl_i[CI_VCOUNT] = c


def fill_dt_params(p: DtParams, config) -> None:
    """Fill :class:`DtParams` from a :class:`~solver.config.SolverConfig`."""
    c = config.constants
    p.h = float(c.h)
    p.cs0 = float(c.cs0)
    p.cfl = float(c.cflnumber)
    p.dtmin = float(config.dt_min)
    p.dtfixed = float(config.dt_fixed)
    p.verlet_steps = int(config.verlet_steps)
    p.all_particles = int(bool(config.dt_all_particles))


class TimeStep:
    """Launches the reductions and the dt kernel of one interaction."""

    def __init__(self, config, device, ctl_i: wp.array, ctl_f: wp.array, launcher=None) -> None:
        from .launch import Launcher

        self.launcher = launcher if launcher is not None else Launcher(device)
        self.params = DtParams()
        fill_dt_params(self.params, config)
        self.ctl_i = ctl_i
        self.ctl_f = ctl_f
        self.device = device
        self.red = wp.zeros(4, dtype=float, device=device)
        self.verlet = int(config.step_algorithm == 1)

    def kernels(self) -> list:
        """Kernels launched (for wp.load_module)."""
        return [reduce_maxima, compute_dt]

    def compute(self, state, slot: int) -> None:
        """Reduce the interaction results of ``state`` and write dt into ``ctl_f[slot]``."""
        nthreads = max(1, min(REDUCE_THREADS, state.n))
        L = self.launcher
        L.launch(reduce_maxima, nthreads, [self.ctl_i, state.acerho, state.velrho, state.viscdt, state.code,
                                           nthreads, self.params.all_particles, self.red])
        L.launch(compute_dt, 1, [self.ctl_i, self.ctl_f, self.red, self.params, slot, self.verlet])

# ruff: noqa: UP018  (Warp kernels: typed literals declare dynamic loop variables)
