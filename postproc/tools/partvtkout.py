"""PartVTKOut: excluded particles (PartOut_XXX.obi4) to VTK / CSV, and a per-PART summary (``-SaveResume``).

``partvtkout -dirdata out/data -savevtk dir/PartFluidOut -SaveResume dir/_ResumeFluidOut`` writes, for each PART of
the data folder, the particles excluded up to that PART (only the new ones with ``-onlynew``) as
``dir/PartFluidOut_XXXX.vtk`` with ``Idp``, ``Vel``, ``Rhop``, ``Motive`` (1 position, 2 density, 3 movement) and
``dir/_ResumeFluidOut.csv`` with the counts per PART and per cause.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from formats.dsph_args import Flag, Int, OptionSpec, Text, Tuple
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError, ReadError
from postproc.reader import PartOut, check_range, iter_partout, list_parts
from postproc.select import box_mask
from postproc.tools._common import Outputs, output_common_specs, part_file, run_main, unsupported, with_ext
from postproc.write_csv import csv_separator, write_particles_csv, write_table_csv
from postproc.write_vtk import write_points_vtk

log = logging.getLogger(__name__)

PROGRAM = "partvtkout"


def add_args() -> list[OptionSpec]:
    """Return PartVTKOut's option table."""
    ig, og, cg = "Define input file", "Define output file", "Configuration for output file"
    return [
        OptionSpec("dirdata", PathKind(metavar=" <dir>"),
                   help="Directory with excluded particle data (PartOut_XXX.obi4)",
                   aliases=("dirin",), group=ig),
        OptionSpec("filexml", PathKind(metavar=" <file.xml>"), help="Case XML with mk information", group=ig),
        OptionSpec("first", Int(min=0), help="First PART", group=ig),
        OptionSpec("last", Int(min=0), help="Last PART", group=ig),
        OptionSpec("savevtk", PathKind(metavar=" <file.vtk>"), help="VTK files with excluded particles", group=og),
        OptionSpec("savecsv", PathKind(metavar=" <file.csv>"), help="CSV file with excluded particles", group=og),
        OptionSpec("saveresume", PathKind(metavar=" <file.csv>"), help="CSV file with the summary per PART",
                   group=og),
        *output_common_specs(og),
        OptionSpec("onlypos", Tuple(6, ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax")),
                   help="Keep particles inside these limits", group=cg),
        OptionSpec("onlynew", Flag, help="Store only the particles excluded in each PART", group=cg),
        OptionSpec("onlyzone", Text(), help="VRes zone (not yet)", group=cg),
        OptionSpec("limitpos", Tuple(6, ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax")),
                   help="Change limits of simulation (not yet)", group=cg),
        OptionSpec("limitrhop", Tuple(2, ("min", "max")), help="Change limits of rhop (not yet)", group=cg),
    ]


def _concat(recs: list[PartOut]) -> PartOut:
    if not recs:
        z = np.zeros(0)
        return PartOut(0, 0.0, z.astype(np.uint32), np.zeros((0, 3)), np.zeros((0, 3), np.float32),
                       z.astype(np.float32), z.astype(np.uint8))
    return PartOut(recs[-1].cpart, recs[-1].time, np.concatenate([r.idp for r in recs]),
                   np.concatenate([r.pos for r in recs]), np.concatenate([r.vel for r in recs]),
                   np.concatenate([r.rhop for r in recs]), np.concatenate([r.motive for r in recs]))


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    unsupported(opts, ("onlyzone", "limitpos", "limitrhop"), PROGRAM)
    check_range(opts.first, opts.last)
    if not opts.dirdata:
        raise ConfigError("no input: give -dirdata <dir> (the folder with PartOut_XXX.obi4)")
    if not (opts.savevtk or opts.savecsv or opts.saveresume):
        raise ConfigError("no output requested: give -savevtk, -savecsv or -saveresume <file>")
    d = Path(opts.dirdata)
    recs = list(iter_partout(d))
    if opts.onlypos is not None:
        recs = [r.__class__(r.cpart, r.time, *(a[box_mask(r.pos, opts.onlypos)] for a in
                                               (r.idp, r.pos, r.vel, r.rhop, r.motive))) for r in recs]
    try:
        part_numbers = [c for c, _ in list_parts(d)]
    except ReadError:
        part_numbers = []  # only PartOut files: use the PARTs that have exclusions
    cparts = sorted(set(part_numbers) | {r.cpart for r in recs})
    cparts = [c for c in cparts if (opts.first is None or c >= opts.first) and (opts.last is None or c <= opts.last)]
    if not cparts:
        raise ReadError(f"{d}: no PART in the requested range")
    by_part: dict[int, list[PartOut]] = {}
    for r in recs:
        by_part.setdefault(r.cpart, []).append(r)
    part_times = _part_times(d, cparts, by_part)
    sep = csv_separator(opts.csvsep)
    resume_rows = []
    total = np.zeros(4, dtype=np.int64)
    csv_cols: list[list[np.ndarray]] = [[] for _ in range(10)]
    for c in cparts:
        new = _concat(by_part.get(c, []))
        counts = np.bincount(new.motive, minlength=4)[:4]
        total += counts
        shown = new if opts.onlynew else _concat([r for r in recs if r.cpart <= c])
        if opts.savevtk:
            write_points_vtk(outputs.target(part_file(opts.savevtk, c, ".vtk")), shown.pos,
                             {"Idp": shown.idp, "Vel": shown.vel, "Rhop": shown.rhop, "Motive": shown.motive})
        if opts.savecsv and len(new.idp):
            for k, a in enumerate((np.full(len(new.idp), c), np.full(len(new.idp), new.time), new.idp,
                                   new.pos[:, 0], new.pos[:, 1], new.pos[:, 2], new.vel[:, 0], new.vel[:, 1],
                                   new.vel[:, 2], new.rhop)):
                csv_cols[k].append(a)
        resume_rows.append([c, part_times[c], int(counts[1:].sum()), int(counts[1]), int(counts[2]), int(counts[3]),
                            int(total[1:].sum())])
    if opts.savecsv:
        heads = ["Part", "Time [s]", "Idp", "Pos.x [m]", "Pos.y [m]", "Pos.z [m]", "Vel.x [m/s]", "Vel.y [m/s]",
                 "Vel.z [m/s]", "Rhop [kg/m^3]"]
        cols = [np.concatenate(v) if v else np.zeros(0) for v in csv_cols]
        cols[0], cols[2] = cols[0].astype(np.int64), cols[2].astype(np.int64)
        mot = np.concatenate([r.motive for c in cparts for r in by_part.get(c, [])]) if recs else np.zeros(0, np.uint8)
        write_particles_csv(outputs.target(with_ext(opts.savecsv, ".csv")), cparts[-1], part_times[cparts[-1]],
                            list(zip(heads, cols, strict=True)) + [("Motive", mot.astype(np.int64))], sep)
    if opts.saveresume:
        write_table_csv(outputs.target(with_ext(opts.saveresume, ".csv")),
                        ["Part", "Time [s]", "PartsOut", "OutPos", "OutRhop", "OutMov", "TotalOut"], resume_rows, sep)
    log.info("%d PART(s), %d excluded particle(s)", len(cparts), int(total.sum()))
    return 0


def _part_times(d: Path, cparts: list[int], by_part: dict[int, list[PartOut]]) -> dict[int, float]:
    """Time of each PART: from its PartOut record, else from PartInfo.ibi4 or the Part file."""
    from formats import partdata

    times = {c: by_part[c][0].time for c in cparts if c in by_part}
    missing = [c for c in cparts if c not in times]
    if missing:
        info = d / "PartInfo.ibi4"
        known: dict[int, float] = {}
        if info.is_file():
            _, parts = partdata.read_part_info(info)
            known = {int(p.cpart): float(p.time_step) for p in parts}
        for c in missing:
            if c in known:
                times[c] = known[c]
            else:
                _, pd = partdata.read_part(partdata.part_file_name(d, c))
                times[c] = float(pd.time_step)
    return times


def main(argv: Sequence[str] | None = None) -> int:
    """Run PartVTKOut with DualSPHysics's command line; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="PartVTKOut")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
