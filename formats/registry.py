"""Format name -> extensions and reader (meshio style): ``read(path, fmt=None)`` picks the reader by extension and,
for JBinaryData files, by the header's file code (``.ibi4`` is both Part_Head and PartInfo)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import casexml, jbinary, partdata, vtk
from .errors import ReadError

__all__ = ["FORMATS", "Format", "format_of", "read", "register_format"]


@dataclass(frozen=True)
class Format:
    """One readable format: its name, file extensions, JBinaryData code (if any) and reader."""

    name: str
    extensions: tuple[str, ...]
    reader: Callable[[str | os.PathLike], Any]
    code: str | None = None


FORMATS: dict[str, Format] = {}


def register_format(fmt: Format) -> None:
    """Add (or replace) a format."""
    FORMATS[fmt.name] = fmt


for _f in (
    Format("part", (".bi4",), partdata.read_part, partdata.CODE_PART),
    Format("partinfo", (".ibi4",), partdata.read_part_info, partdata.CODE_PARTINFO),
    Format("parthead", (".ibi4",), partdata.read_part_head, partdata.CODE_HEAD),
    Format("partout", (".obi4",), partdata.read_partout, partdata.CODE_PARTOUT),
    Format("casexml", (".xml",), casexml.read_case_xml),
    Format("vtk", (".vtk",), vtk.read),
):
    register_format(_f)


def format_of(path: str | os.PathLike) -> Format:
    """The format of a file: by extension, then by the JBinaryData header code when several formats share it."""
    p = Path(path)
    ext = p.suffix.lower()
    cands = [f for f in FORMATS.values() if ext in f.extensions]
    if not cands:
        known = sorted({e for f in FORMATS.values() for e in f.extensions})
        raise ReadError(f"{p}: unknown file extension {ext!r}; known: {', '.join(known)}")
    if len(cands) == 1 and cands[0].code is None:
        return cands[0]
    code = jbinary.read_header(p).code
    for f in cands:
        if f.code == code:
            return f
    raise ReadError(f"{p}: JBinaryData code {code!r} is not one of "
                    f"{', '.join(str(f.code) for f in cands)} expected for {ext}")


def read(path: str | os.PathLike, fmt: str | None = None) -> Any:
    """Read a file with the reader of ``fmt`` (a FORMATS name) or of the detected format."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise ReadError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
        return FORMATS[fmt].reader(path)
    return format_of(path).reader(path)
