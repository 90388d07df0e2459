"""Write CSV files in DualSPHysics's layouts (``;`` separator, header with units) so existing spreadsheets work.

Layouts (``shared/reference/case-xml.md`` section 6.12):

* particle CSV (PartVTK ``-savecsv``): a summary line with the PART number and time, a blank line, then one header
  row ``Pos.x [m];...;`` and one row per particle; every cell is followed by the separator (JOutputCsv style),
  floats ``%15.7E``, doubles ``%20.12E``, integers ``%u``;
* MeasureTool ``-savecsv``: three position rows (`` ;PosX [m]:;x0;x1...``), then ``Part;Time [s];Var_0 [unit];...``
  and one row per PART;
* plain tables (FlowTool, PartVTKOut resume, velocity planes): one header row and data rows.

All files are written atomically; ``sep`` is ``;`` (``-csvsep:0``, default) or ``,`` (``-csvsep:1``).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from formats.atomic import atomic_write
from formats.errors import ReadError

__all__ = [
    "csv_separator",
    "fmt_num",
    "read_measure_csv",
    "read_table_csv",
    "write_measure_csv",
    "write_particles_csv",
    "write_table_csv",
]


def csv_separator(csvsep: bool | int) -> str:
    """Return the separator for ``-csvsep:<0/1>`` (0 = semicolon, 1 = comma)."""
    return "," if int(csvsep) else ";"


def fmt_num(v: float) -> str:
    """Format a number compactly (``%.7g``; integers as integers) for tables and MeasureTool files."""
    if isinstance(v, int | np.integer):
        return str(int(v))
    f = float(v)
    if np.isnan(f):
        return "nan"
    return f"{f:.7g}"


def _fmt_for(a: np.ndarray) -> str:
    if a.dtype.kind in "iub":
        return "%d"
    return "%20.12E" if a.dtype == np.float64 else "%15.7E"


def write_particles_csv(path: str | os.PathLike, cpart: int, time: float,
                        columns: Sequence[tuple[str, np.ndarray]], sep: str = ";") -> Path:
    """Write one PART's particles: summary line, blank line, header row, one row per particle.

    Args:
        path: output file.
        cpart: PART number; time: its time [s].
        columns: ``(header, (N,) array)`` in output order; headers carry the units (``Vel.x [m/s]``).
        sep: field separator.
    """
    p = Path(path)
    n = len(columns[0][1]) if columns else 0
    for h, a in columns:
        if len(a) != n:
            raise ValueError(f"CSV column '{h}' has {len(a)} values, expected {n}")
    with atomic_write(p, "w") as f:
        f.write(f"Part{sep}{cpart:04d}{sep}Time [s]{sep}{time:.9g}{sep}Np{sep}{n}{sep}\n\n")
        f.write(sep.join(h for h, _ in columns) + sep + "\n")
        if n:
            fmt = sep.join(_fmt_for(np.asarray(a)) for _, a in columns) + sep
            data = np.column_stack([np.asarray(a, dtype=np.float64) if np.asarray(a).dtype.kind == "f"
                                    else np.asarray(a, dtype=np.int64) for _, a in columns]) \
                if all(np.asarray(a).dtype.kind == "f" for _, a in columns) else None
            buf = io.StringIO()
            if data is not None:
                np.savetxt(buf, data, fmt=fmt)
            else:
                rec = np.rec.fromarrays([np.asarray(a) for _, a in columns])
                np.savetxt(buf, rec, fmt=fmt)
            f.write(buf.getvalue())
    return p


def write_measure_csv(path: str | os.PathLike, points: np.ndarray, column: str, unit: str,
                      cparts: Sequence[int], times: Sequence[float], values: np.ndarray, sep: str = ";") -> Path:
    """Write a MeasureTool time history: position rows, then ``Part;Time [s];<column>_<i> [unit]`` rows.

    Args:
        path: output file.
        points: (M, 3) measuring positions [m].
        column: column stem (``Vel.x``, ``Press``, ``Kcorr``).
        unit: unit text without brackets (empty: no unit).
        cparts, times: PART numbers and times (T values).
        values: (T, M) values.
    """
    p = Path(path)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    vals = np.asarray(values, dtype=np.float64).reshape(len(cparts), len(pts))
    u = f" [{unit}]" if unit else ""
    with atomic_write(p, "w") as f:
        for k, lab in enumerate(("PosX", "PosY", "PosZ")):
            f.write(f" {sep}{lab} [m]:{sep}" + sep.join(fmt_num(v) for v in pts[:, k]) + "\n")
        f.write(f"Part{sep}Time [s]{sep}" + sep.join(f"{column}_{i}{u}" for i in range(len(pts))) + "\n")
        for c, t, row in zip(cparts, times, vals, strict=True):
            f.write(f"{int(c)}{sep}{fmt_num(t)}{sep}" + sep.join(fmt_num(v) for v in row) + "\n")
    return p


def write_table_csv(path: str | os.PathLike, header: Sequence[str], rows: Sequence[Sequence[object]],
                    sep: str = ";", preamble: Sequence[str] = ()) -> Path:
    """Write a plain table: optional preamble lines, one header row, rows of numbers or text."""
    p = Path(path)
    with atomic_write(p, "w") as f:
        for line in preamble:
            f.write(line + "\n")
        f.write(sep.join(header) + "\n")
        for r in rows:
            f.write(sep.join(v if isinstance(v, str) else fmt_num(v) for v in r) + "\n")
    return p


def _lines(path: str | os.PathLike) -> list[str]:
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ReadError(f"{p}: cannot read ({exc.strerror or exc})") from None


def read_measure_csv(path: str | os.PathLike, sep: str = ";") -> tuple[np.ndarray, list[str], np.ndarray]:
    """Parse a MeasureTool CSV back: ``(points (M,3), column headers, data (T, 2+M))`` (for checks and tests)."""
    lines = _lines(path)
    if len(lines) < 4:
        raise ReadError(f"{path}: expected 3 position rows and a header, found {len(lines)} lines")
    pts = np.array([[float(v) for v in ln.split(sep)[2:]] for ln in lines[:3]]).T
    header = lines[3].split(sep)
    data = np.array([[float(v) for v in ln.split(sep)] for ln in lines[4:] if ln.strip()]).reshape(-1, len(header))
    return pts, header, data


def read_table_csv(path: str | os.PathLike, sep: str = ";", skip: int = 0) -> tuple[list[str], list[list[str]]]:
    """Parse a plain CSV table (header row after ``skip`` lines) into header and rows of strings."""
    lines = [ln for ln in _lines(path)[skip:]]
    if not lines:
        raise ReadError(f"{path}: empty CSV file")
    rows = [ln.rstrip(sep).split(sep) for ln in lines[1:] if ln.strip()]
    return lines[0].rstrip(sep).split(sep), rows
