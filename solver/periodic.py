"""Real simulation domain and periodic axes from the particles and ``<simulationdomain>`` (case-xml.md 5.2, sph-core.md
8.1 and 10).

Default limits are the particle bounding box enlarged by 0.05 h (non-periodic axes) or dp/2 (periodic axes, so the
period is the particle extent + dp); ``<simulationdomain>`` then grows non-periodic axes (percent of the default
size first, then metres, then fixed values); 2-D ignores y. Leaving the real domain on a non-periodic axis excludes a
particle; periodic axes wrap.
"""

from __future__ import annotations

import numpy as np

from formats.arrays import column_bounds
from formats.errors import CaseError

from .config import SolverConfig

BORDER_MAP = 0.05  # times h


def default_limits(config: SolverConfig, pmin: np.ndarray, pmax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The default domain around particle limits: 0.05 h beyond them (dp/2 on periodic axes), float64 (3,)."""
    c = config.constants
    border = np.where(config.periodic.axes, 0.5 * c.dp, BORDER_MAP * c.h)
    return np.asarray(pmin, np.float64) - border, np.asarray(pmax, np.float64) + border


def resolve_domain(config: SolverConfig, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (dmin, dmax) float64 (3,) of the real domain for particle positions ``pos`` (N, 3)."""
    c = config.constants
    pmin, pmax = column_bounds(np.asarray(pos, dtype=np.float64))
    per = config.periodic.axes
    dmin, dmax = default_limits(config, pmin, pmax)
    for ax in range(3):
        if per[ax] or (c.dim == 2 and ax == 1):
            continue
        lo, hi = config.domain.posmin[ax], config.domain.posmax[ax]
        size = dmax[ax] - dmin[ax]
        new_min, new_max = dmin[ax], dmax[ax]
        if lo.fixed is not None:
            new_min = lo.fixed
        else:
            new_min -= size * lo.value / 100.0 if lo.percent else lo.value
        if hi.fixed is not None:
            new_max = hi.fixed
        else:
            new_max += size * hi.value / 100.0 if hi.percent else hi.value
        if new_min > pmin[ax] or new_max < pmax[ax]:
            raise CaseError(f"<simulationdomain> on axis {'xyz'[ax]}: [{new_min:g}, {new_max:g}] does not contain the "
                            f"particles [{pmin[ax]:g}, {pmax[ax]:g}]")
        dmin[ax], dmax[ax] = new_min, new_max
    return dmin, dmax
