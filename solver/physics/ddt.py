"""Density diffusion terms (sph-core.md 3.2): none, Molteni & Colagrossi (2009), Fourtakas et al. (2019).

Static members used by the force pass:

* ``pair(dz, r2, ore2, vfac, rhoa, rhob, p) -> float``: the summand of D_a for a fluid neighbour (before the factor
  delta*2h*c0, applied once after the loop by ``scale``); ``dz = z_a - z_b``, ``ore2 = 1/(r^2 + eta2)`` and
  ``vfac = V_b F`` (both shared with the other pair terms).
* ``wall_rule(wall_kind)``: "cancel" (a wall neighbour drops the whole D_a of the particle), "skip" (no term) or
  "include", from the 5.4 table (DBC: DDT 1 and 2 cancel, DDT 3 skips).
"""

# no `from __future__ import annotations`: Warp resolves struct annotations of @wp.func at definition time
import warp as wp


@wp.struct
class DdtParams:
    """Runtime scalars: coef = delta*2h*c0 [m^2/s], eta2 [m^2], rho0, DDTgz = rho0 |g_z| / B [1/m], 1/gamma."""

    coef: float
    eta2: float
    rho0: float
    ddtgz: float
    ogamma: float


@wp.func
def molteni_pair(dz: float, r2: float, ore2: float, vfac: float, rhoa: float, rhob: float, p: DdtParams) -> float:
    """(rho_a - rho_b) V_b F r^2/(r^2 + eta2) (Molteni & Colagrossi 2009)."""
    return (rhoa - rhob) * vfac * (r2 * ore2)


@wp.func
def fourtakas_pair(dz: float, r2: float, ore2: float, vfac: float, rhoa: float, rhob: float, p: DdtParams) -> float:
    """-[(rho_b - rho_a) - rhoH_ab] V_b F r^2/(r^2+eta2), rhoH = rho0((1 + DDTgz dz)^(1/gamma) - 1)."""
    rhoh = p.rho0 * (wp.pow(1.0 + p.ddtgz * dz, p.ogamma) - 1.0)
    return -((rhob - rhoa) - rhoh) * vfac * (r2 * ore2)


def _fill(p: DdtParams, delta: float, h: float, cs0: float, rho0: float, gz: float, b: float, gamma: float) -> None:
    p.coef = float(delta * 2.0 * h * cs0)
    p.eta2 = float((0.1 * h) ** 2)
    p.rho0 = float(rho0)
    p.ddtgz = float(rho0 * abs(gz) / b)
    p.ogamma = float(1.0 / gamma)


class NoDdt:
    """No density diffusion (``DensityDT`` = 0); null object, compiled out."""

    name = "none"
    xml = 0
    enabled = False
    Params = DdtParams
    pair = molteni_pair
    fill = staticmethod(_fill)

    @staticmethod
    def wall_rule(wall_kind: str) -> str:
        """No term at all."""
        return "skip"


class Molteni:
    """DDT = 1."""

    name = "molteni"
    xml = 1
    enabled = True
    Params = DdtParams
    pair = molteni_pair
    fill = staticmethod(_fill)

    @staticmethod
    def wall_rule(wall_kind: str) -> str:
        """DBC walls cancel D_a; mDBC walls are included."""
        return {"dbc": "cancel", "mdbc": "include"}[wall_kind]


class Fourtakas:
    """DDT = 2 (hydrostatic part removed; walls cancel)."""

    name = "fourtakas"
    xml = 2
    enabled = True
    Params = DdtParams
    pair = fourtakas_pair
    fill = staticmethod(_fill)

    @staticmethod
    def wall_rule(wall_kind: str) -> str:
        """DBC and mDBC walls cancel D_a."""
        return "cancel"


class FourtakasFull:
    """DDT = 3 (as 2, but wall neighbours are skipped instead of cancelling)."""

    name = "fourtakas_full"
    xml = 3
    enabled = True
    Params = DdtParams
    pair = fourtakas_pair
    fill = staticmethod(_fill)

    @staticmethod
    def wall_rule(wall_kind: str) -> str:
        """Wall pairs contribute nothing."""
        return "skip"


#: XML ``DensityDT`` value -> option class
DDT = {0: NoDdt, 1: Molteni, 2: Fourtakas, 3: FourtakasFull}
