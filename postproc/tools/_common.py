"""Shared pieces of the post-processing CLIs: common options, output naming, the run wrapper and exit codes.

Every tool prints ``Finished execution (code=N).`` at the end as the DualSPHysics tools do, so scripts and
DesignSPHysics that look for that line keep working. Errors the user can fix are one line on stderr; exit codes
are 1 (bad input), 2 (bad usage) as in the rest of the toolchain.
"""

from __future__ import annotations

import logging
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import SimpleNamespace

from formats.atomic import make_dirs, remove_created
from formats.dsph_args import (
    Bool01,
    Fields,
    Flag,
    Float,
    Int,
    IntRanges,
    OptionSpec,
    Tuple,
    help_text,
    onlytype_kind,
    parse_dsph_args,
)
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError, ReadError, ToolchainError, WriteError
from postproc.reader import CaseMeta, Part, _progress, check_range, list_parts, read_case_meta, read_part
from postproc.select import particle_mask

__all__ = [
    "Outputs",
    "data_source",
    "filter_specs",
    "input_specs",
    "output_common_specs",
    "part_file",
    "physics_specs",
    "run_main",
    "types_of",
    "unsupported",
    "with_ext",
]

VERSION = "warpsph-postproc 0.1.0"


def input_specs(filedata: bool = True, files: bool = True) -> list[OptionSpec]:
    """Options to select the input data (``-dirdata``, ``-filexml``, ``-first``/``-last``, ...)."""
    g = "Define input file"
    specs = [
        OptionSpec("dirdata", PathKind(metavar=" <dir>"), help="Directory with particle data (Part_XXXX.bi4)",
                   aliases=("dirin",), group=g),
    ]
    if filedata:
        specs.append(OptionSpec("filedata", PathKind(metavar=" <file>"), help="File with particle data (file.bi4)",
                                group=g))
    specs += [
        OptionSpec("filexml", PathKind(metavar=" <file.xml>"),
                   help="Case XML with mk and kernel information ('AUTO': the XML beside the data)", group=g),
        OptionSpec("first", Int(min=0), help="First PART to process", group=g),
        OptionSpec("last", Int(min=0), help="Last PART to process", group=g),
    ]
    if files:
        specs.append(OptionSpec("files", IntRanges(), help="PART numbers to process (e.g. 0,5,10-20)", group=g))
    specs.append(OptionSpec("threads", Int(min=0), default=0, group=g,
                            help="Accepted for compatibility; numpy vectorisation sets the parallelism"))
    return specs


