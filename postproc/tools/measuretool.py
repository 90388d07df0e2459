"""MeasureTool: SPH-interpolated values at measuring points over a PART series (DualSPHysics command line).

``measuretool -dirdata out/data -points pts.txt -onlytype:-all,+fluid -vars:-all,+vel.x,+vel.m -savevtk dir/Points
-savecsv dir/_Points`` writes ``dir/Points_0000.vtk``, ... and ``dir/_Points_Vel.x.csv``, ``dir/_Points_Vel.m.csv``.
Values are kernel-weighted sums with the Shepard correction (postproc.fields); ``-kclimit``, ``-kcdummy`` and
``-kcusedummy`` control points whose kernel sum is too small (near free surfaces or walls), ``-elevation`` computes
the free-surface height of each (x, y) column of points from the kernel sum.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from formats.atomic import atomic_write
from formats.dsph_args import Bool01, Flag, Float, IncludeExclude, Int, OptionSpec, Text
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError
from postproc.fields import CellIndex, interpolate
from postproc.points import parse_points_file, parse_pointsdef
from postproc.tools._common import (
    Outputs,
    data_source,
    filter_specs,
    input_specs,
    load_filtered,
    output_common_specs,
    part_file,
    physics_specs,
    progress,
    run_main,
    unsupported,
    with_ext,
)
from postproc.write_csv import csv_separator, fmt_num, write_measure_csv
from postproc.write_vtk import write_points_vtk

log = logging.getLogger(__name__)

PROGRAM = "measuretool"
MEASURE_VARS = ("vel", "rhop", "press", "mass", "vol", "idp", "ace", "vor", "kcorr")
_NOT_YET = ("idp", "ace", "vor")

#: variable -> (column stem, unit)
_COLS = {"vel": ("Vel", "m/s"), "rhop": ("Rhop", "kg/m^3"), "press": ("Press", "Pa"), "mass": ("Mass", "kg"),
         "vol": ("Vol", "m^3"), "kcorr": ("Kcorr", "")}
_ORDER = ("vel", "rhop", "press", "mass", "vol", "kcorr")


def add_args() -> list[OptionSpec]:
    """Return MeasureTool's option table."""
    pg, ig, mg, og = "Configuration of points", "Configuration of interpolation", "Calculation mode", "Output files"
    return [
        *input_specs(),
        *physics_specs(),
        *filter_specs("Filters applied to particles for interpolation"),
        OptionSpec("onlyposfile", PathKind(metavar=" <filters.xml>"), help="XML file with filters (not yet)",
                   group="Filters applied to particles for interpolation"),
        OptionSpec("onlyzone", Text(), help="VRes zone (not yet)",
                   group="Filters applied to particles for interpolation"),
        OptionSpec("templates", Flag, help="Create example points files (not yet)", group=pg),
        OptionSpec("points", PathKind(metavar=" <file>"), help="File with the measuring points", group=pg),
        OptionSpec("pointsdef", Text(metavar=":<def>"), help="Points by command line: pt=x:y:z,ptls[...],ptels[...]",
                   group=pg),
        OptionSpec("pointspos", PathKind(metavar=" <file>"), help="Points per PART (not yet)", group=pg),
        OptionSpec("pointsgeo", PathKind(metavar=" <file>"), help="Points from geometry vertices (not yet)", group=pg),
        OptionSpec("meshpoints", Text(bare=""), help="Triangle mesh from grid points (not yet)", group=pg),
        OptionSpec("trackmk", Int(min=0), help="Points follow the movement of an mk (not yet)", group=pg),
        OptionSpec("kclimit", Float(), default=0.5,
                   help="Minimum kernel sum for the Shepard correction (>= 2 disables it)", group=ig),
        OptionSpec("kcdummy", Float(), default=0.0, help="Value where the correction is not applied", group=ig),
        OptionSpec("kcusedummy", Bool01, default=True, help="Use the dummy value where not corrected", group=ig),
        OptionSpec("vars", IncludeExclude(MEASURE_VARS, preset=frozenset({"vel", "rhop", "press"}),
                                          subfields=("x", "y", "z", "m"), open=True),
                   help="Variables to interpolate", group=mg),
        OptionSpec("elevation", Text(bare="", metavar="[:<float>]"),
                   help="Fluid elevation from the kernel sum (threshold 0.5 in 3-D, 0.4 in 2-D)", group=mg),
        OptionSpec("elevationoutput", Text(metavar=":time|pos|all"), help="Elevation output files (time only)",
                   group=mg),
        OptionSpec("hvars", Text(bare=""), help="Height variables (not yet)", group=mg),
        OptionSpec("hsort", Int(), help="Height sort mode (not yet)", group=mg),
        OptionSpec("flow", Text(bare=""), help="Flow calculation (not yet)", group=mg),
        OptionSpec("tke", Flag, help="Turbulent kinetic energy (not yet)", group=mg),
        OptionSpec("height", Text(bare=""), help="Legacy name of -elevation", group=mg),
        OptionSpec("savevtk", PathKind(metavar=" <file.vtk>"), help="VTK file of the points per PART", group=og),
        OptionSpec("savecsv", PathKind(metavar=" <file.csv>"), help="CSV time history, one file per quantity",
                   group=og),
        OptionSpec("savecsvpart", Bool01, default=False, help="CSV per PART (not yet)", group=og),
        OptionSpec("savecsvnopos", Bool01, default=False, help="No positions in per-PART CSV (not yet)", group=og),
        OptionSpec("saveascii", PathKind(metavar=" <file.asc>"), help="ASCII time history without headers",
                   group=og),
        *output_common_specs(og),
    ]


