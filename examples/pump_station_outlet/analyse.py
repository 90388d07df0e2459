"""Analyse a pump-station run: delivered flow against time, mass balance and the largest void in the siphon elbow.

Inputs are the files of the pipeline (run.sh): the solver's ``<dirout>/InOut_Flow.csv`` (its per-zone flow
accounting) and the Part files ``<dirout>/data/Part_XXXX.bi4``. Everything is recomputed from the Part files as
well, independently of the solver's own counters:

* **Delivered flow.** Fluid particles are matched by id between consecutive PARTs; the signed number that crossed
  a control plane in the pipe (``--cp-offset`` downstream of the inlet plane) times the particle volume
  dp^3 (= m/rho0), divided by the PART interval, is the flow Q_cp(t). The outflow Q_out(t) counts particles
  that crossed the weir's downstream face or vanished (excluded) with their last position over the weir.
* **Mass balance.** N_dom(t) = fluid particles downstream of the inlet plane (the buffer is upstream of it).
  Balance: N_dom(t) - N_dom(0) = crossings of the inlet plane - outflow - lost, where "lost" are particles that
  vanished anywhere else (density or position exclusion away from the weir). The residual of that identity
  and the lost mass are reported; the delivered volume is compared with the imposed integral Q*t.
* **Elbow void.** On the dp lattice inside the crest elbow's bore (analytic test from make_geometry), a void
  cell is one with no fluid particle within ``--void-radius`` (default 1.5) * dp; void cells are grouped into
  face-connected components (vectorised label propagation) and the largest one is reported per PART.

When velplanes has run (``<dirout>/planes/Planes_Summary.csv``), its per-plane mean/max in-plane magnitude is
copied into the summary. Outputs go to ``<dirout>/analysis/`` (a new folder; an existing one is refused unless ``--force``):
``flow_vs_time.csv``, ``elbow_void.csv``, ``summary.json`` and ``flow_vs_time.png``, ``elbow_void.png``.

CLI: ``python3 analyse.py <dirout> [--flow-lps 17.2] [--tavg 10] [--force]``; exit 0 ok, 1 bad input, 2 usage.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import make_geometry as mg

from formats.atomic import atomic_write
from formats.errors import ReadError, ToolchainError
from formats.partdata import list_part_files, read_part

__all__ = ["Crossings", "analyse", "count_crossings", "elbow_void", "label_components", "main", "read_inout_csv",
           "read_planes_summary"]

#: sep of the DualSPHysics-style CSV files written here
SEP = ";"


# ---------------------------------------------------------------------------------------------------------------------
# building blocks (pure numpy, unit-tested)
# ---------------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Crossings:
    """Particles that crossed a plane y = y_c between two PARTs (by id), and those that vanished.

    Attributes:
        forward: count that went from y < y_c to y >= y_c.
        backward: count that went from y >= y_c to y < y_c.
        vanished_ids: ids present in the first PART and absent from the second.
        vanished_pos: (K, 3) their last positions [m].
    """

    forward: int
    backward: int
    vanished_ids: np.ndarray
    vanished_pos: np.ndarray

    @property
    def net(self) -> int:
        """forward - backward."""
        return self.forward - self.backward


def count_crossings(id0: np.ndarray, y0: np.ndarray, id1: np.ndarray, y1: np.ndarray, yc: float,
                    pos0: np.ndarray | None = None) -> Crossings:
    """Count signed crossings of the plane y = yc by particles matched by id between two PARTs.

    Args:
        id0, y0: ids (N0,) and y (N0,) [m] at the first PART.
        id1, y1: the same at the second PART.
        yc: plane position [m].
        pos0: (N0, 3) positions at the first PART, to report where vanished particles were last seen.

    Returns:
        :class:`Crossings`. A particle crossing twice between the PARTs is not seen (choose TimeOut so that
        |v| * TimeOut stays well below the distance to the plane's neighbours). A particle that appears (created by
        the inlet zone after the first PART) downstream of the plane crossed it forwards: particles are created only
        in the inlet buffer, upstream of every plane of this analysis, and at 1.1 m/s in the pipe a new particle can
        be released and travel past the inlet plane and the control plane within one PART interval.
    """
    _, i0, i1 = np.intersect1d(id0, id1, assume_unique=True, return_indices=True)
    a, b = y0[i0], y1[i1]
    new = np.ones(len(id1), bool)
    new[i1] = False
    fwd = int(np.count_nonzero((a < yc) & (b >= yc))) + int(np.count_nonzero(y1[new] >= yc))
    bwd = int(np.count_nonzero((a >= yc) & (b < yc)))
    gone = np.ones(len(id0), bool)
    gone[i0] = False
    vpos = pos0[gone] if pos0 is not None else np.zeros((int(gone.sum()), 3))
    return Crossings(fwd, bwd, id0[gone], vpos)


def label_components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Label the face-connected (6-neighbour) components of a 3-D boolean grid, without scipy.

    Min-label propagation: every true cell starts with its own flat index and repeatedly takes the minimum over
    its true face neighbours until nothing changes (iterations ~ the largest component's diameter in cells).

    Returns:
        (labels, n): int64 array of mask's shape (-1 outside, 0..n-1 inside), and the number of components.
    """
    m = np.asarray(mask, bool)
    big = np.iinfo(np.int64).max
    lab = np.where(m, np.arange(m.size, dtype=np.int64).reshape(m.shape), big)
    while True:
        new = lab.copy()
        for ax in range(m.ndim):
            for sh in (1, -1):
                nb = np.roll(lab, sh, axis=ax)
                # np.roll wraps around: block the wrapped slice
                idx = [slice(None)] * m.ndim
                idx[ax] = slice(0, 1) if sh == 1 else slice(-1, None)
                nb[tuple(idx)] = big
                new = np.minimum(new, nb)
        new = np.where(m, new, big)
        if np.array_equal(new, lab):
            break
        lab = new
    out = np.full(m.shape, -1, np.int64)
    if m.any():
        _, inv = np.unique(lab[m], return_inverse=True)
        out[m] = inv
        return out, int(inv.max()) + 1
    return out, 0


