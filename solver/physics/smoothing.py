"""Smoothing kernels (DualSPHysics 5.4 constants, sph-core.md section 1): Wendland C2 and the cubic spline.

Each class plays the "smoothing" role: ``name``/``xml`` as spelled in Case.xml (``Kernel`` 2 / 1), a ``Params``
struct filled on the host by ``fill(params, h, dim)``, and static ``@wp.func`` members ``w(r, p)`` and
``fac(r, p)`` (F = (1/r) dW/dr, so grad_a W_ab = F r_ab) plus ``tensile`` for the cubic tensile correction.
None of the functions tests the support; the caller accepts pairs with r^2 <= (2h)^2, and r^2 >= 1e-18 unless
``finite_at_zero`` (F(0) finite: the force pass then keeps the self-pair, whose every term is 0, and saves the test).
"""

# no `from __future__ import annotations`: Warp resolves struct annotations of @wp.func at definition time
import math

import warp as wp


@wp.struct
class WendlandParams:
    """Wendland C2 constants: h [m], half_ih = 1/(2h) (the pair loop multiplies, a division per pair costs a
    special-function op on the GPU), awen (aD) and bwen (bD = -5 aD / h^2), DualSPHysics's truncated literals."""

    h: float
    half_ih: float
    awen: float
    bwen: float


@wp.func
def wendland_w(r: float, p: WendlandParams) -> float:
    """W = aD (1 - q/2)^4 (2q + 1), q = r/h (Wendland 1995). Safe at r = 0."""
    q = r / p.h
    wq = 1.0 - 0.5 * q
    wq2 = wq * wq
    return p.awen * (2.0 * q + 1.0) * wq2 * wq2


@wp.func
def wendland_fac(r: float, p: WendlandParams) -> float:
    """F = bD (1 - q/2)^3 (finite at r = 0, so a self-pair is safe but contributes r_ab = 0)."""
    wq = 1.0 - r * p.half_ih
    return p.bwen * wq * wq * wq


@wp.func
def wendland_tensile(r: float, pa: float, rhoa: float, pb: float, rhob: float, p: WendlandParams) -> float:
    """No tensile correction with the Wendland kernel (returns 0)."""
    return 0.0


class Wendland:
    """Wendland C2 quintic kernel (default, ``Kernel`` = 2)."""

    name = "wendland"
    xml = 2
    enabled = True
    has_tensile = False
    finite_at_zero = True
    Params = WendlandParams
    w = wendland_w
    fac = wendland_fac
    tensile = wendland_tensile

    @staticmethod
    def fill(p: WendlandParams, h: float, dim: int) -> None:
        """Fill the truncated DualSPHysics constants (0.557/h^2, -2.7852/h^4 in 2D; 0.41778/h^3, -2.08891/h^5)."""
        p.h = float(h)
        p.half_ih = float(0.5 / h)
        if dim == 2:
            p.awen = float(0.557 / (h * h))
            p.bwen = float(-2.7852 / (h**4))
        else:
            p.awen = float(0.41778 / (h**3))
            p.bwen = float(-2.08891 / (h**5))


@wp.struct
class CubicParams:
    """Cubic spline constants: h [m], a2 = a1/h^dim, aa = a1/h^(dim+1), wdp = W(q=2/3) for the tensile term."""

    h: float
    a2: float
    aa: float
    wdp: float


@wp.func
def cubic_w(r: float, p: CubicParams) -> float:
    """Monaghan & Lattanzio (1985) cubic spline; inner branch for r <= h. Safe at r = 0."""
    q = r / p.h
    if r > p.h:
        wq = 2.0 - q
        return 0.25 * p.a2 * wq * wq * wq
    return p.a2 * (1.0 - 1.5 * q * q + 0.75 * q * q * q)


@wp.func
def cubic_fac(r: float, p: CubicParams) -> float:
    """F = (1/r) dW/dr; divides by r, so never call it for a self-pair (r = 0)."""
    q = r / p.h
    if r > p.h:
        wq = 2.0 - q
        return -0.75 * p.aa * wq * wq / r
    return p.aa * (-3.0 * q + 2.25 * q * q) / r


@wp.func
def cubic_tensile(r: float, pa: float, rhoa: float, pb: float, rhob: float, p: CubicParams) -> float:
    """Monaghan (2000) tensile term T_ab = (W/W_dp)^4 (R_a + R_b), R = 0.01 p/rho^2 (p > 0) or -0.2 p/rho^2."""
    f = cubic_w(r, p) / p.wdp
    f = f * f
    f = f * f
    ra = 0.0
    if pa > 0.0:
        ra = 0.01 * pa / (rhoa * rhoa)
    else:
        ra = -0.2 * pa / (rhoa * rhoa)
    rb = 0.0
    if pb > 0.0:
        rb = 0.01 * pb / (rhob * rhob)
    else:
        rb = -0.2 * pb / (rhob * rhob)
    return f * (ra + rb)


class Cubic:
    """Cubic spline with tensile correction (``Kernel`` = 1)."""

    name = "cubic"
    xml = 1
    enabled = True
    has_tensile = True
    finite_at_zero = False
    Params = CubicParams
    w = cubic_w
    fac = cubic_fac
    tensile = cubic_tensile

    @staticmethod
    def fill(p: CubicParams, h: float, dim: int) -> None:
        """Fill a1 = 10/(7 pi) (2D) or 1/pi (3D) scaled by h; W_dp = (5/9) a2 (q = 2/3, i.e. h/dp = 1.5)."""
        a1 = 10.0 / (7.0 * math.pi) if dim == 2 else 1.0 / math.pi
        p.h = float(h)
        p.a2 = float(a1 / h**dim)
        p.aa = float(a1 / h ** (dim + 1))
        p.wdp = float(a1 / h**dim * (1.0 - 1.5 * (2.0 / 3.0) ** 2 + 0.75 * (2.0 / 3.0) ** 3))


#: XML ``Kernel`` value -> option class
SMOOTHING = {1: Cubic, 2: Wendland}
