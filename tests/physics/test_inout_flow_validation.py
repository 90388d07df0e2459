"""Delivered flow of inlet/outlet zones, long versions (marker slow): the tolerances of the inout issue.

Measures are independent of the zones' own counters (inout.md 4.5): signed crossings of a control plane 4h
downstream of the inlet plane (exact counts by particle id; flow = least-squares slope of the cumulative count,
which averages the phase of particles crossing in columns) and the global mass balance (growth of the ordinary
fluid particle count). CI-sized versions: tests/unit/inout/test_inout_flow.py and test_inout_runtime.py.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "unit" / "inout"))

from inout_cases import circle_zone_text, duct, jet_tank_3d, parse, parse3, pipe_tank, zone_text

from solver.inout import DeliverOptions, InOutZones
from solver.inout_measure import ControlPlane, FluidCounter
from solver.run import Simulation

pytestmark = pytest.mark.slow
DP = 0.01
#: where the measured numbers are appended (one JSON line per run, for docs/INOUT.md): $INOUT_RECORD, if set
RECORD = os.environ.get("INOUT_RECORD")


def _record(**kw) -> None:
    if not RECORD:
        return
    try:
        with open(RECORD, "a") as fh:
            fh.write(json.dumps(kw) + "\n")
    except OSError:
        pass


def _plane(x: float, zmax: float) -> ControlPlane:
    return ControlPlane((x, 0, 0), (1, 0, 0), (x - 0.03, -1, -1), (x + 0.03, 1, zmax), max_id=400000)


def test_duct_delivered_flow_and_balance(device):
    """(a) 2-D duct (0.1 m, 10 particles across), velocity inlet 0.5 m/s -> outlet, deliver mode, 2 s.

    After the spin-up (one transit, 1 s), over [1, 2] s: the zone's net release (released - returned, counted
    exactly) within 1 % of U H; the control plane 4h downstream of the inlet plus the growth of the fluid between the
    inlet and the plane within 1 % (what passed the plane and what stayed before it: nothing lost on the way); the
    plane alone within 2 %, since its ~60 upstream particles pass in columns of 10 whose phase against the plane
    moves its least-squares rate by about half a percent (18025fb: plane 0.9943, zone 1.0001; a rounding-level
    change of the force pass, 51d0587, moved the plane to 0.9896 and the zone to 1.00001); in - out - dN between
    two control planes within 0.5 % of the inflow (exact counts).
    """
    u, tmax = 0.5, 2.0
    cfg, init, g = duct(dp=DP, length=0.5, u=u, params={"TimeMax": str(tmax), "TimeOut": "0.1"})
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, f'<velocity v="{u}"/>')
            + zone_text(g["xout"], g["z0"], g["z1"], -1, f'<velocity v="{-u}"/>', treat=1, rhop=2))
    zones = InOutZones(parse(text), mode="deliver", config=cfg)
    h = cfg.constants.h
    x_in, x_out = 0.5 * DP + 4 * h, g["xout"] - 0.5 * DP - 4 * h
    cp_in, cp_out = _plane(x_in, 1.0), _plane(x_out, 1.0)
    between = FluidCounter(1, lo=(x_in, -1, -1), hi=(x_out, 1, 1))
    upstream = FluidCounter(1, lo=(-1, -1, -1), hi=(x_in, 1, 1))  # between the inlet and the first plane
    released: list[tuple[float, int]] = []
    sim = Simulation(cfg, init, device, zones=[zones, cp_in, cp_out, between, upstream])
    sim.run(on_part=lambda s: released.append((float(s.time), zones.flows[0].net)))
    q = u * g["height"]
    q_cp = cp_in.flow(1.0, tmax, DP * DP)
    q_stored = upstream.rate(1.0, tmax) * DP * DP
    tr, nr = (np.asarray(v, float) for v in zip(*released, strict=True))
    m = (tr >= 1.0) & (tr <= tmax)
    q_zone = float(np.polyfit(tr[m], nr[m], 1)[0]) * DP * DP
    t = np.asarray(between.times)
    i0 = int(np.searchsorted(t, 1.0))
    d_in = cp_in.crossed(t[-1]) - cp_in.crossed(t[i0])
    d_out = cp_out.crossed(t[-1]) - cp_out.crossed(t[i0])
    d_n = between.counts[-1] - between.counts[i0]
    _record(test="duct", device=device, mode="deliver", q_ratio=q_cp / q, q_zone_ratio=q_zone / q,
            q_plane_stored_ratio=(q_cp + q_stored) / q, balance=(d_in - d_out - d_n) / d_in)
    assert abs(q_zone / q - 1.0) < 0.01, f"released {q_zone:.6g}, imposed {q:.6g}"
    assert abs((q_cp + q_stored) / q - 1.0) < 0.01, f"plane {q_cp:.6g} + stored {q_stored:.6g}, imposed {q:.6g}"
    assert abs(q_cp / q - 1.0) < 0.02, f"delivered {q_cp:.6g}, imposed {q:.6g}"
    assert abs(d_in - d_out - d_n) <= 0.005 * d_in


def _pipe_tank_run(device, mode, treat, rhop, tmax):
    cfg, init, g = pipe_tank(dp=DP, u=0.5, tank_h=0.7, params={"TimeMax": str(tmax), "TimeOut": "0.1"})
    q_lps = 0.5 * (g["z1"] - g["z0"] + DP) / 1e-2
    text = zone_text(g["xin"], g["z0"], g["z1"], 1,
                     f'<flowvelocity active="true" units="l/s"/><velocity v="{q_lps!r}"/>', treat=treat, rhop=rhop)
    zones = InOutZones(parse(text), mode=mode, config=cfg)
    h = cfg.constants.h
    cp = _plane(0.5 * DP + 4 * h, g["pipe_h"])
    fc = FluidCounter(5)
    sim = Simulation(cfg, init, device, zones=[zones, cp, fc])
    sim.run(on_part=lambda s: None)
    q = q_lps * 1e-2
    return (cp.flow(0.5, tmax, DP * DP) / q, fc.rate(0.5, tmax) * DP * DP / q, zones.flows[0])


def test_pipe_into_rising_tank_deliver_and_compat(device):
    """(b) back pressure: 2-D pipe (0.05 m) discharging 2.5 l/s (2-D litre) submerged 0.2 m into a tank with no exit
    below its top; the level rises ~8 cm/s, so the head at the pipe exit grows from 2 kPa (16 x 1/2 rho U^2).

    Deliver mode: delivered flow within 1 % of the imposed over [0.5, 4] s, both at the control plane and by the
    mass growth. The window is 3.5 s because the plane count (5-particle columns at dp 0.01) carries the tank's
    start-up sloshing: over [0.5, 2] s its slope scatters by about 2 % between runs whose mass growth agrees to
    0.1 %, over [0.5, 4] s it was measured at 0.9996 (mass 1.0003). Compatibility mode (DualSPHysics 5.4: p = 0
    buffer, remove fluid entering the inlet, the XML's recommendation) is recorded over [0.5, 2] s and must show
    the deficit (> 2 %) the project exists to remove.

    The tank is 0.7 m tall: the level reaches ~0.58 m at 4 s, and with a 0.6 m tank (domain top z = 0.586 m) the
    sloshing surface left the domain from 3.75 s on in some runs (excluded by position), which is an overflow of
    the test's tank, not a flow deficit of the inlet.
    """
    cp_d, mass_d, f_d = _pipe_tank_run(device, "deliver", 2, 0, 4.0)
    cp_c, mass_c, f_c = _pipe_tank_run(device, "compat", 2, 0, 2.0)
    _record(test="pipe_tank", device=device, deliver_cp=cp_d, deliver_mass=mass_d, compat_cp=cp_c, compat_mass=mass_c,
            compat_removed=int(f_c.totals[3]), deliver_returned=int(f_d.totals[2]))
    assert abs(cp_d - 1.0) < 0.01 and abs(mass_d - 1.0) < 0.01, f"deliver: plane {cp_d:.4f}, mass {mass_d:.4f}"
    assert mass_c < 0.98, f"compat delivered {mass_c:.4f} of the imposed flow (expected a deficit)"


def test_circle_flowvelocity_3d(device):
    """(c) flowvelocity 0.5 l/s through a 3-D circle zone (R = 25 mm, 25 points: N dp^2 is 27 % above pi R^2) into a
    tank: the fluid mass grows at rho0 Q within 2 % over [0.2, 1] s (deliver mode)."""
    tmax = 1.0
    cfg, init, g = jet_tank_3d(dp=DP, params={"TimeMax": str(tmax)})
    zones = InOutZones(parse3(circle_zone_text(g["center"], g["radius"], 0.5)), mode="deliver", config=cfg)
    fc = FluidCounter(5)
    sim = Simulation(cfg, init, device, zones=[zones, fc])
    sim.run(on_part=lambda s: None)
    ratio = fc.rate(0.2, tmax) * DP**3 / 0.5e-3
    _record(test="circle3d", device=device, mass=ratio)
    assert abs(ratio - 1.0) < 0.02


def test_velocity_series_followed(device):
    """(f) a velocitytimes series (0.25 -> 0.5 m/s ramp over [0, 0.5] s, then constant) is followed: the flow at the
    control plane over [0.8, 1.5] s is within 1.5 % of 0.5 H, and over [0.3, 0.5] s it lies between the ramp
    values (the fluid responds to the buffer within the time the flow needs to cross 4h)."""
    tmax = 1.5
    cfg, init, g = duct(dp=DP, length=0.4, u=0.25, params={"TimeMax": str(tmax), "TimeOut": "0.1"})
    series = '<velocitytimes><timevalue time="0" v="0.25"/><timevalue time="0.5" v="0.5"/></velocitytimes>'
    text = (zone_text(g["xin"], g["z0"], g["z1"], 1, series).replace('mode="0"', 'mode="1"', 1)
            + zone_text(g["xout"], g["z0"], g["z1"], -1, '<velocity v="-0.5"/>', treat=1, rhop=2))
    zones = InOutZones(parse(text), mode="deliver", config=cfg)
    h = cfg.constants.h
    cp = _plane(0.5 * DP + 4 * h, 1.0)
    sim = Simulation(cfg, init, device, zones=[zones, cp])
    sim.run(on_part=lambda s: None)
    H = g["height"]
    late = cp.flow(0.8, tmax, DP * DP) / (0.5 * H)
    ramp = cp.flow(0.3, 0.5, DP * DP) / H
    _record(test="velocity_series", device=device, late=late, ramp=ramp)
    assert abs(late - 1.0) < 0.015
    assert 0.25 * 1.1 < ramp < 0.5


@pytest.mark.parametrize(("shifting", "release_shift"), [
    pytest.param("0", 0.0, marks=pytest.mark.xfail(strict=True, reason="known: with no shifting at all the speed noise "
                                                   "and the particle pairing next to an inlet grow with the back "
                                                   "pressure (docs/INOUT.md section 10)")),
    ("0", 10.0),  # the deliver-mode default: shifting only in the 10 dp after the inlet plane
    ("3", 0.0)])  # shifting everywhere
def test_inlet_region_stays_quiet_under_back_pressure(device, shifting, release_shift):
    """The rising tank of (b), deliver mode, 0-3 s, PARTs every 0.02 s, particles with -0.07 < x < 0.1 m (the buffer
    and the first 10 dp after the inlet plane).

    A quiet inlet keeps the largest speed there within 3 U (U = 0.5 m/s, the imposed mean) over [2.5, 3] s and has
    fewer than 2 pairs closer than 0.6 dp per PART on average (a lattice has none; a settled SPH fluid almost none).
    Measured 2026-12-13 (CPU): with no shifting at all 2.27 m/s and 10 pairs per PART (strict xfail); with the
    deliver mode's release shifting (the 10 dp after the plane) or with shifting everywhere (mode 3, ShiftCoef -2,
    ShiftTFS 1.5) the noise does not form.
    """
    cfg, init, g = pipe_tank(dp=DP, u=0.5, tank_h=0.7, params={"TimeMax": "3.0", "TimeOut": "0.02",
                                                               "Shifting": shifting, "ShiftCoef": "-2",
                                                               "ShiftTFS": "1.5"})
    q_lps = 0.5 * (g["z1"] - g["z0"] + DP) / 1e-2
    text = zone_text(g["xin"], g["z0"], g["z1"], 1,
                     f'<flowvelocity active="true" units="l/s"/><velocity v="{q_lps!r}"/>', treat=2, rhop=0)
    zones = InOutZones(parse(text), mode="deliver", config=cfg, options=DeliverOptions(release_shift=release_shift))
    sim = Simulation(cfg, init, device, zones=[zones])
    nb = cfg.particles.nfixed
    speeds, pairs = [], []

    def part(s) -> None:
        if s.time < 2.5:
            return
        x = s.pos[:, [0, 2]]
        sel = (s.idp >= nb) & (x[:, 0] > -0.07) & (x[:, 0] < 0.1)
        p = x[sel]
        d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1)) + np.eye(len(p))
        pairs.append(int(np.triu(d < 0.6 * DP).sum()))
        speeds.append(float(np.linalg.norm(s.vel[sel], axis=1).max()))

    sim.run(on_part=part)
    _record(test="inlet_noise", device=device, shifting=shifting, release_shift=release_shift, vmax=float(np.mean(speeds)), pairs=float(np.mean(pairs)))
    assert np.mean(speeds) <= 1.5, f"largest speed next to the inlet {np.mean(speeds):.2f} m/s (> 3 U)"
    assert np.mean(pairs) < 2.0, f"{np.mean(pairs):.1f} particle pairs closer than 0.6 dp per PART"