@dataclass(frozen=True)
class ElbowVoid:
    """Void statistics of one PART in a region of the bore.

    Attributes:
        cells: lattice cells inside the region.
        void_cells: cells with no fluid particle within the void radius.
        largest_cells: cells of the largest face-connected void.
        largest_volume: its volume [m^3] (cells * dp^3).
        largest_centre: (3,) its centroid [m] (NaN when there is no void).
        largest_zmin / largest_zmax: its vertical extent [m] (NaN when there is no void).
    """

    cells: int
    void_cells: int
    largest_cells: int
    largest_volume: float
    largest_centre: tuple[float, float, float]
    largest_zmin: float
    largest_zmax: float

    @property
    def void_fraction(self) -> float:
        """void cells / region cells."""
        return self.void_cells / self.cells if self.cells else 0.0


def region_grid(geo: mg.Geometry, dp: float, region: str = "elbow") -> np.ndarray:
    """Cell centres (M, 3) of the dp lattice (nodes at multiples of dp) inside the crest elbow or the whole bore."""
    lay = mg.layout(geo)
    if region == "elbow":
        yc, zc = lay.crest_centre
        rmax = geo.crest_bend_radius + geo.rect_height / 2
        lo = np.array([-geo.rect_width / 2, yc, zc])
        hi = np.array([geo.rect_width / 2, yc + rmax, zc + rmax])
        test = mg.elbow_contains
    elif region == "siphon":
        lo = np.array([-lay.exit_width / 2, lay.y_flange, geo.exit_mid_z - lay.exit_height / 2])
        hi = np.array([lay.exit_width / 2, geo.exit_y, geo.pipe_axis_z + geo.flange_bore / 2])
        test = mg.siphon_bore_contains
    else:
        raise ValueError(f"region must be 'elbow' or 'siphon', got {region!r}")
    ax = [np.arange(math.ceil(lo[k] / dp), math.floor(hi[k] / dp) + 1) * dp for k in range(3)]
    g = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3)
    return g[test(geo, g)]


