"""part2hdf5: export a Part series (with filters) to one HDF5 file with units and case metadata.

``part2hdf5 -dirdata out/data -onlytype:-all,+fluid -first:10 -savehdf5 out/fluid.h5``; the layout is described in
postproc.write_hdf5.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator, Sequence
from types import SimpleNamespace

from formats.dsph_args import Bool01, IncludeExclude, OptionSpec
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError
from postproc.reader import Part
from postproc.tools._common import (
    Outputs,
    data_source,
    filter_specs,
    input_specs,
    load_filtered,
    progress,
    run_main,
    with_ext,
)
from postproc.write_hdf5 import HDF5_VARS, write_parts_hdf5

log = logging.getLogger(__name__)

PROGRAM = "part2hdf5"


def add_args() -> list[OptionSpec]:
    """Return the part2hdf5 option table."""
    og = "Output"
    return [
        *input_specs(),
        *filter_specs(),
        OptionSpec("vars", IncludeExclude(tuple(HDF5_VARS), preset=frozenset(
            ("idp", "pos", "vel", "rhop", "press", "type", "mk"))), help="Datasets stored per PART", group=og),
        OptionSpec("savehdf5", PathKind(metavar=" <file.h5>"), help="Output HDF5 file", group=og),
        OptionSpec("compression", Bool01, default=True, help="gzip compression of the datasets", group=og),
        OptionSpec("createdirs", Bool01, default=True, help="Creates full path for output files", group=og),
    ]


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    if not opts.savehdf5:
        raise ConfigError("no output requested: give -savehdf5 <file.h5>")
    meta, files = data_source(opts)

    def parts() -> Iterator[Part]:
        for _c, path in progress(files, "part2hdf5"):
            yield load_filtered(path, meta, opts)

    order = [v for v in HDF5_VARS if v in opts.vars]
    target = outputs.target(with_ext(opts.savehdf5, ".h5") if not opts.savehdf5.endswith(".hdf5") else opts.savehdf5)
    n = write_parts_hdf5(target, parts(), meta, order, compression=opts.compression)
    log.info("%d PART(s) written to %s", n, target)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run part2hdf5; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="Part2HDF5")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
