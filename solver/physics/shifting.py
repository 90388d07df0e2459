"""Standard particle shifting (sph-core.md 7.1): modes 1 NoBound, 2 NoFixed, 3 Full.

During the force loop each fluid particle sums gradC = sum V_b gradW and divr = -sum V_b r_ab.gradW;
``wall_rule`` says what a fixed-wall neighbour does ("cancel": shifting of the particle is dropped, "include": it
contributes to both sums). ``displacement`` turns the sums into ds = U gradC, U = A h |v| dt (free-surface factor
with TFS > 0), each component clamped to +-0.1 dp with its sign kept.
"""

# no `from __future__ import annotations`: Warp resolves struct annotations of @wp.func at definition time
from dataclasses import dataclass

import warp as wp


@wp.struct
class ShiftParams:
    """Runtime scalars: A (ShiftCoef), TFS (ShiftTFS), h [m], 0.1 dp [m], dimension as float."""

    coef: float
    tfs: float
    h: float
    maxds: float
    dim: float


@wp.func
def shift_displacement(gradc: wp.vec3, divr: float, vel: wp.vec3, dt: float, p: ShiftParams) -> wp.vec3:
    """ds = U gradC, U = A h |v| dt, times (divr - TFS)/(dim - TFS) (0 below TFS) when TFS > 0; clamp +-0.1 dp."""
    u = p.coef * p.h * wp.length(vel) * dt
    if p.tfs > 0.0:
        if divr < p.tfs:
            u = 0.0
        else:
            u = u * (divr - p.tfs) / (p.dim - p.tfs)
    ds = u * gradc
    return wp.vec3(wp.clamp(ds[0], -p.maxds, p.maxds), wp.clamp(ds[1], -p.maxds, p.maxds),
                   wp.clamp(ds[2], -p.maxds, p.maxds))


def _fill(p: ShiftParams, coef: float, tfs: float, h: float, dp: float, dim: int) -> None:
    p.coef = float(coef)
    p.tfs = float(tfs)
    p.h = float(h)
    p.maxds = float(0.1 * dp)
    p.dim = float(dim)


class NoShifting:
    """``Shifting`` = 0: null object."""

    name = "none"
    xml = 0
    enabled = False
    Params = ShiftParams
    displacement = shift_displacement
    fill = staticmethod(_fill)
    wall_rule = "skip"


class ShiftNoBound:
    """``Shifting`` = 1: any fixed/moving boundary (or floating) neighbour cancels the particle's shifting."""

    name = "nobound"
    xml = 1
    enabled = True
    Params = ShiftParams
    displacement = shift_displacement
    fill = staticmethod(_fill)
    wall_rule = "cancel"


class ShiftNoFixed:
    """``Shifting`` = 2: a fixed boundary neighbour cancels (moving walls would contribute; not supported yet)."""

    name = "nofixed"
    xml = 2
    enabled = True
    Params = ShiftParams
    displacement = shift_displacement
    fill = staticmethod(_fill)
    wall_rule = "cancel"


class ShiftFull:
    """``Shifting`` = 3: boundaries contribute to gradC and divr; nothing cancels."""

    name = "full"
    xml = 3
    enabled = True
    Params = ShiftParams
    displacement = shift_displacement
    fill = staticmethod(_fill)
    wall_rule = "include"


#: XML ``Shifting`` value -> option class (4, advanced shifting, is rejected by config as "not supported yet")
SHIFTING = {0: NoShifting, 1: ShiftNoBound, 2: ShiftNoFixed, 3: ShiftFull}


@dataclass(frozen=True)
class ConfinedShifting:
    """A zone's request for shifting in a run that has none of its own: the option class, ShiftCoef and ShiftTFS
    to use, and the boxes (lo, hi) [m] outside which the fluid is not shifted (the shifting pass confines it)."""

    option: type
    coef: float
    tfs: float
    boxes: list