def elbow_void(geo: mg.Geometry, dp: float, fluid_pos: np.ndarray, radius: float = 1.5,
               grid: np.ndarray | None = None) -> ElbowVoid:
    """Void of one PART in the crest elbow (or in ``grid``): cells with no fluid particle within radius*dp.

    Args:
        fluid_pos: (N, 3) fluid positions [m] (all fluid; those far from the region are ignored).
        radius: coverage radius in units of dp.
        grid: cell centres (M, 3) on the dp lattice; default :func:`region_grid` of the elbow.
    """
    g = region_grid(geo, dp) if grid is None else grid
    if len(g) == 0:
        return ElbowVoid(0, 0, 0, 0.0, (math.nan,) * 3, math.nan, math.nan)
    r = radius * dp
    lo, hi = g.min(0) - r, g.max(0) + r
    p = fluid_pos[np.all((fluid_pos >= lo) & (fluid_pos <= hi), axis=1)]
    # grid index space of the region
    i0 = np.round(g.min(0) / dp).astype(np.int64)
    shape = tuple(np.round(g.max(0) / dp).astype(np.int64) - i0 + 1)
    gi = np.round(g / dp).astype(np.int64) - i0
    inside = np.zeros(shape, bool)
    inside[tuple(gi.T)] = True
    covered = np.zeros(shape, bool)
    # cells within r of a particle at p/dp = base + frac (frac in [0, 1)) have offsets in [-floor(radius),
    # floor(radius) + 1] from base: 4^3 = 64 stencil offsets for radius 1.5, each a vectorised pass over particles
    k = math.floor(radius)
    base = np.floor(p / dp).astype(np.int64) - i0
    rng = np.arange(-k, k + 2)
    offs = np.stack(np.meshgrid(rng, rng, rng, indexing="ij"), -1).reshape(-1, 3)
    lim = np.array(shape)
    for o in offs:
        c = base + o
        ok = np.all((c >= 0) & (c < lim), axis=1)
        cc = c[ok]
        d2 = np.sum(((cc + i0) * dp - p[ok]) ** 2, axis=1)
        cc = cc[d2 <= r * r]
        covered[tuple(cc.T)] = True
    void = inside & ~covered
    lab, n = label_components(void)
    nvoid = int(void.sum())
    if n == 0:
        return ElbowVoid(len(g), 0, 0, 0.0, (math.nan,) * 3, math.nan, math.nan)
    sizes = np.bincount(lab[void], minlength=n)
    big = int(np.argmax(sizes))
    cells = np.argwhere(lab == big)
    xyz = (cells + i0) * dp
    return ElbowVoid(len(g), nvoid, int(sizes[big]), float(sizes[big] * dp ** 3), tuple(xyz.mean(0).tolist()),
                     float(xyz[:, 2].min()), float(xyz[:, 2].max()))


def read_inout_csv(path: Path, zone: int = 0) -> dict[str, np.ndarray]:
    """Columns of the solver's ``InOut_Flow.csv`` for one zone (``;`` separated, header row), as float arrays.

    Raises:
        ReadError: missing file, no header, or no ``time`` / ``flow_ls`` column.
    """
    if not path.is_file():
        raise ReadError(f"{path}: inout flow CSV not found")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh, delimiter=SEP))
    if not rows:
        raise ReadError(f"{path}: empty file")
    head = [h.strip() for h in rows[0]]
    for need in ("time", "zone", "flow_ls"):
        if need not in head:
            raise ReadError(f"{path}:1: column {need!r} missing (header: {';'.join(head)})")
    iz = head.index("zone")
    data = [r for r in rows[1:] if r and r[iz].strip() == str(zone)]
    out = {}
    for j, h in enumerate(head):
        col = []
        for r in data:
            try:
                col.append(float(r[j]))
            except (ValueError, IndexError):
                col.append(math.nan)
        out[h] = np.asarray(col)
    return out


def read_planes_summary(path: Path) -> dict[str, dict[str, float]]:
    """velplanes' ``<savecsv>_Summary.csv``: plane label -> mean and max in-plane magnitude [m/s], defined nodes."""
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh, delimiter=SEP))
    if not rows or "Plane" not in rows[0]:
        raise ReadError(f"{path}:1: not a velplanes summary (no 'Plane' column)")
    head = rows[0]
    out = {}
    for r in rows[1:]:
        if len(r) != len(head):
            continue
        d = dict(zip(head, r, strict=True))
        out[d["Plane"]] = {"mean_m": float(d["MeanM [m/s]"]), "max_m": float(d["MaxM [m/s]"]),
                           "defined_nodes": int(d["Defined"]), "nodes": int(d["Nodes"]), "parts": int(d["Parts"])}
    return out


