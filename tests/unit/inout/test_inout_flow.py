"""Delivered flow of inlet/outlet zones in real SPH runs, CI-sized (2-D, ~1000 particles, < 1 s simulated).

Every test measures the delivered flow independently of the zone's own counters (inout.md 4.5): signed crossings
of a control plane 4h downstream of the inlet plane (exact counts by particle id, least-squares slope over the
window) and the global mass balance (growth of the ordinary fluid particle count). The long versions with the
tolerances of the issue are in tests/physics/test_inout_flow.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import warp as wp
from inout_cases import duct, parse, pipe_tank, zone_text

from solver.inout import DeliverOptions, InOutZones
from solver.inout_measure import ControlPlane, FluidCounter
from solver.passes import reproducible
from solver.run import Simulation

DP = 0.01


def _plane(x: float, zmax: float, halfwidth: float = 0.03) -> ControlPlane:
    return ControlPlane((x, 0, 0), (1, 0, 0), (x - halfwidth, -1, -1), (x + halfwidth, 1, zmax), max_id=100000)


def run_duct(mode: str, tmax: float, device: str, length: float = 0.3, u: float = 0.5):
    cfg, init, g = duct(dp=DP, length=length, u=u, params={"TimeMax": str(tmax), "TimeOut": "0.05"})
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, f'<velocity v="{u}"/>')
            + zone_text(g["xout"], g["z0"], g["z1"], -1, f'<velocity v="{-u}"/>', treat=1, rhop=2))
    zones = InOutZones(parse(text), mode=mode, config=cfg)
    h = cfg.constants.h
    x_in = 0.5 * DP + 4 * h
    x_out = g["xout"] - 0.5 * DP - 4 * h
    cp_in, cp_out = _plane(x_in, 1.0), _plane(x_out, 1.0)
    between = FluidCounter(1, lo=(x_in, -1, -1), hi=(x_out, 1, 1))
    sim = Simulation(cfg, init, device, zones=[zones, cp_in, cp_out, between])
    sim.run(on_part=lambda s: None)
    return sim, zones, cp_in, cp_out, between, u * g["height"]


def test_duct_velocity_inlet_to_outlet(device):
    """(a) 2-D duct, velocity inlet -> outlet (deliver mode).

    * Delivered flow at the control plane over [0.25, 0.6] s within 2 % of U H: at this size the window holds
      ~175 particle crossings per 10 columns, whose phase makes the least-squares slope uncertain by ~1 %
      (the 1 % check of the issue runs over a longer window in tests/physics).
    * Mass balance between the planes: in - out - dN equals 0 to within 0.5 % of the inflow (an exact count:
      only particles lost or created inside the duct could break it).
    """
    _sim, zones, cp_in, cp_out, between, q = run_duct("deliver", 0.6, device)
    vol = DP * DP
    q_cp = cp_in.flow(0.25, 0.6, vol)
    assert abs(q_cp / q - 1.0) < 0.02, f"delivered {q_cp:.5g} m^2/s, imposed {q:.5g}"
    t = np.asarray(between.times)
    i0 = int(np.searchsorted(t, 0.25))
    t0, t1 = t[i0], t[-1]
    d_in = cp_in.crossed(t1) - cp_in.crossed(t0)
    d_out = cp_out.crossed(t1) - cp_out.crossed(t0)
    d_n = between.counts[-1] - between.counts[i0]
    assert abs(d_in - d_out - d_n) <= 0.005 * d_in, f"in {d_in} out {d_out} dN {d_n}"
    inlet = zones.flows[0]
    assert inlet.net == inlet.totals[1] - inlet.totals[2] - inlet.totals[3]


def test_pipe_into_rising_tank_back_pressure(device):
    """(b) back pressure: a 2-D pipe discharging 2.5 l/s (2-D litre: 0.025 m^2/s) submerged 0.2 m into a tank with
    no exit below its top, so the head at the pipe exit (2 kPa, 16 x the dynamic head 1/2 rho U^2) keeps rising.

    Deliver mode: the fluid mass grows at rho0 Q within 1.5 % over [0.25, 0.5] s (the global balance counts whole
    particles: 75 in the window, +-1 is 1.3 %), and the zone's net count equals the imposed volume.
    """
    dp = DP
    cfg, init, g = pipe_tank(dp=dp, u=0.5, params={"TimeMax": "0.5", "TimeOut": "0.1"})
    q_lps = 0.5 * (g["z1"] - g["z0"] + dp) / 1e-2
    text = zone_text(g["xin"], g["z0"], g["z1"], 1,
                     f'<flowvelocity active="true" units="l/s"/><velocity v="{q_lps!r}"/>', treat=2, rhop=0)
    zones = InOutZones(parse(text), mode="deliver", config=cfg)
    fc = FluidCounter(5)
    sim = Simulation(cfg, init, device, zones=[zones, fc])
    sim.run(on_part=lambda s: None)
    q = q_lps * 1e-2
    rate = fc.rate(0.25, 0.5) * dp * dp
    assert abs(rate / q - 1.0) < 0.015, f"mass growth {rate:.5g} m^2/s, imposed {q:.5g}"
    inlet = zones.flows[0]
    assert abs(inlet.net * dp * dp - q * 0.5) <= 2 * dp * dp * 5  # within two columns of particles


def _fluid_ok(sim):
    code = sim.state.download("code", 0, sim.state.n)
    fluid = (code & 3) == 3
    out = (code & 0xC) != 0
    zone = (code & 0xFF00) != 0
    dead = (code & 0x40) != 0
    return fluid, out, zone, dead


@pytest.mark.parametrize("refill", [0, 1, 2])
@pytest.mark.parametrize("treat", [0, 1, 2])
def test_refilling_x_treatment_conserve_mass(device, refill, treat):
    """(d) every refilling (0, 1, 2) x inputtreatment (0, 1, 2) runs (compat mode, inlet and outlet) and the particle
    balance closes exactly: fluid now = fluid before + released - returned (converted + removed) - excluded by the
    core. zsurf 0.07 m cuts the upper inlet points for refilling 1. Buffer particles the zones delete (behind the
    back face, above zsurf) are "ignored" (inout.md 2.3 step 7b): dropped at the next PART, never in PartOut."""
    u = 0.5
    cfg, init, g = duct(dp=DP, length=0.2, u=u, params={"TimeMax": "1"})
    zs = '<imposezsurf mode="0"><zsurf value="0.07"/></imposezsurf>' if refill == 1 else ""
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, f'<velocity v="{u}"/>', refill=refill, treat=treat, extra=zs)
            + zone_text(g["xout"], g["z0"], g["z1"], -1, f'<velocity v="{-u}"/>', treat=1, rhop=2))
    zones = InOutZones(parse(text), mode="compat", config=cfg)
    sim = Simulation(cfg, init, device, zones=[zones])
    fluid, out, zone, dead = _fluid_ok(sim)
    n0 = int(np.count_nonzero(fluid & ~out & ~zone))
    for _ in range(250):
        sim.step()
    fluid, out, zone, dead = _fluid_ok(sim)
    n1 = int(np.count_nonzero(fluid & ~out & ~zone))
    tot = sum(f.totals for f in zones.flows)
    assert int(np.count_nonzero(fluid & dead)) == int(tot[4] + tot[5]) > 0  # the outlet drained its buffer
    assert not np.any(dead & out)
    core_out = int(np.count_nonzero(fluid & out)) - int(tot[3])
    assert core_out >= 0
    assert n1 == n0 + int(tot[1] - tot[2] - tot[3]) - core_out
    assert zones.flows[0].totals[1] > 0  # the inlet released fluid
    # the next PART reports the excluded ones only, and both leave the arrays
    n_held = sim.state.n
    snap = sim.snapshot()
    assert len(snap.excluded) == int(np.count_nonzero(out))
    assert sim.state.n == n_held - int(np.count_nonzero(out)) - int(np.count_nonzero(dead))
    fluid, out, zone, dead = _fluid_ok(sim)
    assert not dead.any() and not out.any()
    if refill == 1:
        # only the 7 of 10 columns below zsurf are fed: no inlet buffer particle above zsurf
        code = sim.state.download("code")
        pos = sim.state.download("pos")
        inlet_buf = ((code & 0x7F00) >> 8) == 1
        assert inlet_buf.sum() == 7 * 6 and pos[inlet_buf, 2].max() <= 0.07


def test_particles_mkfluid_zone_end_to_end(tmp_path, device):
    """<particles mkfluid="1" direction="right">: gencase draws mk 1 as one column of fluid particles at x = -dp/2;
    the solver takes them as the zone points (and drops them from the run), and the zone releases N v T / dp."""
    import gencase
    from solver.config import load_case, load_config
    from solver.run import InitialState

    here = Path(__file__).resolve().parent
    gencase.run(here / "ParticlesZone_Def.xml", tmp_path / "Pz")
    case, info, part = load_case(tmp_path / "Pz")
    cfg = load_config(case)
    zones = InOutZones.from_case_xml(tmp_path / "Pz.xml", 2, config=cfg)
    g = zones.geoms[0]
    assert len(g.points) == 10 and np.allclose(g.points[:, 0], -0.005) and np.allclose(g.direction, [1, 0, 0])
    sim = Simulation(cfg, InitialState.from_part(info, part), device, zones=[zones])
    code = sim.state.download("code")
    assert int(np.count_nonzero(code & 0x20)) == 10  # the mk 1 particles are inactive
    sim.run(on_part=lambda s: None)
    assert zones.flows[0].net == 30  # 10 columns x 0.3 m/s x 0.1 s / 0.01 m


def test_one_cell_sort_per_step_with_zones(device):
    """With inout zones the step's closing sort is the zones' re-sort (``Simulation.end_step_sort``): exactly one
    sort per step (two before: the integrator's and the zones'), and none of the step's recorded launches sorts."""
    cfg, init, g = duct(dp=DP, length=0.3, u=0.5, params={"TimeMax": "0.01", "TimeOut": "0.01"})
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, '<velocity v="0.5"/>')
            + zone_text(g["xout"], g["z0"], g["z1"], -1, '<velocity v="-0.5"/>', treat=1, rhop=2))
    zones = InOutZones(parse(text), mode="deliver", config=cfg)
    sim = Simulation(cfg, init, device, zones=[zones])
    assert sim.zone_resorts
    calls = []
    real_sort = sim.sort
    sim.sort = lambda step_end=True: (calls.append(step_end), real_sort(step_end))
    sim.invalidate()  # record the step again with the counting sort
    for _ in range(3):
        sim.step()
    assert calls == [True, True, True], calls


