"""PartVTK: particles of each PART to VTK / CSV / ASCII files, with DualSPHysics's options.

``partvtk -dirdata out/data -savevtk out/particles/PartFluid -onlytype:-all,+fluid`` writes
``out/particles/PartFluid_0000.vtk``, ... Filters and ``-vars`` given after an output option configure that output
("configuration for each output file" in the PartVTK help); those given before the first output apply to all.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from formats.dsph_args import Bool01, OptionSpec, Text, Tuple, parse_dsph_args
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError
from postproc.particle_vars import columns_for, partvtk_vars_kind
from postproc.reader import CaseMeta, Part, read_part
from postproc.select import particle_mask
from postproc.tools._common import (
    Outputs,
    data_source,
    filter_specs,
    input_specs,
    output_common_specs,
    part_file,
    physics_specs,
    progress,
    run_main,
    unsupported,
)
from postproc.write_csv import csv_separator, write_particles_csv
from postproc.write_vtk import write_points_vtk

log = logging.getLogger(__name__)

PROGRAM = "partvtk"
_OUT = "Define output file"
_CFG = "Configuration for each output file"

_OUTPUT_KINDS = {"savevtk": ".vtk", "saveascii": ".asc", "savecsv": ".csv"}
_PER_OUTPUT = ("onlypos", "onlyvel", "onlymk", "onlyid", "onlytype", "vars")


def add_args() -> list[OptionSpec]:
    """Return PartVTK's option table."""
    return [
        *input_specs(),
        OptionSpec("continue", Bool01, default=False, help="Process only PARTs whose VTK file does not exist yet",
                   group="Define input file"),
        OptionSpec("move", Tuple(3, ("x", "y", "z")), help="Particles are moved using this offset [m]",
                   group="Define input file"),
        *physics_specs(),
        OptionSpec("savevtk", PathKind(metavar=" <file.vtk>"), help="VTK (polydata) files with particles",
                   group=_OUT),
        OptionSpec("saveascii", PathKind(metavar=" <file.asc>"), help="ASCII files without headers", group=_OUT),
        OptionSpec("savecsv", PathKind(metavar=" <file.csv>"), help="CSV files to use with calculation sheets",
                   group=_OUT),
        OptionSpec("savestatscsv", PathKind(metavar=" <file.csv>"), help="CSV files with statistics (not yet)",
                   group=_OUT),
        OptionSpec("saveenergy", PathKind(metavar=" <file.csv>"), help="CSV file with energy (not yet)",
                   group=_OUT),
        *output_common_specs(_OUT),
        *filter_specs(_CFG),
        OptionSpec("onlyposfile", PathKind(metavar=" <filters.xml>"), help="XML file with filters (not yet)",
                   group=_CFG),
        OptionSpec("onlyvel", Tuple(2, ("vmin", "vmax")), help="Keep particles with |vel| in [vmin, vmax]",
                   group=_CFG),
        OptionSpec("onlyzone", Text(), help="VRes zone of selected particles (not yet)", group=_CFG),
        OptionSpec("addbuffzone", Bool01, default=False, help="Include VRes buffer particles (not yet)", group=_CFG),
        OptionSpec("vars", partvtk_vars_kind(), help="Variables to store", group=_CFG),
        OptionSpec("enpotzero", Tuple(3, ("x0", "y0", "z0")), help="Zero position for potential energy (not yet)",
                   group=_CFG),
        OptionSpec("symparts", Bool01, default=False, help="Add mirrored particles of symmetry (not yet)",
                   group=_CFG),
    ]


@dataclass
class OutputSpec:
    """One requested output file series and its own filters."""

    kind: str
    base: str
    filters: dict[str, Any] = field(default_factory=dict)


def collect_outputs(opts: SimpleNamespace, kinds: Sequence[str] = tuple(_OUTPUT_KINDS),
                    per_output: Sequence[str] = _PER_OUTPUT) -> list[OutputSpec]:
    """Group the output options with the filters that follow each of them (defaults: filters before the first)."""
    defaults: dict[str, Any] = {}
    outs: list[OutputSpec] = []
    for name, value in opts.sequence:
        if name in kinds:
            outs.append(OutputSpec(name, value, dict(defaults)))
        elif name in per_output:
            (outs[-1].filters if outs else defaults)[name] = value
    if not outs:
        raise ConfigError(f"no output requested: give {', '.join('-' + k + ' <file>' for k in kinds)}")
    base = parse_dsph_args([], add_args())  # spec defaults, for filters given neither before nor after
    for o in outs:
        o.filters = {**{k: getattr(base, k) for k in per_output if k not in o.filters}, **o.filters}
    return outs


def _mask(part: Part, f: dict[str, Any]) -> np.ndarray | None:
    t = f.get("onlytype")
    types = None if t is None or t == frozenset(("fixed", "moving", "floating", "fluid")) else t
    mask = particle_mask(part, types=types, mks=f.get("onlymk"), ids=f.get("onlyid"), box=f.get("onlypos"))
    if f.get("onlyvel") is not None:
        vmin, vmax = f["onlyvel"]
        sp = np.linalg.norm(part.vel, axis=1)
        m = (sp >= vmin) & (sp <= vmax)
        mask = m if mask is None else mask & m
    return mask


def write_part_outputs(part: Part, meta: CaseMeta, outs: Sequence[OutputSpec], outputs: Outputs, sep: str) -> None:
    """Write every requested file of one PART."""
    for o in outs:
        mask = _mask(part, o.filters)
        p = part if mask is None else part.subset(mask)
        cols = columns_for(p, meta, o.filters["vars"], full=part)
        target = outputs.target(part_file(o.base, part.cpart, _OUTPUT_KINDS[o.kind]))
        if o.kind == "savevtk":
            write_points_vtk(target, p.pos, {c.name: c.values for c in cols})
        else:
            columns = [("Pos.x [m]", p.pos[:, 0]), ("Pos.y [m]", p.pos[:, 1]), ("Pos.z [m]", p.pos[:, 2])]
            for c in cols:
                columns += c.csv_columns()
            if o.kind == "savecsv":
                write_particles_csv(target, part.cpart, part.time, columns, sep)
            else:
                _write_ascii(target, columns)


def _write_ascii(path: Path, columns: list[tuple[str, np.ndarray]]) -> None:
    import io

    from formats.atomic import atomic_write

    buf = io.StringIO()
    if len(columns[0][1]):
        fmt = " ".join("%d" if np.asarray(a).dtype.kind in "iub" else "%.7E" for _, a in columns)
        np.savetxt(buf, np.rec.fromarrays([np.asarray(a) for _, a in columns]), fmt=fmt)
    with atomic_write(path, "w") as f:
        f.write(buf.getvalue())


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    unsupported(opts, ("savestatscsv", "saveenergy", "onlyposfile", "onlyzone", "addbuffzone", "enpotzero",
                       "symparts"), PROGRAM)
    outs = collect_outputs(opts)
    meta, files = data_source(opts)
    sep = csv_separator(opts.csvsep)
    done = 0
    for cpart, path in progress(files, "PartVTK"):
        if getattr(opts, "continue") and all(part_file(o.base, cpart, _OUTPUT_KINDS[o.kind]).exists() for o in outs):
            continue
        part = read_part(path, meta)
        if opts.move is not None:
            part.pos = part.pos + np.asarray(opts.move)
        write_part_outputs(part, meta, outs, outputs, sep)
        log.info("  Part_%04d  t=%.6g s  np=%d", cpart, part.time, part.n)
        done += 1
    log.info("%d PART(s) processed", done)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run PartVTK with DualSPHysics's command line; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="PartVTK")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