# ---------------------------------------------------------------------------------------------------------------------
# the analysis
# ---------------------------------------------------------------------------------------------------------------------


def _case_dp(dirout: Path) -> tuple[float, int, float]:
    """dp, number of boundary particles and particle mass from Part_0000 (CaseInfo)."""
    parts = list_part_files(dirout / "data")
    if not parts:
        raise ReadError(f"{dirout / 'data'}: no Part_XXXX.bi4 files")
    info, _ = read_part(parts[0][1])
    return float(info.dp), int(info.nbound), float(info.massfluid)


def inlet_plane_y(dirout: Path, case: str, geo: mg.Geometry, dp: float) -> float:
    """y of the inlet plane: from the zone in ``<dirout>/<case>.xml`` (first-layer points + dp/2 along +y), else
    from the Def.xml's formula (InletY = PipeStartY + (InletLayers + 1) dp snapped to the lattice, + dp/2)."""
    xml = dirout / f"{case}.xml"
    if xml.is_file():
        from lxml import etree

        from formats.inoutxml import parse_inout, zone_geometry

        root = etree.parse(str(xml), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
        elem = root.find("execution/special/inout")
        if elem is not None:
            d = parse_inout(elem, file=xml, dim=3)
            if d is not None and d.zones:
                g = zone_geometry(d.zones[0], dp, 3)
                return float(g.plane_point[1])
    y_in = mg.layout(geo).y_pipe_start + (mg.INLET_LAYERS + 1) * dp
    return math.floor(y_in / dp + 0.5 + 1e-6) * dp + 0.5 * dp


def analyse(dirout: Path, flow_lps: float, tavg: float = 10.0, cp_offset: float = 0.1, void_radius: float = 1.5,
            geo: mg.Geometry | None = None, case: str = "PumpStation") -> dict:
    """Run the whole analysis on a finished (or partial) run; returns the summary and the per-PART tables."""
    geo = geo or mg.Geometry()
    dp, nbound, mass = _case_dp(dirout)
    t_wall = mg.wall_thickness(geo, dp)
    y_plane = inlet_plane_y(dirout, case, geo, dp)  # inlet plane (the buffer is upstream of it)
    y_cp = y_plane + cp_offset
    y_weir = geo.channel_length + t_wall  # downstream face of the weir
    grid = region_grid(geo, dp, "elbow")
    vol = dp ** 3
    rows, voids = [], []
    prev = None
    cum = {"in_plane": 0, "cp": 0, "out": 0, "lost": 0}
    n_dom0 = None
    for cpart, path in list_part_files(dirout / "data"):
        _, part = read_part(path)
        fl = part.idp >= nbound
        ids, pos = part.idp[fl].astype(np.int64), np.asarray(part.pos[fl], float)
        order = np.argsort(ids)
        ids, pos = ids[order], pos[order]
        t = float(part.time_step)
        dom = (pos[:, 1] >= y_plane) & (pos[:, 1] < y_weir)
        n_dom = int(dom.sum())
        if n_dom0 is None:
            n_dom0 = n_dom
        row = {"part": cpart, "time": t, "n_domain": n_dom, "n_buffer": int((pos[:, 1] < y_plane).sum()),
               "n_past_weir": int((pos[:, 1] >= y_weir).sum()), "q_cp_ls": math.nan, "q_in_ls": math.nan,
               "q_out_ls": math.nan, "lost": 0, "removed_buffer": 0}
        if prev is not None:
            pid, ppos, pt = prev
            dt = t - pt
            c_in = count_crossings(pid, ppos[:, 1], ids, pos[:, 1], y_plane, ppos)
            c_cp = count_crossings(pid, ppos[:, 1], ids, pos[:, 1], y_cp)
            c_out = count_crossings(pid, ppos[:, 1], ids, pos[:, 1], y_weir)
            vy = c_in.vanished_pos[:, 1]
            # where vanished particles were last seen: in the buffer (removed by the inlet), over the weir crest
            # (outflow), past the weir face (already counted when they crossed it) or anywhere else (lost)
            in_buf = vy < y_plane
            at_weir = (vy >= geo.channel_length - 4 * dp) & (vy < y_weir)
            lost = int(((vy >= y_plane) & (vy < geo.channel_length - 4 * dp)).sum())
            out_n = c_out.net + int(at_weir.sum())
            cum["in_plane"] += c_in.net
            cum["cp"] += c_cp.net
            cum["out"] += out_n
            cum["lost"] += lost
            row.update(q_cp_ls=c_cp.net * vol / dt * 1e3, q_in_ls=c_in.net * vol / dt * 1e3,
                       q_out_ls=out_n * vol / dt * 1e3, lost=lost, removed_buffer=int(in_buf.sum()))
        row.update(cum_in=cum["in_plane"], cum_out=cum["out"], cum_lost=cum["lost"],
                   balance_residual=(n_dom - n_dom0) - (cum["in_plane"] - cum["out"] - cum["lost"]))
        ev = elbow_void(geo, dp, pos, void_radius, grid)
        voids.append({"part": cpart, "time": t, "cells": ev.cells, "void_cells": ev.void_cells,
                      "void_fraction": ev.void_fraction, "largest_cells": ev.largest_cells,
                      "largest_volume_m3": ev.largest_volume, "largest_cx": ev.largest_centre[0],
                      "largest_cy": ev.largest_centre[1], "largest_cz": ev.largest_centre[2],
                      "largest_zmin": ev.largest_zmin, "largest_zmax": ev.largest_zmax})
        rows.append(row)
        prev = (ids, pos, t)
    if not rows:
        raise ReadError(f"{dirout / 'data'}: no Part files")
    inout = None
    csv_path = dirout / "InOut_Flow.csv"
    if csv_path.is_file():
        inout = read_inout_csv(csv_path)
    summary = _summarise(rows, voids, inout, flow_lps, tavg, dp, mass, n_dom0)
    planes = dirout / "planes" / "Planes_Summary.csv"
    if planes.is_file():
        summary["planes"] = read_planes_summary(planes)
    return {"summary": summary, "rows": rows, "voids": voids, "inout": inout}


def _window_mean(t: np.ndarray, v: np.ndarray, t0: float) -> float:
    m = (t > t0) & np.isfinite(v)
    return float(np.mean(v[m])) if m.any() else math.nan


def _summarise(rows, voids, inout, flow_lps, tavg, dp, mass, n_dom0) -> dict:
    t = np.array([r["time"] for r in rows])
    tend = float(t[-1])
    t0 = tend - tavg
    q_cp = np.array([r["q_cp_ls"] for r in rows])
    q_in = np.array([r["q_in_ls"] for r in rows])
    q_out = np.array([r["q_out_ls"] for r in rows])
    last = rows[-1]
    vt = np.array([v["time"] for v in voids])
    vl = np.array([v["largest_volume_m3"] for v in voids])
    win = vt > t0
    imax = int(np.argmax(np.where(win, vl, -1))) if win.any() else int(np.argmax(vl))
    s = {
        "dp": dp, "t_end": tend, "averaging_window": [t0, tend], "imposed_flow_ls": flow_lps,
        "particles_last": last["n_domain"] + last["n_buffer"],
        "mean_flow_cp_ls": _window_mean(t, q_cp, t0), "mean_flow_inlet_plane_ls": _window_mean(t, q_in, t0),
        "mean_outflow_weir_ls": _window_mean(t, q_out, t0),
        "delivered_volume_m3": last["cum_in"] * dp ** 3, "imposed_volume_m3": flow_lps * 1e-3 * tend,
        "outflow_volume_m3": last["cum_out"] * dp ** 3,
        "mass_domain_initial_kg": n_dom0 * mass, "mass_domain_final_kg": last["n_domain"] * mass,
        "mass_lost_kg": last["cum_lost"] * mass, "balance_residual_particles": last["balance_residual"],
        "elbow_cells": voids[-1]["cells"],
        "elbow_largest_void_m3": float(vl[imax]), "elbow_largest_void_time": float(vt[imax]),
        "elbow_largest_void_fraction": float(vl[imax] / (voids[-1]["cells"] * dp ** 3)) if voids[-1]["cells"] else 0.0,
        "elbow_largest_void_zrange": [voids[imax]["largest_zmin"], voids[imax]["largest_zmax"]],
        "elbow_mean_void_fraction_window": _window_mean(vt, np.array([v["void_fraction"] for v in voids]), t0),
    }
    s["delivered_vs_imposed"] = (s["delivered_volume_m3"] / s["imposed_volume_m3"]) if s["imposed_volume_m3"] else math.nan
    if inout is not None and len(inout.get("time", [])):
        s["solver_mean_flow_ls_window"] = _window_mean(inout["time"], inout["flow_ls"], t0)
        s["solver_net_volume_m3_end"] = float(inout["net_volume_m3"][-1]) if "net_volume_m3" in inout else math.nan
    return s


# ---------------------------------------------------------------------------------------------------------------------
# output
# ---------------------------------------------------------------------------------------------------------------------


def _write_csv(path: Path, table: list[dict]) -> None:
    keys = list(table[0])
    with atomic_write(path, mode="w") as fh:
        fh.write(SEP.join(keys) + "\n")
        for r in table:
            fh.write(SEP.join(f"{r[k]:.9g}" if isinstance(r[k], float) else str(r[k]) for k in keys) + "\n")


def _save_plot(plt, fig, ax, ylabel: str, path: Path) -> None:
    """Label a time-series plot the one way both plots share, write it as PNG atomically and close it."""
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=120)
    plt.close(fig)