def _duct_sim(device, mode="deliver", options=None, params=None, tuning=None):
    cfg, init, g = duct(dp=DP, length=0.3, u=0.5, params={"TimeMax": "0.01", "TimeOut": "0.01", **(params or {})})
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, '<velocity v="0.5"/>')
            + zone_text(g["xout"], g["z0"], g["z1"], -1, '<velocity v="-0.5"/>', treat=1, rhop=2))
    zones = InOutZones(parse(text), mode=mode, config=cfg, options=options)
    return Simulation(cfg, init, device, zones=[zones], tuning=tuning), cfg


def test_step_graphs_with_zones_match_plain_replay(device):
    """With zones the step and the zones' re-sort run from CUDA graphs once a record is reused (a record lives while
    the particle count is unchanged): the result is bit-identical to replaying the launches, and on CUDA graphs are
    actually captured (the duct's outlet removes and its inlet releases particles, so records change under way).
    Two plain runs are bit-identical too: the zones' lists (new buffer particles and their ids, the fluid near the
    outlet whose density is extrapolated) are built in row order, not in the order of an atomic counter, which on
    CUDA changes from run to run (solver.compaction; before, two CUDA runs differed from the first step on), and the
    force pass adds no atomics (:func:`solver.passes.reproducible`)."""
    runs = []
    for use_graph in (True, False, False):
        sim, _ = _duct_sim(device, tuning=reproducible(device))
        sim.use_graph = use_graph
        captured = []
        real_capture = sim._capture
        sim._capture = lambda ops, c=captured, f=real_capture: (c.append(len(ops)), f(ops))[1]
        counts = set()
        for _ in range(120):  # the inlet releases a column twice in these 120 steps
            sim.step()
            counts.add(sim.state.n)
        assert len(counts) >= 3, counts
        st = sim.state
        idp = st.download("idp", 0, st.n)
        o = np.argsort(idp)
        runs.append((idp[o], st.download("pos", 0, st.n)[o], st.download("velrho", 0, st.n)[o], captured))
    (ia, pa, va, cap), (ib, pb, vb, cap_off), again = runs
    for other in ((ib, pb, vb), again[:3]):
        np.testing.assert_array_equal(ia, other[0])
        np.testing.assert_array_equal(pa, other[1])
        np.testing.assert_array_equal(va, other[2])
    assert not cap_off
    assert bool(cap) == wp.get_device(device).is_cuda, cap


