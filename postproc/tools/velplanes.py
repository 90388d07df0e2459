"""velplanes: time-averaged velocity on planes (CSV per plane, PNG figures, comparison with measured values).

``velplanes -dirdata out/data -plane:x:0.5 -plane:z:0.1:0:2:0:1 -gridsize:0.01 -tlast:10 -savecsv dir/Planes
-saveplot dir/Planes -compare piv.csv`` averages the velocity of the fluid over the last 10 s on the planes x = 0.5
(grid over the fluid's extent) and z = 0.1 (x in [0, 2], y in [0, 1]), writes ``dir/Planes_x0.5.csv``,
``dir/Planes_z0.1.csv``, ``dir/Planes_Summary.csv``, the PNGs, and the relative error at the measured points
(``dir/Planes_Compare.csv``). The options follow the DualSPHysics spelling (``-opt:v1:v2``, ``-opt <file>``).
"""

from __future__ import annotations

import logging
import math
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from formats.arrays import column_bounds
from formats.dsph_args import Bool01, Fields, Float, IntRanges, OptionSpec, Text, onlytype_kind
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError
from postproc.planes import PlaneDef, PlaneResult, average_planes, compare_points, read_measured_csv
from postproc.reader import CaseMeta, Part
from postproc.tools._common import Outputs, data_source, input_specs, load_filtered, progress, run_main, with_ext
from postproc.write_csv import csv_separator, fmt_num, write_table_csv

log = logging.getLogger(__name__)

PROGRAM = "velplanes"


def add_args() -> list[OptionSpec]:
    """Return the velplanes option table."""
    pg, tg, og = "Planes", "Time window", "Output files"
    return [
        *input_specs(filedata=False),
        OptionSpec("onlytype", onlytype_kind(("fluid",)), help="Particles used for the interpolation",
                   group="Filters"),
        OptionSpec("onlymk", IntRanges(), help="mk of the particles used", group="Filters"),
        OptionSpec("plane", Fields(2, 6, (Text(), Float(), Float(), Float(), Float(), Float()),
                                   metavar=":<x|y|z>:<c>[:amin:amax:bmin:bmax]"), repeat=True,
                   help="Plane axis = c; (a, b) limits of the in-plane axes in xyz order (default: the "
                        "particles' extent)", group=pg),
        OptionSpec("gridsize", Float(min=0.0), help="Grid spacing of the planes [m] (default dp)", group=pg),
        OptionSpec("tmin", Float(), help="Start of the averaging window [s]", group=tg),
        OptionSpec("tmax", Float(), help="End of the averaging window [s]", group=tg),
        OptionSpec("tlast", Float(min=0.0), help="Average over the last T seconds of the data", group=tg),
        OptionSpec("kclimit", Float(), default=0.5, help="Kernel sum below which a node is dry in a PART", group=tg),
        OptionSpec("minwet", Float(min=0.0, max=1.0), default=0.5,
                   help="Fraction of the PARTs a node must be wet in to be defined", group=tg),
        OptionSpec("savecsv", PathKind(metavar=" <file>"), help="CSV per plane (<file>_<plane>.csv) and a summary",
                   group=og),
        OptionSpec("saveplot", PathKind(metavar=" <file>"), help="PNG per plane (<file>_<plane>.png)", group=og),
        OptionSpec("plotvmax", Float(min=0.0), help="Upper end of the colour scale [m/s]", group=og),
        OptionSpec("compare", PathKind(metavar=" <file.csv>"),
                   help="Measured values (plane;x;y;z;value) to compare with", group=og),
        OptionSpec("savecompare", PathKind(metavar=" <file.csv>"),
                   help="CSV with the relative error per point (default <savecsv>_Compare.csv)", group=og),
        OptionSpec("createdirs", Bool01, default=True, help="Creates full path for output files", group=og),
        OptionSpec("csvsep", Bool01, default=False, help="Separator in CSV files (0=semicolon, 1=comma)", group=og),
    ]


