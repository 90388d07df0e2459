"""dt law of sph-core.md 6.3 on a known state, DtFixed and the DtMin clamp."""

from __future__ import annotations

import math

import numpy as np
from solver_cases import tank_case

from solver.run import Simulation
from solver.state import CF_DT, CI_NDTMIN, TYPE_FLUID


def _expected(sim) -> float:
    st = sim.state
    c = sim.config.constants
    ar = st.download("acerho").astype(np.float64)
    vr = st.download("velrho").astype(np.float64)
    vd = st.download("viscdt").astype(np.float64)
    fluid = (st.download("code") & 3) == TYPE_FLUID
    acemax = np.sqrt((ar[fluid, :3] ** 2).sum(1).max())
    velmax = np.sqrt((vr[fluid, :3] ** 2).sum(1).max())
    dt1 = math.sqrt(c.h / acemax) if acemax > 0 else math.inf
    # the pair-once pass puts the viscous term's maximum straight into the dt reduction (solver.passes_once)
    vdmax = float(sim.timestep.red.numpy()[2]) if sim.once_now else vd.max()
    dt2 = c.h / (max(c.cs0, 10 * velmax) + c.h * max(0.0, vdmax))
    return c.cflnumber * min(dt1, dt2)


def test_dt_law(device):
    """dt = CFL min(sqrt(h/AceMax), h/(max(c0, 10 VelMax) + h ViscDtMax)), float32 inputs: 1e-6 relative."""
    cfg, ini = tank_case(params={"DensityDT": "2"})
    ini.vel[ini.idp >= cfg.particles.nfixed, 0] = 4.0  # 10 VelMax > c0 (c0 = 28 m/s): the velocity term decides
    sim = Simulation(cfg, ini, device=device)
    sim.interact()
    expect = _expected(sim)
    sim.timestep.compute(sim.state, CF_DT)
    dt = float(sim.ctl_f.numpy()[CF_DT])
    assert abs(dt / expect - 1) < 1e-6, (dt, expect)
    assert dt < cfg.constants.cflnumber * cfg.constants.h / cfg.constants.cs0


def test_dt_fixed_and_min(device):
    """DtFixed replaces the law (before the DtMin clamp, as sph-core.md 6.3 orders it); a DtMin above the law's dt raises dt to DtMin and counts it."""
    cfg, ini = tank_case(params={"DensityDT": "2", "DtFixed": "1e-4"})
    sim = Simulation(cfg, ini, device=device)
    sim.interact()
    sim.timestep.compute(sim.state, CF_DT)
    assert float(sim.ctl_f.numpy()[CF_DT]) == 1e-4
    cfg, ini = tank_case(params={"DensityDT": "2", "DtMin": "1e-3"})
    sim = Simulation(cfg, ini, device=device)
    sim.interact()
    sim.timestep.compute(sim.state, CF_DT)
    assert float(sim.ctl_f.numpy()[CF_DT]) == 1e-3
    assert sim.ctl_i.numpy()[CI_NDTMIN] == 1


def test_dambreak_val2d_step_count(device, vectors):
    """CaseDambreakVal2D (GenCase vectors): 40 steps reach t = 40/314 of the 0.01 s that DualSPHysics 5.4 takes 314
    steps for; dt from the sound term h/c0*CFL = 3.2e-5 s (RunPARTs.csv: DtMin 3.18496e-5, DtMax 3.20077e-5).
    Tolerance 1e-6 relative on the dt extremes (float32 forces)."""
    import pytest

    from solver.config import load_case, load_config
    from solver.run import InitialState

    try:
        case, info, part = load_case(vectors / "CaseDambreakVal2D" / "CaseDambreakVal2D")
    except ImportError as e:  # formats not installed
        pytest.skip(f"cannot read the vectors: {e}")
    cfg = load_config(case)
    sim = Simulation(cfg, InitialState.from_part(info, part), device=device)
    for _ in range(40):
        sim.step()
    snap = sim.snapshot()
    assert snap.nsteps == 40
    assert abs(snap.dt_max / 3.200766358153149e-05 - 1) < 1e-6
    assert snap.dt_min < snap.dt_max