def test_release_shifting_confined_to_the_inlet(device):
    """Deliver mode without shifting of the run's own: the fluid is shifted only in the inlet's release region (the
    10 dp after the plane, widened by 2h; docs/INOUT.md 10), so its displacement is zero everywhere else and non-zero
    somewhere inside; compat mode, or release_shift 0, shifts nothing."""
    sim, cfg = _duct_sim(device)
    assert sim.use_shift == 1 and sim.shift_boxes is not None
    for _ in range(20):
        sim.step()
    st = sim.state
    npok = int(sim.ctl_i.numpy()[0])
    npb = int(sim.ctl_i.numpy()[1])
    x = st.download("pos", npb, npok)[:, 0]
    ds = np.abs(st.download("shift", npb, npok)[:, :3]).max(axis=1)
    hi = float(sim.shift_boxes[1].numpy()[0][0])
    assert hi == pytest.approx(10 * DP + 2 * cfg.constants.h, abs=1e-9)
    assert np.all(ds[x > hi] == 0.0)
    assert np.any(ds[x <= hi] > 0.0)
    for kw in ({"mode": "compat"}, {"options": DeliverOptions(release_shift=0.0)}):
        other, _ = _duct_sim(device, **kw)
        assert other.use_shift == 0 and other.shift_boxes is None