@dataclass(frozen=True)
class Quantity:
    """One output quantity: file/column stem, unit, and how to take it from the interpolated fields."""

    stem: str
    unit: str
    base: str
    comp: str | None  # None: whole field; x/y/z/m: component of a vector

    def values(self, fields: dict[str, np.ndarray]) -> np.ndarray:
        v = fields[self.base]
        if self.comp is None:
            return v
        if self.comp == "m":
            return np.linalg.norm(v, axis=1)
        return v[:, "xyz".index(self.comp)]


def quantities(selection: frozenset[str], extra_names: Sequence[str] = ()) -> list[Quantity]:
    """Order the -vars selection as output quantities (vel, its components, rhop, press, mass, vol, kcorr)."""
    out: list[Quantity] = []
    for n in sorted(selection):
        if n.split(".")[0].lower() in _NOT_YET:
            raise ConfigError(f"-vars: '{n}' is not supported yet by measuretool (supported: "
                              f"{', '.join(_ORDER)} with .x/.y/.z/.m components of vel)")
    for base in _ORDER:
        stem, unit = _COLS[base]
        if base in selection:
            out.append(Quantity(stem, unit, base, None))
        for comp in ("x", "y", "z", "m"):
            if f"{base}.{comp}" in selection:
                if base != "vel":
                    raise ConfigError(f"-vars: '{base}.{comp}': only vel has components")
                out.append(Quantity(f"{stem}.{comp}", unit, base, comp))
    for n in sorted(selection):
        if n.split(".")[0].lower() not in _COLS:
            out.append(Quantity(n, "", n, None))
    return out


