"""gencase.constants against GenCase 5.4's check values (bi4-format.md C.4) and its Case.bi4 densities (C.5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formats.casexml import constants_element
from formats.errors import CaseError
from gencase.constants import AutoValue, ConstantsDef, compute_constants, initial_density

DAMBREAK = ConstantsDef(gravity=(0.0, 0.0, -9.81), rhop0=1000.0, gamma=7.0, coefsound=20.0, cflnumber=0.2, coefh=1.0)


def test_3d_dambreak_check_values() -> None:
    """3-D DamBreak (dp 0.0085, fluid z 0.0095..0.2985): the exact doubles GenCase stores in Case.bi4."""
    z = np.array([0.009500000000000001, 0.29850000000000004])
    c = compute_constants(DAMBREAK, 0.0085, False, 0.0, z)
    assert c.h == 0.014722431864335458
    assert c.b == 162005.14285714287
    assert c.massbound == c.massfluid == 0.0006141250000000001
    assert c.hswl == pytest.approx(0.289, abs=1e-15)
    assert f"{c.speedsystem:g}" == "1.68377" and f"{c.speedsound:g}" == "33.6755" and f"{c.cs_min:g}" == "16.8377"
    assert (c.coefh, round(c.hdp, 6)) == (1.0, 1.732051)
    text = {e.tag: e.get("value") for e in constants_element(c.to_casexml())}
    assert (text["h"], text["b"], text["massfluid"]) == ("0.014722431864", "162005.14286", "0.000614125")


def test_2d_dambreak_check_values() -> None:
    """2-D DamBreak (dp 0.01, hswl 1.99): h uses sqrt(2), masses dp^2."""
    c = compute_constants(DAMBREAK, 0.01, True, 0.0, np.array([0.01, 2.0]))
    assert c.h == 0.01414213562373095
    assert c.b == 1115537.142857143
    assert c.massfluid == 0.1
    assert f"{c.speedsystem:g}" == "4.41836"
    text = {e.tag: e.get("value") for e in constants_element(c.to_casexml())}
    assert (text["h"], text["b"], text["data2dposy"]) == ("0.014142135624", "1115537.1429", "0")


def test_hdp_fixed_values_and_speed_of_sound_floor() -> None:
    """hdp gives h = hdp*dp; auto=false entries replace the computed ones; cs0 >= 10 sqrt(g hswl)."""
    d = ConstantsDef(gravity=(0.0, 0.0, -9.81), rhop0=1000.0, gamma=7.0, coefsound=5.0, cflnumber=0.2, hdp=2.0)
    c = compute_constants(d, 0.01, False, 0.0, np.array([0.0, 1.0]))
    assert c.h == pytest.approx(0.02, rel=1e-15)
    assert c.speedsound == pytest.approx(10 * math.sqrt(9.81))  # coefsound 5 < 10: the floor wins
    fixed = ConstantsDef(gravity=(0.0, 0.0, -9.81), rhop0=1000.0, gamma=7.0, coefsound=20.0, cflnumber=0.2,
                         coefh=1.0, hswl=AutoValue(0.5, False), speedsound=AutoValue(30.0, False),
                         massfluid=AutoValue(0.2, False), h=AutoValue(0.05, False))
    c = compute_constants(fixed, 0.01, False, 0.0, np.array([0.0, 1.0]))
    assert (c.hswl, c.speedsound, c.massfluid, c.h) == (0.5, 30.0, 0.2, 0.05)
    assert c.b == pytest.approx(30.0**2 * 1000 / 7)
    assert c.massbound == pytest.approx(1000 * 0.01**3)


def test_no_fluid_is_an_error() -> None:
    """Without fluid hswl = 0 gives B = 0, which the solver refuses: say so at generation time."""
    with pytest.raises(CaseError, match="constant b"):
        compute_constants(DAMBREAK, 0.01, False, 0.0, np.zeros(0))


def test_density_matches_gencase_bi4(gc_vector) -> None:
    """rhopgradient 2 reproduces every float32 density of GenCase's Case.bi4 exactly (both reference cases)."""
    nb = int(gc_vector.info.case_nfixed)
    pos = gc_vector.part.pos
    is_fluid = np.arange(len(pos)) >= nb
    d2 = gc_vector.info.data2d
    c = compute_constants(DAMBREAK, gc_vector.info.dp, d2, 0.0, pos[is_fluid, 2])
    assert c.b == gc_vector.info.b and c.h == gc_vector.info.h
    rho = initial_density(pos, is_fluid, c, gc_vector.info.dp)
    assert rho.dtype == np.float32
    np.testing.assert_array_equal(rho, gc_vector.part.rhop)


def test_density_modes_on_a_stepped_surface() -> None:
    """Mode 1: rhop0; mode 3: depth below the highest fluid particle; mode 2: below the top of each column."""
    dp = 0.1
    x = np.repeat([0.0, 0.1], [3, 2])
    z = np.array([0.0, 0.1, 0.2, 0.0, 0.1])
    pos = np.stack([x, np.zeros(5), z], axis=1)
    fluid = np.ones(5, dtype=bool)
    base = compute_constants(DAMBREAK, dp, False, 0.0, z)

    def rho(depth: np.ndarray) -> np.ndarray:
        return (1000 * (1 + 1000 * 9.81 * depth / base.b) ** (1 / 7)).astype(np.float32)

    for mode, depth in ((1, None), (2, np.array([0.2, 0.1, 0.0, 0.1, 0.0])), (3, 0.2 - z)):
        c = compute_constants(ConstantsDef(**{**DAMBREAK.__dict__, "rhopgradient": mode}), dp, False, 0.0, z)
        got = initial_density(pos, fluid, c, dp)
        want = np.full(5, 1000.0, np.float32) if depth is None else rho(depth)
        np.testing.assert_array_equal(got, want)
    bound_only = initial_density(pos, np.zeros(5, dtype=bool), base, dp)
    np.testing.assert_array_equal(bound_only, np.full(5, 1000.0, np.float32))