def test_release_shift_parameter():
    """``<parameter key="InOutReleaseShift">`` sets the depth; a negative or non-numeric value is a ConfigError."""
    from formats.errors import ConfigError
    from solver.inout import _release_shift

    assert _release_shift("4", "Case.xml") == 4.0
    assert _release_shift("0", "Case.xml") == 0.0
    for bad in ("-1", "deep", "nan"):
        with pytest.raises(ConfigError, match="InOutReleaseShift"):
            _release_shift(bad, "Case.xml")


@pytest.mark.parametrize("mode", ["compat", "deliver"])
def test_held_walls_sort_with_zones(device, mode):
    """The sort that leaves the walls in place (CellSort.hold_boundary) with zones that add, release, convert and
    delete particles every step and a snapshot that cuts the tail: the run is bit-identical to the one sorting every
    row (order, ids, positions, velocities, densities, begin[]); the force pass adds no atomics on CUDA
    (:func:`solver.passes.reproducible`)."""
    u = 0.5
    cfg, init, g = duct(dp=DP, length=0.2, u=u, params={"TimeMax": "1"})
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, f'<velocity v="{u}"/>', refill=1, treat=2)
            + zone_text(g["xout"], g["z0"], g["z1"], -1, f'<velocity v="{-u}"/>', treat=1, rhop=2))
    runs = []
    for release in (False, True):
        zones = InOutZones(parse(text), mode=mode, config=cfg)
        sim = Simulation(cfg, init, device, zones=[zones], tuning=reproducible(device))
        if release:
            sim.neighbours.release()
        runs.append((sim, zones))
    (a, za), (b, zb) = runs
    assert a.neighbours.held == cfg.particles.nfixed > 0 and b.neighbours.held == 0
    for k in range(150):
        a.step()
        b.step()
        if k == 99:
            assert len(a.snapshot().excluded) == len(b.snapshot().excluded)
    assert za.flows[0].totals[1] > 0 and a.state.n == b.state.n
    for name in ("idp", "code", "pos", "velrho", "velrho_m1"):
        np.testing.assert_array_equal(a.state.download(name), b.state.download(name), err_msg=name)
    np.testing.assert_array_equal(a.neighbours.begin.numpy(), b.neighbours.begin.numpy())
