"""FlowTool: fluid particles entering and leaving control zones per PART, with volumes and flow rates.

``flowtool -dirdata out/data -fileboxes boxes.txt -savecsv dir/_ResultFlow.csv -savevtk dir/Boxes.vtk``.
For each zone and PART (FlowTool_BoxesTemplate.txt): Nok (fluid particles inside), Nout (particles inside at the
previous PART and excluded since), Input / Output (particles that entered / left since the previous PART), InVel
(mean speed of the entering particles), InVolume = Input dp^3 (dp^2 in 2-D), InFlow = InVolume / interval,
OutVolume, OutFlow. Particles are tracked by id between consecutive PARTs, so no particle is counted twice.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from types import SimpleNamespace

import numpy as np

from formats.dsph_args import Bool01, Choice, Flag, OptionSpec
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError
from formats.units import US_GALLON_M3
from postproc.boxes import Zone, parse_boxes_file, zone_of
from postproc.tools._common import (
    Outputs,
    data_source,
    input_specs,
    load_filtered,
    part_file,
    progress,
    run_main,
    unsupported,
    with_ext,
)
from postproc.write_csv import write_table_csv
from postproc.write_vtk import write_points_vtk

log = logging.getLogger(__name__)

PROGRAM = "flowtool"
#: -units: -> (volume label, flow label, factor from m^3 to the volume unit, factor from m^3/s to the flow unit)
UNITS = {
    "0": ("m^3", "m^3/s", 1.0, 1.0),
    "1": ("l", "l/s", 1.0e3, 1.0e3),
    "2": ("gal", "gal/s", 1.0 / US_GALLON_M3, 1.0 / US_GALLON_M3),
    "3": ("gal", "gal/min", 1.0 / US_GALLON_M3, 60.0 / US_GALLON_M3),
}
FIELDS = ("Nok", "Nout", "Input", "Output", "InVel", "InVolume", "InFlow", "OutVolume", "OutFlow")


def add_args() -> list[OptionSpec]:
    """Return FlowTool's option table."""
    og = "Define output file"
    return [
        *input_specs(),
        OptionSpec("fileboxes", PathKind(metavar=" <file>"), help="File with the zones (BOX @name + 8 vertices)",
                   group="Define input file"),
        OptionSpec("templates", Flag, help="Create an example boxes file (not yet)", group=og),
        OptionSpec("savecsv", PathKind(metavar=" <file.csv>"), help="CSV with particles entering/leaving the zones",
                   group=og),
        OptionSpec("units", Choice(tuple(UNITS)), default="0",
                   help="Units of volume and flow (0: m^3 and m^3/s, 1: l/s, 2: gal/s, 3: gal/min)", group=og),
        OptionSpec("savevtk", PathKind(metavar=" <file.vtk>"), help="VTK files with fluid particles and their zone",
                   group=og),
        OptionSpec("createdirs", Bool01, default=True, help="Creates full path for output files", group=og),
        OptionSpec("thousands", Bool01, default=False, help="Thousands separator (not yet)", group=og),
        OptionSpec("csvsep", Bool01, default=False, help="Separator in CSV files (0=semicolon, 1=comma)", group=og),
    ]


