"""Viscosity options (sph-core.md section 4): artificial (1), laminar + SPS (2), laminar (3), DualSPHysics 5.4.

Every class has the same static members so the force pass can call any of them through ``wp.static``:

* ``pair(dx, r2, ore2, dot, dvel, fac, rhoa, rhob, massb, visco, p) -> vec3``: viscous acceleration of a from
  neighbour b (``dvel = v_a - v_b``, ``dot = dvel . dx``, ``ore2 = 1/(r^2 + eta2)``, both shared with the other
  pair terms so that the pass divides once; ``fac`` = F(r), ``visco`` = Visco or Visco*ViscoBoundFactor chosen by
  the caller). With the Wendland kernel also called for the self-pair (r_ab = 0, dvel = 0: it must give 0).
* ``along_dx``: the viscous acceleration lies along r_ab (artificial viscosity); then the pass calls
  ``pair_dx(ore2, dot, rhoa, rhob, scale) -> float`` instead of ``pair``: the coefficient c of ``c F r_ab``, which
  the pass adds to the pressure term's coefficient (one vector product per pair for both), with the pair-independent
  factor ``scale = dx_scale(massb, visco, p)`` computed once per neighbour range.
* ``has_sps``: whether the SPS strain/stress members are used (``strain_pair``, ``tau``, ``stress_pair``).
"""

# no `from __future__ import annotations`: Warp resolves struct annotations of @wp.func at definition time
import math

import warp as wp

from ..state import vec6


@wp.struct
class ViscoParams:
    """Runtime scalars: h [m], c0 [m/s], eta2 [m^2], visco (alpha or nu [m^2/s]), visco_bound, SPS constants."""

    h: float
    cs0: float
    eta2: float
    visco: float
    visco_bound: float
    spssmag: float
    spsblin: float


@wp.func
def artificial_dx_scale(massb: float, visco: float, p: ViscoParams) -> float:
    """The pair-independent factor of :func:`artificial_pair_dx`: 2 alpha c0 h m_b."""
    return 2.0 * visco * p.cs0 * p.h * massb


@wp.func
def artificial_pair_dx(ore2: float, dot: float, rhoa: float, rhob: float, scale: float) -> float:
    """Monaghan (1992) as the coefficient c of the acceleration c F r_ab: only for approaching pairs,
    -m_b Pi_ab with Pi = -alpha c0 mu / rhobar, mu = h v.r/(r^2+eta2), 1/rhobar = 2/(rho_a + rho_b), i.e.
    scale v.r/(r^2+eta2) / (rho_a + rho_b) (``scale`` from :func:`artificial_dx_scale`); else 0."""
    if dot < 0.0:
        return scale * (dot * ore2) / (rhoa + rhob)
    return 0.0


@wp.func
def artificial_pair(dx: wp.vec3, r2: float, ore2: float, dot: float, dvel: wp.vec3, fac: float, rhoa: float,
                    rhob: float, massb: float, visco: float, p: ViscoParams) -> wp.vec3:
    """The artificial viscous acceleration as a vector (the common ``pair`` signature; the force pass uses
    :func:`artificial_pair_dx`)."""
    return (artificial_pair_dx(ore2, dot, rhoa, rhob, artificial_dx_scale(massb, visco, p)) * fac) * dx


@wp.func
def laminar_pair(dx: wp.vec3, r2: float, ore2: float, dot: float, dvel: wp.vec3, fac: float, rhoa: float,
                 rhob: float, massb: float, visco: float, p: ViscoParams) -> wp.vec3:
    """Lo & Shao (2002): m_b 4 nu (r.gradW) / ((rho_a + rho_b)(r^2 + eta2)) v_ab, every pair."""
    temp = massb * 4.0 * visco * fac * r2 * ore2 / (rhoa + rhob)
    return temp * dvel


@wp.func
def sps_strain_pair(dvel: wp.vec3, fr: wp.vec3, volb: float) -> vec6:
    """Velocity-gradient contribution V_b (v_b - v_a)_i (gradW)_j packed (xx, xy+yx, xz+zx, yy, yz+zy, zz)."""
    d = -dvel * volb
    return vec6(d[0] * fr[0], d[0] * fr[1] + d[1] * fr[0], d[0] * fr[2] + d[2] * fr[0],
                d[1] * fr[1], d[1] * fr[2] + d[2] * fr[1], d[2] * fr[2])


@wp.func
def sps_tau(g: vec6, rho: float, p: ViscoParams) -> vec6:
    """Dalrymple & Rogers (2006) SPS stress / rho^2 with the 5.4 constants (2/3 inside SpsSmag)."""
    xx = g[0]
    xy = g[1]
    xz = g[2]
    yy = g[3]
    yz = g[4]
    zz = g[5]
    prr = 2.0 * (xx * xx + yy * yy + zz * zz) + xy * xy + xz * xz + yz * yz
    nut = p.spssmag * wp.sqrt(prr)
    k = nut * (xx + yy + zz) + p.spsblin * prr
    orho = 1.0 / rho
    return vec6((2.0 * nut * xx - k) * orho, nut * xy * orho, nut * xz * orho,
                (2.0 * nut * yy - k) * orho, nut * yz * orho, (2.0 * nut * zz - k) * orho)


@wp.func
def sps_stress_pair(tau: vec6, fr: wp.vec3, massb: float) -> wp.vec3:
    """m_b (tau_a/rho_a^2 + tau_b/rho_b^2) . gradW, with ``tau`` the (already summed) pair stress."""
    return massb * wp.vec3(tau[0] * fr[0] + tau[1] * fr[1] + tau[2] * fr[2],
                           tau[1] * fr[0] + tau[3] * fr[1] + tau[4] * fr[2],
                           tau[2] * fr[0] + tau[4] * fr[1] + tau[5] * fr[2])


def _fill(p: ViscoParams, h: float, cs0: float, visco: float, bound_factor: float, dp: float, dim: int) -> None:
    p.h = float(h)
    p.cs0 = float(cs0)
    p.eta2 = float((0.1 * h) ** 2)
    p.visco = float(visco)
    p.visco_bound = float(visco * bound_factor)
    dsps = dp / math.sqrt(dim)
    p.spssmag = float((2.0 / 3.0) * (0.12 * dsps) ** 2)
    p.spsblin = float((2.0 / 3.0) * 0.0066 * dsps * dsps)


class Artificial:
    """Artificial viscosity (``ViscoTreatment`` = 1), alpha = Visco."""

    name = "artificial"
    xml = 1
    enabled = True
    has_sps = False
    along_dx = True
    Params = ViscoParams
    pair = artificial_pair
    pair_dx = artificial_pair_dx
    dx_scale = artificial_dx_scale
    fill = staticmethod(_fill)


class Laminar:
    """Laminar viscosity only (``ViscoTreatment`` = 3, new in 5.3/5.4), nu = Visco."""

    name = "laminar"
    xml = 3
    enabled = True
    has_sps = False
    along_dx = False
    Params = ViscoParams
    pair = laminar_pair
    fill = staticmethod(_fill)


class LaminarSps:
    """Laminar viscosity + SPS turbulence (``ViscoTreatment`` = 2), one-interaction lag of tau."""

    name = "laminar+sps"
    xml = 2
    enabled = True
    has_sps = True
    along_dx = False
    Params = ViscoParams
    pair = laminar_pair
    strain_pair = sps_strain_pair
    tau = sps_tau
    stress_pair = sps_stress_pair
    fill = staticmethod(_fill)


#: XML ``ViscoTreatment`` value -> option class
VISCOSITY = {1: Artificial, 2: LaminarSps, 3: Laminar}
