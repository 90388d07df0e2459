"""gencase.particles: DualSPHysics id order (type, mk, then x, y, z), mk blocks, mk limits and <initials>."""

from __future__ import annotations

import numpy as np
import pytest

from formats.errors import CaseError
from gencase.definition import InitialOp
from gencase.particles import FIXED, FLUID, MOVING, MkConfig, apply_initials, build_particles


def test_order_matches_gencase_bi4(gc_vector) -> None:
    """Shuffled GenCase particles come back in exactly GenCase's id order with its blocks."""
    perm = np.random.default_rng(3).permutation(gc_vector.part.npok)
    ps = build_particles(gc_vector.part.pos[perm], gc_vector.is_fluid[perm], gc_vector.mktype[perm], MkConfig(240, 9))
    np.testing.assert_array_equal(ps.pos, gc_vector.part.pos)
    assert ps.count(FIXED) == gc_vector.info.case_nfixed and ps.count(FLUID) == gc_vector.info.case_nfluid


def test_blocks_moving_and_keys() -> None:
    """Blocks by type then mk; moving bodies get refmotion 0.. in mk order; node keys give the same order."""
    pos = np.array([[0.2, 0, 0], [0.1, 0, 0], [0.0, 0, 0.1], [0.0, 0, 0.0], [0.3, 0, 0], [0.3, 0, 0.1]])
    is_fluid = np.array([True, False, False, False, False, False])
    mktype = np.array([0, 5, 2, 2, 7, 5])
    ps = build_particles(pos, is_fluid, mktype, MkConfig(240, 9), moving=[7, 5])
    assert [(b.type_name, b.mktype, b.mk, b.begin, b.count, b.refmotion) for b in ps.blocks] == [
        ("fixed", 2, 12, 0, 2, -1), ("moving", 5, 15, 2, 2, 0), ("moving", 7, 17, 4, 1, 1), ("fluid", 0, 1, 5, 1, -1)]
    np.testing.assert_array_equal(ps.pos[:2], [[0, 0, 0], [0, 0, 0.1]])  # z fastest inside a block
    assert ps.ptype.tolist() == [FIXED, FIXED, MOVING, MOVING, MOVING, FLUID]
    keys = np.rint(pos[:, 0] * 10).astype(np.int64) * 10 + np.rint(pos[:, 2] * 10).astype(np.int64)
    ps2 = build_particles(pos, is_fluid, mktype, MkConfig(240, 9), moving=[7, 5], node_keys=keys)
    np.testing.assert_array_equal(ps.pos, ps2.pos)
    assert ps.idp.dtype == np.uint32 and ps.idp.tolist() == list(range(6))


def test_mk_limits_and_conflicts() -> None:
    pos = np.zeros((1, 3))
    with pytest.raises(CaseError, match=r"mkfluid 9 is outside 0..8"):
        build_particles(pos, [True], [9], MkConfig(240, 9))
    with pytest.raises(CaseError, match=r"mkbound 240 is outside"):
        build_particles(pos, [False], [240], MkConfig(240, 9))
    with pytest.raises(CaseError, match="both a moving"):
        build_particles(pos, [False], [1], MkConfig(240, 9), moving=[1], floating=[1])


def test_initials_velocity_density_move() -> None:
    pos = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    ps = build_particles(pos, [True, True, False], [0, 1, 0], MkConfig(240, 9))
    inf = np.full(3, np.inf)
    ops = [
        InitialOp("velocity", True, (0, 1), np.array([1.0, 0, 0]), -inf, np.array([1.5, np.inf, np.inf])),
        InitialOp("densityuniform", True, (1,), np.array([1001.5]), -inf, inf),
        InitialOp("move", False, (0,), np.array([0.0, 0, 0.5]), -inf, inf),
    ]
    ps.rhop[:] = 1000
    apply_initials(ps, ops, "move")
    apply_initials(ps, ops, "state")
    assert ps.pos[0].tolist() == [2.0, 0.0, 0.5]  # the boundary particle (id 0) moved
    assert ps.vel[:, 0].tolist() == [0.0, 1.0, 1.0]
    assert ps.rhop.tolist() == [1000.0, 1000.0, 1001.5]


def test_initial_velocity_profiles() -> None:
    """<velocity2> is linear and <velocity3> parabolic in z through the given (z, v) points, along <direction>."""
    z = np.linspace(0.0, 1.0, 5)
    pos = np.stack([np.zeros(5), np.zeros(5), z], axis=1)
    ps = build_particles(pos, np.ones(5, dtype=bool), np.zeros(5), MkConfig(240, 9))
    inf = np.full(3, np.inf)
    lin = InitialOp("velocity", True, (0,), np.array([1.0, 0, 0]), -inf, inf, profile=((0.0, 1.0), (1.0, 3.0)))
    apply_initials(ps, [lin], "state")
    np.testing.assert_allclose(ps.vel[:, 0], 1 + 2 * z, rtol=1e-6)
    par = InitialOp("velocity", True, (0,), np.array([0.0, 0, 1.0]), -inf, inf,
                    profile=((0.0, 0.0), (0.5, 1.0), (1.0, 0.0)))
    apply_initials(ps, [par], "state")
    np.testing.assert_allclose(ps.vel[:, 2], 4 * z * (1 - z), atol=1e-6)
    assert np.all(ps.vel[:, 0] == 0)
