"""``gencase`` command line, with GenCase 5.4's syntax: ``gencase <Case>_Def <dirout>/<Case> -save:all``.

Forms (GenCase_Help.out): ``gencase config_in config_out``, ``gencase config_inout`` (same name in and out) and
``gencase config_in <str>*<str>`` ('*' stands for the input name). Options are case-insensitive; ``.xml`` on the
names is optional. The log goes to stdout (and ``<out>.out``); an error is one line on stderr and exit code 1 (bad
input) or 2 (bad option); ``-debug`` adds the traceback.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from formats.dsph_args import (
    Bool01,
    Flag,
    Float,
    IncludeExclude,
    Int,
    OptionSpec,
    Positional,
    Text,
    help_text,
    parse_dsph_args,
)
from formats.errors import ConfigError, ToolchainError

from . import DEFAULT_SAVE, run
from .write import APP_NAME, SAVE_CHOICES

__all__ = ["SPEC", "console", "main"]

SPEC = (
    OptionSpec("save", IncludeExclude(choices=SAVE_CHOICES, preset=DEFAULT_SAVE, groups={"bi4": ("bi",)}),
               help="output formats: +/-all, vtkcells, vtkfreept, vtkall, vtkbound, vtkfluid; none or minimum = "
                    "only Case.xml/.bi4 (preselected: bi,vtkcells,vtkfreept)"),
    OptionSpec("dp", Float(min=0.0), help="distance between particles (overrides <definition dp>)"),
    OptionSpec("evars", Text(), help="new values for variables of the XML, e.g. -evars:Dp=0.56:SizeX=2.3"),
    OptionSpec("threads", Int(min=0), help="number of threads (accepted; gencase uses numpy's threads)"),
    OptionSpec("createdirs", Bool01, default=True, help="create the output folder and its parents (default 1)"),
    OptionSpec("overwrite", Flag, help="replace output files that exist already (default: refuse)"),
    OptionSpec("debug", Text(bare="0"), help="on errors, print the Python traceback too"),
    OptionSpec("save3vtk", Bool01, help="not supported (GenCase's 3 extra copies of the VTK files)"),
    OptionSpec("clean", Flag, help="not supported (GenCase saves a clean copy of the configuration XML)"),
    OptionSpec("templates", Flag, help="not supported (GenCase writes its template files)"),
)
POSITIONALS = (Positional("config_in", help="case definition <Case>_Def[.xml]"),
               Positional("config_out", required=False, help="output <dirout>/<Case>"))


def _strip_xml(name: str) -> str:
    return name[:-4] if name.lower().endswith(".xml") else name


def _rewrite_save(argv: Sequence[str]) -> list[str]:
    """``-save:none`` and ``-save:minimum`` (only the case files) as the selection list ``-all,+bi``."""
    out = []
    for tok in argv:
        head, sep, value = tok.partition(":")
        if sep and head.lower() == "-save":
            items = [("-all,+bi" if t.strip().lower() in ("none", "minimum", "+none", "+minimum") else t)
                     for t in value.split(",")]
            tok = f"{head}:{','.join(items)}"
        out.append(tok)
    return out


def _evars(text: str | None) -> dict[str, float | str]:
    out: dict[str, float | str] = {}
    if not text:
        return out
    for item in text.split(":"):
        if not item.strip():
            continue
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise ConfigError(f"-evars:{text}: '{item}' is not NAME=VALUE (e.g. -evars:Dp=0.56:SizeX=2.3)")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            out[name.strip()] = value
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run GenCase with DualSPHysics arguments; returns the exit code (0 ok, 1 bad input, 2 bad option)."""
    args = list(sys.argv[1:] if argv is None else argv)
    debug = any(a.lower().startswith("-debug") for a in args)
    try:
        ns = parse_dsph_args(_rewrite_save(args), SPEC, positionals=POSITIONALS)
        if ns.help or not args:
            print(help_text(SPEC, program="gencase", positionals=POSITIONALS))
            return 0
        if ns.ver:
            print(APP_NAME)
            return 0
        for unsupported in ("save3vtk", "clean", "templates"):
            if unsupported in ns.given and getattr(ns, unsupported):
                raise ConfigError(f"-{unsupported} is not supported yet")
        cin = _strip_xml(ns.config_in)
        cout = _strip_xml(ns.config_out) if ns.config_out is not None else cin
        if "*" in cout:
            cout = cout.replace("*", Path(cin).name)
        out = Path(cout)
        if not ns.createdirs and not out.parent.is_dir():
            raise ConfigError(f"{out.parent}: output folder does not exist and -createdirs:0 was given")
        run(cin, out, save=ns.save, dp=ns.dp, evars=_evars(ns.evars), overwrite=ns.overwrite, echo=print)
        return 0
    except ToolchainError as exc:
        if debug:
            traceback.print_exc()
        print(f"gencase: error: {exc}", file=sys.stderr)
        return exc.exit_code


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    console()