def _plane_defs(opts: SimpleNamespace, meta: CaseMeta, first: Part) -> list[PlaneDef]:
    if not opts.plane:
        raise ConfigError("no plane given: use -plane:x:<c>, -plane:y:<c> or -plane:z:<c> (repeatable)")
    spacing = opts.gridsize or meta.dp
    lo, hi = column_bounds(first.pos) if first.n else (np.zeros(3), np.zeros(3))
    out = []
    for f in opts.plane:
        axis = str(f[0]).lower()
        if axis not in ("x", "y", "z"):
            raise ConfigError(f"-plane:{':'.join(map(str, f))}: axis must be x, y or z")
        coord = float(f[1])
        k = "xyz".index(axis)
        ia, ib = (i for i in range(3) if i != k)
        if len(f) == 6:
            amin, amax, bmin, bmax = (float(v) for v in f[2:])
        elif len(f) == 2:
            amin, amax, bmin, bmax = lo[ia], hi[ia], lo[ib], hi[ib]
        else:
            raise ConfigError(f"-plane:{':'.join(map(str, f))}: give axis:c or axis:c:amin:amax:bmin:bmax")
        out.append(PlaneDef(axis, coord, amin, amax, bmin, bmax, spacing))
    return out


def _window(opts: SimpleNamespace, files: list[tuple[int, Path]], meta: CaseMeta) -> tuple[float, float]:
    tmin = -math.inf if opts.tmin is None else opts.tmin
    tmax = math.inf if opts.tmax is None else opts.tmax
    if opts.tlast is not None:
        if opts.tmin is not None:
            raise ConfigError("give either -tlast or -tmin, not both")
        from postproc.reader import read_part

        t_end = read_part(files[-1][1], meta).time if opts.tmax is None else opts.tmax
        tmin = t_end - opts.tlast
        tmax = min(tmax, t_end)
    if tmax < tmin:
        raise ConfigError(f"empty time window [{tmin:g}, {tmax:g}] s")
    return tmin, tmax


def _window_parts(files: list[tuple[int, Path]], meta: CaseMeta, opts: SimpleNamespace, tmin: float,
                  tmax: float) -> Iterator[Part]:
    types = opts.onlytype
    eps = 1e-9 * max(1.0, abs(tmax) if math.isfinite(tmax) else 1.0)
    for _c, path in progress(files, "velplanes"):
        part = load_filtered(path, meta, opts, types=types)
        if tmin - eps <= part.time <= tmax + eps:
            yield part


def _plane_tag(pl: PlaneDef) -> str:
    return f"{pl.axis}{pl.coord:g}"


