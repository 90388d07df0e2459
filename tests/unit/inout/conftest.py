"""Fixtures of the inout unit tests: a minimal stand-in for solver.run.Simulation.

``FakeSim`` holds a real ParticleState and a config with the fields InOutZones reads; its ``step`` moves ordinary
fluid ballistically (x += v dt), calls the zone hooks and drops excluded particles as the core's sort does. This
isolates the zone logic (conveyor, classification, accounting) from the SPH forces.
"""

# no `from __future__ import annotations`: the Warp kernel below needs real annotations
from types import SimpleNamespace

import numpy as np
import pytest
import warp as wp
from lxml import etree

from formats.inoutxml import parse_inout
from solver.physics.smoothing import Wendland
from solver.state import ParticleState, make_code


@wp.kernel
def drift(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32), n: int,
          dt: float):
    """Ballistic motion of ordinary fluid (no zone, not excluded)."""
    i = wp.tid()
    if i >= n:
        return
    c = code[i]
    if (c & wp.uint32(0xFF00)) != wp.uint32(0) or (c & wp.uint32(0xC)) != wp.uint32(0):
        return
    if (c & wp.uint32(3)) != wp.uint32(3):
        return
    v = velrho[i]
    pos[i] = pos[i] + wp.vec3d(wp.float64(v[0]), wp.float64(v[1]), wp.float64(v[2])) * wp.float64(dt)


class FakeSim:
    """State + config + the hook calls of a time loop, without SPH forces."""

    def __init__(self, pos, vel, ptype, dp=0.01, dim=2, device="cpu", capacity=None, time_out=0.1, rho=1000.0):
        n = len(pos)
        h = 2 * dp if dim == 2 else 1.5 * dp
        self.config = SimpleNamespace(
            constants=SimpleNamespace(dim=dim, dp=dp, rho0=1000.0, massfluid=1000 * dp**dim, h=h,
                                      gravity=(0, 0, -9.81), b=1000 * 20**2 / 7, gamma=7.0, posy2d=0.0),
            smoothing=Wendland, time_out=time_out, domain=None)
        self.state = ParticleState(capacity or max(4 * n, 1000), {"verlet"}, device)
        st = self.state
        st.n = n
        if n:
            st.upload("pos", np.asarray(pos, np.float64))
            vr = np.zeros((n, 4), np.float32)
            vr[:, :3] = vel
            vr[:, 3] = rho
            st.upload("velrho", vr)
            st.upload("code", make_code(np.asarray(ptype)).astype(np.uint32))
            st.upload("idp", np.arange(n, dtype=np.uint32))
        self.ctl_f = wp.zeros(10, dtype=wp.float64, device=device)

    @property
    def time(self):
        return float(self.ctl_f.numpy()[0])

    def grow_capacity(self, cap):
        old = self.state
        new = ParticleState(cap, old.options - {"always"}, old.device)
        new.n = old.n
        for f in old.fields:
            if f.sorted:
                wp.copy(getattr(new, f.name), getattr(old, f.name), count=old.n)
        self.state = new

    def sort(self):
        """The core re-sorts after the zone hook: here, drop the excluded particles."""
        self.compact()

    def compact(self):
        """Drop excluded and dead (deleted by a zone) particles (what the core's sort and snapshot do)."""
        st = self.state
        code = st.download("code")
        keep = np.nonzero(((code & 0xC) == 0) & ((code & 0x40) == 0))[0]
        arrays = {f.name: st.download(f.name)[keep] for f in st.fields if f.sorted}
        for name, a in arrays.items():
            if len(a):
                st.upload(name, a)
        st.n = len(keep)

    def step(self, zones, dt):
        zones.before_step(self, dt)
        st = self.state
        wp.launch(drift, dim=max(st.n, 1), inputs=[st.pos, st.velrho, st.code, st.n, dt], device=st.device)
        cf = self.ctl_f.numpy()
        cf[0] += dt
        self.ctl_f.assign(cf)
        zones.after_step(self, self.ctl_f[1:2])
        self.compact()

    def arrays(self):
        st = self.state
        return st.download("pos"), st.download("velrho"), st.download("code"), st.download("idp")


@pytest.fixture
def fake_sim():
    """The FakeSim class."""
    return FakeSim


def inout_def(text: str, dim: int = 2, **kw):
    """Parse an ``<inout>`` text."""
    return parse_inout(etree.fromstring(text.encode()), "Case.xml", dim, **kw)


@pytest.fixture
def parse_def():
    """Function parsing an ``<inout>`` text (dim, keyword arguments of parse_inout)."""
    return inout_def
