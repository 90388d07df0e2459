"""PNG figures of time-averaged velocity planes (filled contours of M plus streamlines, as PIV figures show).

matplotlib is imported only when a figure is drawn (with the non-interactive Agg backend), so the tools start fast
and work on machines without a display.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from formats.atomic import atomic_path
from formats.errors import ConfigError, WriteError
from postproc.planes import PlaneResult

__all__ = ["plot_plane"]


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - matplotlib is a declared dependency
        raise ConfigError(f"PNG plots need matplotlib ({exc})") from None
    return plt


def plot_plane(result: PlaneResult, path: str | os.PathLike, vmax: float | None = None, dpi: int = 150,
               cmap: str = "turbo") -> Path:
    """Draw M (filled contours) and the in-plane streamlines of one plane into a PNG file, atomically.

    Args:
        result: the averaged plane.
        path: output PNG.
        vmax: upper end of the colour scale (default: the plane's maximum).
        dpi: resolution.
        cmap: matplotlib colour map.
    """
    plt = _pyplot()
    p = Path(path)
    pl = result.plane
    ia, ib = pl.in_axes
    names = "xyz"
    mag = np.ma.masked_invalid(result.magnitude)
    top = vmax if vmax is not None else (float(mag.max()) if mag.count() else 1.0)
    top = top if top > 0 else 1.0
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    try:
        from matplotlib.ticker import MaxNLocator

        levels = MaxNLocator(nbins=20).tick_values(0.0, top)
        cs = ax.contourf(result.a, result.b, mag, levels=levels, cmap=cmap, extend="max")
        fig.colorbar(cs, ax=ax, label="M [m/s]")
        u = result.mean_vel[..., ia]
        v = result.mean_vel[..., ib]
        ok = np.isfinite(u) & np.isfinite(v)
        if ok.sum() >= 4 and len(result.a) >= 2 and len(result.b) >= 2 and np.any(np.hypot(u[ok], v[ok]) > 0):
            ax.streamplot(result.a, result.b, np.where(ok, u, np.nan), np.where(ok, v, np.nan), color="k",
                          density=1.2, linewidth=0.6, arrowsize=0.8)
        ax.set_xlabel(f"{names[ia]} [m]")
        ax.set_ylabel(f"{names[ib]} [m]")
        ax.set_aspect("equal")
        ax.set_title(f"{pl.axis} = {pl.coord:g} m: mean over t = {result.tmin:g}..{result.tmax:g} s "
                     f"({result.nparts} PARTs)\nmean M = {result.mean_m:.4g} m/s, max M = {result.max_m:.4g} m/s",
                     fontsize=9)
        try:
            with atomic_path(p) as tmp:
                fig.savefig(tmp, dpi=dpi, format="png")
        except OSError as exc:
            raise WriteError(f"{p}: cannot write the figure ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return p