def write_plane_csv(path: Path, r: PlaneResult, sep: str) -> None:
    """One CSV per plane: preamble (plane, window, mean/max M), header, one row per grid node."""
    ia, ib = r.plane.in_axes
    names = "xyz"
    bb, aa = np.meshgrid(r.b, r.a, indexing="ij")
    rows = []
    mv = r.mean_vel.reshape(-1, 3)
    for a, b, v, m, w in zip(aa.ravel(), bb.ravel(), mv, r.magnitude.ravel(), r.wet.ravel(), strict=True):
        rows.append([float(a), float(b), float(v[0]), float(v[1]), float(v[2]), float(m), int(w)])
    pre = [f"Plane{sep}{r.plane.label}{sep}Spacing [m]{sep}{fmt_num(r.plane.spacing)}",
           f"Time window [s]{sep}{fmt_num(r.tmin)}{sep}{fmt_num(r.tmax)}{sep}Parts{sep}{r.nparts}",
           f"Mean M [m/s]{sep}{fmt_num(r.mean_m)}{sep}Max M [m/s]{sep}{fmt_num(r.max_m)}", ""]
    header = [f"{names[ia]} [m]", f"{names[ib]} [m]", "Vel.x [m/s]", "Vel.y [m/s]", "Vel.z [m/s]", "M [m/s]",
              "WetParts"]
    write_table_csv(path, header, rows, sep, preamble=pre)


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    if not (opts.savecsv or opts.saveplot or opts.compare):
        raise ConfigError("no output requested: give -savecsv <file>, -saveplot <file> and/or -compare <file.csv>")
    meta, files = data_source(opts)
    first = load_filtered(files[0][1], meta, opts, types=opts.onlytype)
    planes = _plane_defs(opts, meta, first)
    measured = read_measured_csv(opts.compare, planes) if opts.compare else {}
    tmin, tmax = _window(opts, files, meta)
    results = average_planes(_window_parts(files, meta, opts, tmin, tmax), meta, planes, opts.kclimit, opts.minwet,
                             {i: v[0] for i, v in measured.items()})
    sep = csv_separator(opts.csvsep)
    for r in results:
        log.info("  plane %-10s nodes=%-7d defined=%-7d mean M=%.5g m/s  max M=%.5g m/s  (%d PARTs, t=%g..%g s)",
                 r.plane.label, r.magnitude.size, int(np.isfinite(r.magnitude).sum()), r.mean_m, r.max_m, r.nparts,
                 r.tmin, r.tmax)
        if opts.savecsv:
            write_plane_csv(outputs.target(with_ext(f"{opts.savecsv}_{_plane_tag(r.plane)}", ".csv")), r, sep)
        if opts.saveplot:
            from postproc.plots import plot_plane

            plot_plane(r, outputs.target(with_ext(f"{opts.saveplot}_{_plane_tag(r.plane)}", ".png")),
                       vmax=opts.plotvmax)
    if opts.savecsv:
        rows = [[r.plane.label, r.plane.axis, r.plane.coord, r.mean_m, r.max_m, r.magnitude.size,
                 int(np.isfinite(r.magnitude).sum()), r.nparts, r.tmin, r.tmax] for r in results]
        write_table_csv(outputs.target(with_ext(f"{opts.savecsv}_Summary", ".csv")),
                        ["Plane", "Axis", "Coord [m]", "MeanM [m/s]", "MaxM [m/s]", "Nodes", "Defined", "Parts",
                         "Tmin [s]", "Tmax [s]"], rows, sep)
    if measured:
        _report_comparison(opts, outputs, results, measured, sep)
    return 0


def _report_comparison(opts: SimpleNamespace, outputs: Outputs, results: list[PlaneResult],
                       measured: dict[int, tuple[np.ndarray, np.ndarray]], sep: str) -> None:
    comps = compare_points(results, measured)
    rows = [[c.plane, *c.point, c.measured, c.simulated, c.rel_error] for c in comps]
    print("\nComparison with measured values (relative error = (sim - meas) / |meas|):")
    print(f"  {'plane':<10} {'x':>9} {'y':>9} {'z':>9} {'measured':>10} {'simulated':>10} {'rel.err':>9}")
    for c in comps:
        print(f"  {c.plane:<10} {c.point[0]:9.4g} {c.point[1]:9.4g} {c.point[2]:9.4g} {c.measured:10.4g} "
              f"{c.simulated:10.4g} {c.rel_error:9.3%}")
    print("  per plane:")
    summary = []
    for label in dict.fromkeys(c.plane for c in comps):
        e = np.array([abs(c.rel_error) for c in comps if c.plane == label])
        ok = e[np.isfinite(e)]
        mean_e = float(ok.mean()) if ok.size else float("nan")
        max_e = float(ok.max()) if ok.size else float("nan")
        summary.append((label, len(e), ok.size, mean_e, max_e))
        print(f"  {label:<10} points={len(e):<4} mean |rel.err|={mean_e:.3%}  max |rel.err|={max_e:.3%}")
    target = opts.savecompare or (f"{opts.savecsv}_Compare" if opts.savecsv else None)
    if target:
        pre = [sep.join(["PlaneSummary", lab, f"Points={n}", f"Valid={v}", f"MeanAbsRelErr={fmt_num(m)}",
                         f"MaxAbsRelErr={fmt_num(x)}"]) for lab, n, v, m, x in summary] + [""]
        write_table_csv(outputs.target(with_ext(target, ".csv")),
                        ["Plane", "x [m]", "y [m]", "z [m]", "Measured [m/s]", "Simulated [m/s]", "RelError"], rows,
                        sep, preamble=pre)


def main(argv: Sequence[str] | None = None) -> int:
    """Run velplanes; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="VelPlanes")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