def elevation(points: np.ndarray, kcorr: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Free-surface elevation per (x, y) column of points: the highest z where the kernel sum reaches ``threshold``.

    Between the last point above and the first below the threshold z is interpolated linearly in the kernel sum.
    Columns with no point reaching the threshold (dry) give NaN.

    Returns:
        (columns (C, 3) with the column's x, y and lowest z, elevation (C,) [m]).
    """
    key = np.round(points[:, :2], 9)
    cols, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.lexsort((points[:, 2], inv))
    z, k, g = points[order, 2], kcorr[order], inv[order]
    starts = np.r_[0, np.nonzero(np.diff(g))[0] + 1]
    idx = np.arange(len(z))
    wet = k >= threshold
    last = np.maximum.reduceat(np.where(wet, idx, -1), starts)
    ends = np.r_[starts[1:], len(z)] - 1
    elev = np.full(len(cols), np.nan)
    ok = last >= 0
    li = last[ok]
    top = li == ends[ok]
    nxt = np.minimum(li + 1, len(z) - 1)
    dk = k[li] - k[nxt]
    frac = np.where(dk > 0, (k[li] - threshold) / np.where(dk > 0, dk, 1.0), 0.0)
    e = np.where(top, z[li], z[li] + frac * (z[nxt] - z[li]))
    elev[ok] = e
    zmin = np.minimum.reduceat(z, starts)
    return np.column_stack([cols, zmin]), elev


def _points(opts: SimpleNamespace) -> np.ndarray:
    pts = []
    if opts.points:
        pts.append(parse_points_file(opts.points))
    if opts.pointsdef:
        pts.append(parse_pointsdef(opts.pointsdef))
    if not pts:
        raise ConfigError("no measuring points: give -points <file> or -pointsdef:<def>")
    return np.concatenate(pts)


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    unsupported(opts, ("onlyposfile", "onlyzone", "templates", "pointspos", "pointsgeo", "meshpoints", "trackmk",
                       "hvars", "hsort", "flow", "tke", "savecsvpart", "savecsvnopos"), PROGRAM)
    elev_on = "elevation" in opts.given or "height" in opts.given
    if opts.elevationoutput is not None and opts.elevationoutput.lower() != "time":
        raise ConfigError(f"-elevationoutput:{opts.elevationoutput} is not supported yet (only 'time')")
    if not (opts.savecsv or opts.savevtk or opts.saveascii):
        raise ConfigError("no output requested: give -savecsv <file>, -savevtk <file> or -saveascii <file>")
    meta, files = data_source(opts)
    pts = _points(opts)
    use_vars = "vars" in opts.given or not elev_on
    qts = quantities(opts.vars) if use_vars else []
    elev_thr = None
    if elev_on:
        txt = opts.elevation if "elevation" in opts.given else opts.height
        elev_thr = (0.4 if meta.data2d else 0.5) if not txt else float(txt)
    radius = opts.distinter if opts.distinter is not None else 2.0 * meta.h * opts.distinter_2h
    if radius > 2.0 * meta.h * (1 + 1e-9):
        raise ConfigError(f"interaction distance {radius:g} m exceeds the kernel support 2h = {2 * meta.h:g} m")
    sep = csv_separator(opts.csvsep)
    cparts, times = [], []
    series: dict[str, list[np.ndarray]] = {q.stem: [] for q in qts}
    elev_rows: list[np.ndarray] = []
    cols = None
    needed = {q.base for q in qts} - {"kcorr"}
    for cpart, path in progress(files, "MeasureTool"):
        part = load_filtered(path, meta, opts)
        mass = meta.mass_of(part.ptype, part.mk)
        flds: dict[str, np.ndarray] = {}
        for b in needed:
            if b == "vel":
                flds[b] = part.vel
            elif b == "rhop":
                flds[b] = part.rhop
            elif b == "press":
                flds[b] = meta.pressure(part.rhop)
            elif b == "mass":
                flds[b] = mass
            elif b == "vol":
                flds[b] = mass / part.rhop
            elif b in part.extra:
                flds[b] = part.extra[b]
            else:
                raise ConfigError(f"-vars: user variable '{b}' is not stored in {path}")
        index = CellIndex(part.pos, max(radius, 1e-12), (0, 2) if meta.data2d else (0, 1, 2)) if part.n else None
        if part.n:
            res = interpolate(pts, part.pos, flds, mass, part.rhop, meta.h, meta.dim, meta.kernel, radius,
                              opts.kclimit, opts.kcdummy, opts.kcusedummy, index=index)
            vals, kcorr = res.values, res.kcorr
        else:
            kcorr = np.zeros(len(pts))
            fill = opts.kcdummy if (opts.kcusedummy and opts.kclimit < 2) else 0.0
            vals = {b: np.full((len(pts), 3) if b == "vel" else len(pts), fill) for b in needed}
        vals["kcorr"] = kcorr
        cparts.append(cpart)
        times.append(part.time)
        arrays = {}
        for q in qts:
            v = q.values(vals)
            series[q.stem].append(v)
            arrays[q.stem] = v.astype(np.float32)
        if elev_thr is not None:
            cols, e = elevation(pts, kcorr, elev_thr)
            elev_rows.append(e)
        if opts.savevtk:
            write_points_vtk(outputs.target(part_file(opts.savevtk, cpart, ".vtk")), pts, arrays)
        log.info("  Part_%04d  t=%.6g s  np=%d", cpart, part.time, part.n)
    base = opts.savecsv
    for q in qts:
        data = np.stack(series[q.stem])  # (T, M) or (T, M, 3)
        if data.ndim == 3:
            pts_rep = np.repeat(pts, 3, axis=0)
            data = data.reshape(len(cparts), -1)
            if base:
                _write_vector_csv(outputs, base, q, pts_rep, [f"{q.stem}.{c}" for c in "xyz"], cparts, times, data,
                                  sep)
        elif base:
            write_measure_csv(outputs.target(_out_name(base, q.stem, ".csv")), pts, q.stem, q.unit, cparts, times,
                              data, sep)
        if opts.saveascii:
            _write_ascii(outputs.target(_out_name(opts.saveascii, q.stem, ".asc")), cparts, times, data)
    if elev_thr is not None and cols is not None:
        data = np.stack(elev_rows)
        if base:
            write_measure_csv(outputs.target(_out_name(base, "Elevation", ".csv")), cols, "Elevation", "m", cparts,
                              times, data, sep)
        if opts.saveascii:
            _write_ascii(outputs.target(_out_name(opts.saveascii, "Elevation", ".asc")), cparts, times, data)
    log.info("%d PART(s), %d point(s) processed", len(cparts), len(pts))
    return 0


def _out_name(base: str, stem: str, ext: str) -> Path:
    p = Path(base)
    b = str(p.with_suffix("")) if p.suffix.lower() == ext else str(p)
    return with_ext(f"{b}_{stem}", ext)


def _write_vector_csv(outputs: Outputs, base: str, q: Quantity, pts_rep: np.ndarray, heads: list[str],
                      cparts: list[int], times: list[float], data: np.ndarray, sep: str) -> None:
    """Vector quantity: one file, three columns per point (``Vel.x_i``, ``Vel.y_i``, ``Vel.z_i``)."""
    path = outputs.target(_out_name(base, q.stem, ".csv"))
    u = f" [{q.unit}]" if q.unit else ""
    m = len(pts_rep) // 3
    with atomic_write(path, "w") as f:
        for k, lab in enumerate(("PosX", "PosY", "PosZ")):
            f.write(f" {sep}{lab} [m]:{sep}" + sep.join(fmt_num(v) for v in pts_rep[:, k]) + "\n")
        f.write(f"Part{sep}Time [s]{sep}" + sep.join(f"{h}_{i}{u}" for i in range(m) for h in heads) + "\n")
        for c, t, row in zip(cparts, times, data, strict=True):
            f.write(f"{c}{sep}{fmt_num(t)}{sep}" + sep.join(fmt_num(v) for v in row) + "\n")


def _write_ascii(path: Path, cparts: list[int], times: list[float], data: np.ndarray) -> None:
    with atomic_write(path, "w") as f:
        for c, t, row in zip(cparts, times, data.reshape(len(cparts), -1), strict=True):
            f.write(f"{c} {fmt_num(t)} " + " ".join(fmt_num(v) for v in row) + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run MeasureTool with DualSPHysics's command line; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="MeasureTool")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
