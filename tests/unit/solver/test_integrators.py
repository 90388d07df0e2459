"""Verlet and Symplectic: a hydrostatic tank stays at rest, particles and mass are conserved, first-step rule."""

from __future__ import annotations

import numpy as np
import pytest
from solver_cases import tank_case

from solver.run import Simulation
from solver.state import CF_DT


@pytest.mark.parametrize("algorithm", ["1", "2"], ids=["verlet", "symplectic"])
def test_hydrostatic_tank_at_rest(device, algorithm):
    """A hydrostatic 2-D column on DBC walls stays at rest for 300 steps (~0.06 s, ~ one sound crossing x 5).

    Tolerances: |v| < 0.05 m/s (3.5 % of sqrt(g H) = 1.4 m/s: DBC walls settle by a fraction of dp at start) and
    density within 0.5 % of rho0 (hydrostatic range is 0.3 %). Mass is conserved exactly: no particle is excluded,
    created or lost, and every id is still there.
    """
    cfg, ini = tank_case(params={"DensityDT": "2", "StepAlgorithm": algorithm})
    sim = Simulation(cfg, ini, device=device)
    for _ in range(300):
        sim.step()
    snap = sim.snapshot()
    fluid = snap.idp >= cfg.particles.nfixed
    assert snap.npok == len(ini.idp) and len(snap.excluded) == 0
    assert np.array_equal(np.sort(snap.idp), ini.idp)
    assert snap.nfluid * cfg.constants.massfluid == pytest.approx(cfg.particles.nfluid * cfg.constants.massfluid)
    vmax = np.abs(snap.vel[fluid]).max()
    assert vmax < 0.05, f"max |v| {vmax} m/s"
    assert np.abs(snap.rhop[fluid] / cfg.constants.rho0 - 1).max() < 5e-3
    assert (snap.rhop[~fluid] >= cfg.constants.rho0).all()  # DBC clamp
    assert np.all(snap.vel[~fluid] == 0)
    assert snap.step == 300 and snap.time > 0


def test_verlet_first_step_uses_two_dt(device):
    """Verlet step 1 from rest: v^1 = v^0 + 2 dt (a^0 + g) (previous state = initial state), positions dt^2/2."""
    cfg, ini = tank_case(params={"DensityDT": "2"})
    sim = Simulation(cfg, ini, device=device)
    st = sim.state
    idp0 = st.download("idp")
    pos0 = st.download("pos")
    sim.interact()  # the step's own interaction (deterministic); acerho does not survive the step's sort
    a = st.download("acerho")[:, :3].astype(np.float64)  # interaction order = order before the step's sort
    sim.step()
    dt = float(sim.ctl_f.numpy()[CF_DT])
    g = np.array(cfg.constants.gravity)
    order = np.argsort(st.download("idp"))
    vel1 = st.download("velrho")[order][np.argsort(np.argsort(idp0))][:, :3]
    pos1 = st.download("pos")[order][np.argsort(np.argsort(idp0))]
    fluid = idp0 >= cfg.particles.nfixed
    expect_v = 2 * dt * (a + g)
    expect_v[:, 1] = 0
    assert np.allclose(vel1[fluid], expect_v[fluid], rtol=1e-5, atol=1e-9)
    expect_dx = 0.5 * dt * dt * (a + g)
    expect_dx[:, 1] = 0
    assert np.allclose(pos1[fluid] - pos0[fluid], expect_dx[fluid], rtol=1e-4, atol=1e-12)
    assert np.all(pos1[~fluid] == pos0[~fluid])


def test_periodic_channel_wraps(device):
    """A layer moving at 1 m/s through a periodic x axis: particles wrap, none is excluded, and the density at the
    seam stays hydrostatic (a missing neighbour across the seam would drop it by several %): within 0.5 %."""
    from solver_cases import channel_case

    cfg, ini = channel_case()
    sim = Simulation(cfg, ini, device=device)
    dmin, dmax = sim.cells.dmin[0], sim.cells.dmax[0]
    assert dmax - dmin == pytest.approx(30 * 0.02)  # period = extent + dp
    for _ in range(150):
        sim.step()
    snap = sim.snapshot()
    assert snap.npok == len(ini.idp) and len(snap.excluded) == 0
    order = np.argsort(snap.idp)
    x0, x1 = ini.pos[:, 0], snap.pos[order, 0]
    fluid = ini.idp >= cfg.particles.nfixed
    assert (x1 >= dmin).all() and (x1 < dmax).all()
    assert (x1[fluid] < x0[fluid]).any(), "no particle wrapped"
    travelled = snap.time * 1.0
    assert travelled > 0.02
    rho = snap.rhop[order][fluid]
    assert np.abs(rho / ini.rhop[fluid] - 1).max() < 5e-3
    assert np.abs(snap.vel[order][fluid, 0] - 1.0).max() < 0.05  # no walls slow it (ViscoBoundFactor 0)