def flow_series(parts: Sequence[tuple[int, float, np.ndarray, np.ndarray, np.ndarray]], zones: list[Zone],
                dp: float, dim: int) -> list[dict[str, np.ndarray]]:
    """Compute the FlowTool fields per PART from ``(cpart, time, idp, pos, vel)`` of the fluid particles.

    Returns one dict per PART: field name -> (Z,) values in SI units (m^3, m^3/s, m/s).
    """
    out = []
    prev_in: np.ndarray | None = None  # (maxid, Z) membership at the previous PART
    prev_present: np.ndarray | None = None
    prev_t = 0.0
    cell_vol = dp**dim
    for _cpart, t, idp, pos, vel in parts:
        nz = len(zones)
        memb = zone_of(zones, pos)  # (N, Z)
        nid = int(idp.max()) + 1 if len(idp) else 0
        size = max(nid, 0 if prev_in is None else len(prev_in))
        now_in = np.zeros((size, nz), dtype=bool)
        now_in[idp] = memb
        present = np.zeros(size, dtype=bool)
        present[idp] = True
        res = {k: np.zeros(nz) for k in FIELDS}
        res["Nok"] = memb.sum(axis=0).astype(float)
        if prev_in is not None:
            pin = np.zeros((size, nz), dtype=bool)
            pin[: len(prev_in)] = prev_in
            ppres = np.zeros(size, dtype=bool)
            ppres[: len(prev_present)] = prev_present
            gone = ~present[:, None] & pin
            entered = now_in & ~pin
            left = pin & present[:, None] & ~now_in
            res["Nout"] = gone.sum(axis=0).astype(float)
            res["Input"] = entered.sum(axis=0).astype(float)
            res["Output"] = left.sum(axis=0).astype(float)
            speed = np.zeros(size)
            speed[idp] = np.linalg.norm(vel, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                res["InVel"] = np.where(res["Input"] > 0, (entered * speed[:, None]).sum(axis=0) /
                                        np.maximum(res["Input"], 1), 0.0)
            dt = t - prev_t
            res["InVolume"] = res["Input"] * cell_vol
            res["OutVolume"] = res["Output"] * cell_vol
            if dt > 0:
                res["InFlow"] = res["InVolume"] / dt
                res["OutFlow"] = res["OutVolume"] / dt
        out.append(res)
        prev_in, prev_present, prev_t = now_in, present, t
    return out


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    unsupported(opts, ("templates",), PROGRAM)
    if opts.thousands:
        raise ConfigError("-thousands:1 is not supported yet")
    if not opts.fileboxes:
        raise ConfigError("no zones: give -fileboxes <file.txt>")
    if not (opts.savecsv or opts.savevtk):
        raise ConfigError("no output requested: give -savecsv <file.csv> and/or -savevtk <file.vtk>")
    zones = parse_boxes_file(opts.fileboxes)
    meta, files = data_source(opts)
    vol_u, flow_u, vf, ff = UNITS[opts.units]
    series = []
    for cpart, path in progress(files, "FlowTool"):
        part = load_filtered(path, meta, opts, types=frozenset({"fluid"}))
        series.append((cpart, part.time, part.idp, part.pos, part.vel))
        if opts.savevtk:
            memb = zone_of(zones, part.pos)
            zone_id = np.where(memb.any(axis=1), memb.argmax(axis=1) + 1, 0).astype(np.int32)
            write_points_vtk(outputs.target(part_file(opts.savevtk, cpart, ".vtk")), part.pos,
                             {"Idp": part.idp, "Vel": part.vel, "Zone": zone_id})
        log.info("  Part_%04d  t=%.6g s  fluid=%d", cpart, part.time, part.n)
    results = flow_series(series, zones, meta.dp, meta.dim)
    if opts.savecsv:
        units = {"InVel": " [m/s]", "InVolume": f" [{vol_u}]", "OutVolume": f" [{vol_u}]", "InFlow": f" [{flow_u}]",
                 "OutFlow": f" [{flow_u}]"}
        scale = {"InVolume": vf, "OutVolume": vf, "InFlow": ff, "OutFlow": ff}
        header = ["Part", "Time [s]"] + [f"{f}_{z.name}{units.get(f, '')}" for z in zones for f in FIELDS]
        rows = []
        for (cpart, t, *_), res in zip(series, results, strict=True):
            row: list[object] = [int(cpart), t]
            for k in range(len(zones)):
                for f in FIELDS:
                    v = res[f][k] * scale.get(f, 1.0)
                    row.append(int(v) if f in ("Nok", "Nout", "Input", "Output") else float(v))
            rows.append(row)
        sep = "," if opts.csvsep else ";"
        write_table_csv(outputs.target(with_ext(opts.savecsv, ".csv")), header, rows, sep)
    log.info("%d PART(s), %d zone(s) processed", len(series), len(zones))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run FlowTool with DualSPHysics's command line; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="FlowTool")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