def _plots(outdir: Path, res: dict, flow_lps: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, voids, inout = res["rows"], res["voids"], res["inout"]
    t = [r["time"] for r in rows]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, [r["q_cp_ls"] for r in rows], label="control plane in the pipe (Part files)")
    ax.plot(t, [r["q_out_ls"] for r in rows], label="over the weir (Part files)")
    if inout is not None and len(inout.get("time", [])):
        ax.plot(inout["time"], inout["flow_ls"], "--", label="solver InOut_Flow.csv")
    ax.axhline(flow_lps, color="k", lw=0.8, label=f"imposed {flow_lps:g} l/s")
    _save_plot(plt, fig, ax, "Q [l/s]", outdir / "flow_vs_time.png")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot([v["time"] for v in voids], [v["largest_volume_m3"] * 1e6 for v in voids], label="largest void")
    ax.plot([v["time"] for v in voids], [v["void_cells"] * res["summary"]["dp"] ** 3 * 1e6 for v in voids], ":",
            label="all void cells")
    _save_plot(plt, fig, ax, "void in the crest elbow [cm^3]", outdir / "elbow_void.png")


def main(argv: list[str] | None = None) -> int:
    """CLI entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(prog="analyse.py", description="Flow, mass balance and elbow void of a run.")
    ap.add_argument("dirout", type=Path, help="solver output folder (holds data/ and InOut_Flow.csv)")
    ap.add_argument("--flow-lps", type=float, default=17.2, help="imposed flow [l/s] (default 17.2)")
    ap.add_argument("--tavg", type=float, default=10.0, help="averaging window at the end of the run [s]")
    ap.add_argument("--cp-offset", type=float, default=0.1, help="control plane distance downstream of the inlet [m]")
    ap.add_argument("--void-radius", type=float, default=1.5, help="coverage radius of a fluid particle [dp]")
    ap.add_argument("--case", default="PumpStation", help="case name (<dirout>/<case>.xml gives the inlet plane)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default <dirout>/analysis)")
    ap.add_argument("--force", action="store_true", help="write into an existing output folder")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return 0 if e.code == 0 else 2
    outdir = args.out or args.dirout / "analysis"
    if outdir.exists() and not args.force:
        print(f"analyse.py: {outdir} exists; pass --force to overwrite its files", file=sys.stderr)
        return 1
    try:
        res = analyse(args.dirout, args.flow_lps, args.tavg, args.cp_offset, args.void_radius, case=args.case)
        outdir.mkdir(parents=True, exist_ok=True)
        _write_csv(outdir / "flow_vs_time.csv", res["rows"])
        _write_csv(outdir / "elbow_void.csv", res["voids"])
        with atomic_write(outdir / "summary.json", mode="w") as fh:
            json.dump(res["summary"], fh, indent=1, default=float)
        _plots(outdir, res, args.flow_lps)
    except ToolchainError as e:
        print(f"analyse.py: {e}", file=sys.stderr)
        return 1
    for k, v in res["summary"].items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