def filter_specs(group: str = "Filters") -> list[OptionSpec]:
    """Particle filters (``-onlytype``, ``-onlymk``, ``-onlyid``, ``-onlypos``)."""
    return [
        OptionSpec("onlypos", Tuple(6, ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax")),
                   help="Keep particles inside these limits", group=group),
        OptionSpec("onlymk", IntRanges(), help="Keep particles with these mk values", group=group),
        OptionSpec("onlyid", IntRanges(), help="Keep particles with these ids", group=group),
        OptionSpec("onlytype", onlytype_kind(), help="Keep particles of these types", group=group),
    ]


def output_common_specs(group: str = "Define output file") -> list[OptionSpec]:
    """``-createdirs`` and ``-csvsep`` (defaults of DsphConfig.xml: 1 and 0)."""
    return [
        OptionSpec("createdirs", Bool01, default=True, help="Creates full path for output files", group=group),
        OptionSpec("csvsep", Bool01, default=False, help="Separator in CSV files (0=semicolon, 1=comma)",
                   group=group),
    ]


def physics_specs(group: str = "Parameters for acceleration or vorticity") -> list[OptionSpec]:
    """Viscosity/gravity/interaction-distance options (accepted; used only by variables that need them)."""
    return [
        OptionSpec("viscoart", Fields(1, 2, (Float(min=0.0), Float(min=0.0)), metavar=":v[:vbf]"),
                   help="Artificial viscosity [0-1] (vbf: ViscoBoundFactor); only for ace/vor, not supported yet",
                   group=group),
        OptionSpec("viscolam", Fields(1, 2, (Float(min=0.0), Float(min=0.0)), metavar=":v[:vbf]"),
                   help="Laminar viscosity (vbf: ViscoBoundFactor); only for ace/vor, not supported yet", group=group),
        OptionSpec("viscoauto", Flag, help="Viscosity from the data files (default); only for ace/vor", group=group),
        OptionSpec("gravity", Tuple(3, ("x", "y", "z")),
                   help="Gravity value [m/s^2]; only for ace/vor, not supported yet", group=group),
        OptionSpec("distinter_2h", Float(min=0.0), default=1.0,
                   help="Coefficient of 2h giving the interaction distance", group=group),
        OptionSpec("distinter", Float(min=0.0), help="Absolute interaction distance [m]", group=group),
    ]


def unsupported(opts: SimpleNamespace, names: Sequence[str], tool: str) -> None:
    """Raise ConfigError for options the tool accepts in its table but does not implement yet."""
    for n in names:
        if n in opts.given:
            raise ConfigError(f"{tool}: option -{n} is not supported yet")


def with_ext(base: str, ext: str) -> Path:
    """Return ``base`` with extension ``ext`` (``.vtk``), keeping it when already present (case-insensitive)."""
    p = Path(base)
    return p if p.suffix.lower() == ext.lower() else Path(str(p) + ext)


def part_file(base: str, cpart: int, ext: str) -> Path:
    """Per-PART output name: ``dir/PartFluid`` or ``dir/PartFluid.vtk`` -> ``dir/PartFluid_0000.vtk``."""
    p = Path(base)
    stem = str(p.with_suffix("")) if p.suffix.lower() == ext.lower() else str(p)
    return Path(f"{stem}_{cpart:04d}{ext}")


class Outputs:
    """Track the files and folders a tool run creates so a failure removes them (and nothing the user had).

    Files named on the command line are replaced when they exist (DualSPHysics tools overwrite their outputs, and
    the DamBreak script's "execute post-processing" option relies on it); they are written atomically, so an
    interrupted run leaves either the old or the new file.

    Args:
        createdirs: create missing output folders (``-createdirs:1``); otherwise a missing folder is an error.
    """

    def __init__(self, createdirs: bool = True) -> None:
        self.createdirs = createdirs
        self.created_files: list[Path] = []
        self.created_dirs: list[Path] = []

    def target(self, path: str | os.PathLike) -> Path:
        """Return ``path`` ready for writing (folder present), remembering it for rollback when it is new."""
        p = Path(path)
        if p.is_dir():
            raise WriteError(f"{p}: is a folder; expected an output file name")
        parent = p.parent
        if not parent.is_dir():
            if not self.createdirs:
                raise WriteError(f"{p}: folder {parent} does not exist (use -createdirs:1 to create it)")
            make_dirs(parent, self.created_dirs)
        if not p.exists() and p not in self.created_files:
            self.created_files.append(p)
        return p

    def rollback(self) -> None:
        """Remove the files, then the empty folders, this run created."""
        remove_created(self.created_files, self.created_dirs)


def run_main(program: str, spec: Sequence[OptionSpec], body: Callable[[SimpleNamespace, Outputs], int],
             argv: Sequence[str] | None, positionals: Sequence[str] = (), title: str = "") -> int:
    """Parse ``argv`` with ``spec``, run ``body``, print errors as one line and the DualSPHysics end line.

    Args:
        program: executable name (help text, messages).
        spec: the option table.
        body: ``body(opts, outputs) -> exit code``; it registers output files with ``outputs.target``.
        argv: arguments (None: ``sys.argv[1:]``).
        positionals: positional argument names.
        title: first line printed (tool name and version).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout)
    print(f"\n{title or program} ({VERSION})\n{'=' * (len(title or program) + len(VERSION) + 3)}")
    outputs: Outputs | None = None
    try:
        opts = parse_dsph_args(argv, spec, positionals=positionals)
        if opts.help or not argv:
            print(help_text(spec, program=program, positionals=positionals))
            code = 0
        elif opts.ver:
            print(f"{program} {VERSION}")
            code = 0
        else:
            outputs = Outputs(getattr(opts, "createdirs", True))
            code = body(opts, outputs)
    except ToolchainError as exc:
        if outputs is not None:
            outputs.rollback()
        print(f"{program}: error: {exc}", file=sys.stderr)
        code = int(getattr(exc, "exit_code", 1))  # 1 input, 2 usage (ConfigError), 3 simulation
    except KeyboardInterrupt:
        if outputs is not None:
            outputs.rollback()
        print(f"{program}: interrupted", file=sys.stderr)
        code = 130
    print(f"\nFinished execution (code={code}).")
    return code


def types_of(opts: SimpleNamespace) -> frozenset[str] | None:
    """The -onlytype selection, None when every type is selected (no filter)."""
    t = getattr(opts, "onlytype", None)
    if t is None or t == frozenset(("fixed", "moving", "floating", "fluid")):
        return None
    return t



def data_source(opts: SimpleNamespace) -> tuple[CaseMeta, list[tuple[int, Path]]]:
    """Resolve ``-dirdata``/``-filedata``, ``-filexml``, ``-first``/``-last``/``-files`` to the case and its files."""
    check_range(opts.first, opts.last)
    filedata = getattr(opts, "filedata", None)
    if filedata:
        p = Path(filedata)
        if not p.is_file():
            raise ReadError(f"{p}: particle data file not found (-filedata)")
        meta = read_case_meta(p.parent, opts.filexml, sample=p)
        m = re.search(r"_(\d{4,})\.bi4$", p.name)
        return meta, [(int(m.group(1)) if m else 0, p)]
    if not opts.dirdata:
        raise ConfigError("no input: give -dirdata <dir> (the folder with Part_XXXX.bi4) or -filedata <file>")
    meta = read_case_meta(opts.dirdata, opts.filexml)
    files = list_parts(opts.dirdata, opts.first, opts.last)
    sel = getattr(opts, "files", None)
    if sel:
        files = [(c, f) for c, f in files if c in set(sel)]
        if not files:
            raise ReadError(f"{opts.dirdata}: none of the PARTs given by -files is present")
    return meta, files


def load_filtered(path: Path, meta: CaseMeta, opts: SimpleNamespace, types: frozenset[str] | None = None) -> Part:
    """Read one PART and apply -onlytype/-onlymk/-onlyid/-onlypos of ``opts`` (``types`` overrides -onlytype)."""
    part = read_part(path, meta)
    mask = particle_mask(part, types=types if types is not None else types_of(opts),
                         mks=getattr(opts, "onlymk", None), ids=getattr(opts, "onlyid", None),
                         box=getattr(opts, "onlypos", None))
    return part if mask is None else part.subset(mask)


def progress(items: Sequence, desc: str) -> Sequence:
    """A tqdm bar over a Part series when stderr is a terminal."""
    return _progress(items, len(items), desc, None)
