"""DualSPHysics particle files on the JBinaryData container: Case.bi4, Part_XXXX.bi4, PartInfo.ibi4, Part_Head.ibi4
and PartOut_XXX.obi4 (``bi4-format.md`` Part B), as dataclasses with numpy arrays.

Each file kind is described once by an ordered field table (file name, JBinaryData type, attribute), so reading,
writing and the exact value order DualSPHysics uses come from the same place. Unknown values and arrays are kept
(``extra_values`` / ``extra_arrays``) and written back after the known ones, so a file round-trips byte for byte.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import jbinary as jb
from .errors import CorruptFileError, ReadError, WriteError
from .jbinary import Item, JType, Value

__all__ = [
    "CODE_HEAD",
    "CODE_PART",
    "CODE_PARTINFO",
    "CODE_PARTOUT",
    "PARTICLE_TYPES",
    "PART_HEAD_NAME",
    "PART_INFO_NAME",
    "SOLVER_EXTRA_TYPES",
    "CaseInfo",
    "MkBlockInfo",
    "PartData",
    "PartHead",
    "PartInfoWriter",
    "PartOutData",
    "PartOutInfo",
    "PartOutWriter",
    "list_part_files",
    "mk_from_id",
    "part_file_name",
    "particle_type_from_id",
    "partout_file_name",
    "read_case_bi4",
    "read_part",
    "read_part_head",
    "read_part_info",
    "read_partout",
    "read_partouts",
    "write_case_bi4",
    "write_part",
    "write_part_head",
]

CODE_PART = "JPartDataBi4"
CODE_PARTINFO = "JPartDataBi4_Info"
CODE_HEAD = "JPartDataHead"
CODE_PARTOUT = "JPartOutBi4"
PART_HEAD_NAME = "Part_Head.ibi4"
PART_INFO_NAME = "PartInfo.ibi4"
HEAD_FMT_VERSION = 180324
PARTOUT_FMT_VERSION = 180320
#: particle type codes 0..3 (B.8) and the spelling of Part_Head.ibi4 MkBlock ``Type``
PARTICLE_TYPES = ("fixed", "moving", "floating", "fluid")
_TYPE_TEXT = ("Fixed", "Moving", "Floating", "Fluid")
#: types of the per-PART values the solver may add after the standard ones (B.4), in DualSPHysics' order
SOLVER_EXTRA_TYPES: dict[str, JType] = {
    "SymplecticDtPre": JType.DOUBLE, "DemDtForce": JType.DOUBLE,
    "dtmean": JType.DOUBLE, "dtmin": JType.DOUBLE, "dtmax": JType.DOUBLE, "dterror": JType.DOUBLE,
    "timesim": JType.DOUBLE,
    **{k: JType.UINT for k in ("nct", "nctsize", "npsim", "npsize", "npnormal", "npsave", "npnew", "noutpos",
                               "noutrho", "noutmov", "npbin", "npbout", "npf", "npbper", "npfper")},
    "cpualloc": JType.LLONG, "nctalloc": JType.LLONG, "nctused": JType.LLONG, "npalloc": JType.LLONG,
    "npused": JType.LLONG, "subdomain_count": JType.UINT,
}
_PARTOUT_BLOCK_MIN = 500_000
_PARTOUT_BLOCK_MAX = 2_500_000
_Z3 = (0.0, 0.0, 0.0)
_REQ = object()  # marks a required field in the tables


@dataclass(frozen=True)
class _F:
    """One value of a file kind: file name, type, attribute, read default (_REQ = required), written when."""

    name: str
    jtype: JType
    attr: str
    default: Any = _REQ
    skip_none: bool = False  # not written when the attribute is None
    skip_zero: bool = False  # not written when the attribute is 0 (NpTotal, IdMax)


def _read_fields(item: Item, table: Sequence[_F]) -> tuple[dict[str, Any], dict[str, Value]]:
    """Read the table's values (type-checked) and return them with the values the table does not know."""
    out: dict[str, Any] = {}
    for f in table:
        if f.default is _REQ:
            out[f.attr] = item.value(f.name, f.jtype)
        else:
            out[f.attr] = item.value(f.name, f.jtype, default=f.default)
    known = {f.name for f in table}
    extras = {k: v for k, v in item.values.items() if k not in known}
    return out, extras


def _write_fields(item: Item, obj: Any, table: Sequence[_F], extras: dict[str, Value]) -> None:
    for f in table:
        v = getattr(obj, f.attr)
        if (v is None and (f.skip_none or f.default is not _REQ)) or (f.skip_zero and not v):
            continue
        if v is None:
            raise WriteError(f"{item.name}: value {f.name} ({f.attr}) is required")
        item.set_value(f.name, f.jtype, v)
    for k, v in extras.items():
        if k in item.values:
            raise WriteError(f"{item.name}: extra value {k!r} duplicates a standard value")
        item.set_value(k, v.jtype, v.value)


def _count_fields() -> list[_F]:
    return [_F(n, JType.ULLONG, a) for n, a in (("CaseNp", "case_np"), ("CaseNfixed", "case_nfixed"),
                                               ("CaseNmoving", "case_nmoving"), ("CaseNfloat", "case_nfloat"),
                                               ("CaseNfluid", "case_nfluid"))]


# ------------------------------------------------------------------------------------------------- JPartDataBi4


@dataclass
class CaseInfo:
    """Root values of a JPartDataBi4 file (Case.bi4, Part_XXXX.bi4, PartInfo.ibi4), B.2 entries 1-33.

    Defaults are what GenCase writes; ``symmetry``/``splitting`` None means "not written" (GenCase), the solver
    writes both. ``data2d_posy`` None (only after reading a file that lacks it) means "Y of the first particle".
    """

    app_name: str = ""
    case_name: str = ""
    piece: int = 0
    npiece: int = 1
    run_code: str = "00000000"
    date: str = "???"
    data2d: bool = False
    data2d_posy: float | None = 0.0
    map_pos_min: tuple[float, float, float] = _Z3
    map_pos_max: tuple[float, float, float] = _Z3
    peri_mode: int | None = 96
    peri_xinc: tuple[float, float, float] = _Z3
    peri_yinc: tuple[float, float, float] = _Z3
    peri_zinc: tuple[float, float, float] = _Z3
    axis_div: int = 99
    case_np: int = 0
    case_nfixed: int = 0
    case_nmoving: int = 0
    case_nfloat: int = 0
    case_nfluid: int = 0
    case_pos_min: tuple[float, float, float] = _Z3
    case_pos_max: tuple[float, float, float] = _Z3
    np_dynamic: bool = False
    reuse_ids: bool = False
    dp: float = 0.0
    h: float = 0.0
    b: float = 0.0
    rhop0: float = 0.0
    gamma: float = 0.0
    massbound: float = 0.0
    massfluid: float = 0.0
    symmetry: bool | None = None
    splitting: bool | None = None
    extra_values: dict[str, Value] = field(default_factory=dict)

    @property
    def counts(self) -> tuple[int, int, int, int]:
        """(CaseNfixed, CaseNmoving, CaseNfloat, CaseNfluid)."""
        return self.case_nfixed, self.case_nmoving, self.case_nfloat, self.case_nfluid

    @property
    def nbound(self) -> int:
        """Boundary particles (fixed + moving + floating): they occupy ids [0, nbound)."""
        return self.case_nfixed + self.case_nmoving + self.case_nfloat


_CASEINFO_FIELDS = [
    _F("Piece", JType.UINT, "piece"),
    _F("Npiece", JType.UINT, "npiece"),
    _F("RunCode", JType.TEXT, "run_code"),
    _F("Date", JType.TEXT, "date"),
    _F("AppName", JType.TEXT, "app_name"),
    _F("CaseName", JType.TEXT, "case_name", ""),
    _F("Data2d", JType.BOOL, "data2d"),
    _F("Data2dPosY", JType.DOUBLE, "data2d_posy", None),
    _F("MapPosMin", JType.DOUBLE3, "map_pos_min"),
    _F("MapPosMax", JType.DOUBLE3, "map_pos_max"),
    _F("PeriMode", JType.INT, "peri_mode", None),  # old files have PeriActive instead (kept as an extra)
    _F("PeriXinc", JType.DOUBLE3, "peri_xinc"),
    _F("PeriYinc", JType.DOUBLE3, "peri_yinc"),
    _F("PeriZinc", JType.DOUBLE3, "peri_zinc"),
    _F("AxisDiv", JType.INT, "axis_div"),
    *_count_fields(),
    _F("CasePosMin", JType.DOUBLE3, "case_pos_min"),
    _F("CasePosMax", JType.DOUBLE3, "case_pos_max"),
    _F("NpDynamic", JType.BOOL, "np_dynamic", False),
    _F("ReuseIds", JType.BOOL, "reuse_ids", False),
    _F("Dp", JType.DOUBLE, "dp"),
    _F("H", JType.DOUBLE, "h"),
    _F("B", JType.DOUBLE, "b"),
    _F("Rhop0", JType.DOUBLE, "rhop0"),
    _F("Gamma", JType.DOUBLE, "gamma"),
    _F("MassBound", JType.DOUBLE, "massbound"),
    _F("MassFluid", JType.DOUBLE, "massfluid"),
    _F("Symmetry", JType.BOOL, "symmetry", None, skip_none=True),
    _F("Splitting", JType.BOOL, "splitting", None, skip_none=True),
]


@dataclass
class PartData:
    """One PART: the per-instant values and particle arrays of a ``PART_%04u`` item (B.2, B.4).

    Arrays: ``idp`` uint32 (N,), ``pos`` float64 (N, 3) [m] (converted to float32 when written as ``Pos``),
    ``vel`` float32 (N, 3) [m/s], ``rhop`` float32 (N,) [kg/m^3]. ``npok`` is N for Part files; PartInfo.ibi4
    entries carry ``npok`` without arrays. ``extra_values`` are the solver extras (SymplecticDtPre, dtmean, ...)
    in file order; ``extra_arrays`` any further arrays (BoundNor, ...). ``pos_double`` records whether the file
    stored ``Posd``.
    """

    cpart: int = 0
    time_step: float = 0.0
    npok: int | None = None
    nout: int = 0
    step: int = 0
    run_time: float = 0.0
    domain_min: tuple[float, float, float] = _Z3
    domain_max: tuple[float, float, float] = _Z3
    np_total: int = 0
    id_max: int = 0
    idp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint32))
    pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float64))
    vel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    rhop: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    extra_values: dict[str, Value] = field(default_factory=dict)
    extra_arrays: list[jb.Array] = field(default_factory=list)
    pos_double: bool = False

    def __post_init__(self) -> None:
        if self.npok is None:
            self.npok = len(self.idp)

    def set_extra(self, name: str, value: Any, jtype: JType | None = None) -> None:
        """Add or replace a solver extra value; its type comes from SOLVER_EXTRA_TYPES unless given."""
        t = jtype if jtype is not None else SOLVER_EXTRA_TYPES.get(name)
        if t is None:
            raise WriteError(f"extra value {name!r}: unknown type; pass jtype (known: {', '.join(SOLVER_EXTRA_TYPES)})")
        probe = Item("probe")
        probe.set_value(name, t, value)  # validates range and converts (float32 rounding)
        self.extra_values[name] = probe.values[name]

    def extra(self, name: str, default: Any = None) -> Any:
        """The Python value of a solver extra, ``default`` when absent."""
        v = self.extra_values.get(name)
        return default if v is None else v.value


_PART_FIELDS = [
    _F("Cpart", JType.UINT, "cpart"),
    _F("TimeStep", JType.DOUBLE, "time_step"),
    _F("Npok", JType.UINT, "npok"),
    _F("Nout", JType.UINT, "nout"),
    _F("Step", JType.UINT, "step"),
    _F("RunTime", JType.DOUBLE, "run_time"),
    _F("DomainMin", JType.DOUBLE3, "domain_min"),
    _F("DomainMax", JType.DOUBLE3, "domain_max"),
    _F("NpTotal", JType.ULLONG, "np_total", 0, skip_zero=True),
    _F("IdMax", JType.ULLONG, "id_max", 0, skip_zero=True),
]
_PART_NAME = re.compile(r"PART_(\d{4,})$")
_STD_ARRAYS = ("Idp", "Pos", "Posd", "Vel", "Rhop")


def _part_item(part: PartData, pos_double: bool, with_arrays: bool = True, hide: bool = False) -> Item:
    it = Item(f"PART_{part.cpart:04d}", hide=hide)
    _write_fields(it, part, _PART_FIELDS, part.extra_values)
    if not with_arrays:
        return it
    n = part.npok
    arrays = {"idp": (part.idp, (n,)), "pos": (part.pos, (n, 3)), "vel": (part.vel, (n, 3)), "rhop": (part.rhop, (n,))}
    for key, (a, shape) in arrays.items():
        if np.shape(a) != shape:
            raise WriteError(f"PART_{part.cpart:04d}: {key} has shape {np.shape(a)}, expected {shape} (npok={n})")
    # the item is serialised at once (write_part, PartInfo): the arrays are not copied where no conversion is needed
    it.add_array("Idp", JType.UINT, part.idp, copy=False)
    if pos_double:
        it.add_array("Posd", JType.DOUBLE3, part.pos, copy=False)
    else:
        it.add_array("Pos", JType.FLOAT3, part.pos, copy=False)
    it.add_array("Vel", JType.FLOAT3, part.vel, copy=False)
    it.add_array("Rhop", JType.FLOAT, part.rhop, copy=False)
    for a in part.extra_arrays:
        it.add_array(a.name, a.jtype, a.data, hide=a.hide, copy=False)
    return it


def _checked_array(item: Item, name: str, jtype: JType, n: int, src: str) -> np.ndarray:
    a = item.array(name, jtype)
    if len(a) != n:
        raise CorruptFileError(f"{src}: item {item.name!r}: array {name!r} has {len(a)} elements, expected Npok={n}")
    return a


def _parse_part_item(item: Item, src: str, with_arrays: bool = True) -> PartData:
    m = _PART_NAME.match(item.name)
    if not m:
        raise CorruptFileError(f"{src}: item {item.name!r} is not a PART_%04u item")
    vals, extras = _read_fields(item, _PART_FIELDS)
    if vals["cpart"] != int(m.group(1)):
        raise CorruptFileError(f"{src}: item {item.name!r} has Cpart={vals['cpart']}, expected {int(m.group(1))}")
    part = PartData(**vals, extra_values=extras)
    if not with_arrays:
        return part
    n = part.npok
    if item.has_array("Idpd") and not item.has_array("Idp"):
        raise CorruptFileError(f"{src}: item {item.name!r}: 64-bit ids (Idpd) are not supported yet; only Idp "
                               "(uint) is valid, as in the DualSPHysics solver")
    part.idp = _checked_array(item, "Idp", JType.UINT, n, src)
    if item.has_array("Pos"):
        part.pos = _checked_array(item, "Pos", JType.FLOAT3, n, src).astype(np.float64)
        part.pos_double = False
    elif item.has_array("Posd"):
        part.pos = _checked_array(item, "Posd", JType.DOUBLE3, n, src)
        part.pos_double = True
    else:
        raise CorruptFileError(f"{src}: item {item.name!r} has no array 'Pos' (float3) or 'Posd' (double3)")
    part.vel = _checked_array(item, "Vel", JType.FLOAT3, n, src)
    part.rhop = _checked_array(item, "Rhop", JType.FLOAT, n, src)
    part.extra_arrays = [a for a in item.arrays if a.name not in _STD_ARRAYS]
    return part


def _parse_caseinfo(root: Item, src: str) -> CaseInfo:
    vals, extras = _read_fields(root, _CASEINFO_FIELDS)
    return CaseInfo(**vals, extra_values=extras)  # old files' PeriActive (instead of PeriMode) stays an extra


def _caseinfo_item(info: CaseInfo) -> Item:
    root = Item(CODE_PART)
    _write_fields(root, info, _CASEINFO_FIELDS, info.extra_values)
    return root


def _read_jpartdata(path: str | os.PathLike, expect_name: str | None) -> tuple[CaseInfo, PartData]:
    src = str(path)
    root = jb.read(path, code=CODE_PART)
    if root.name != CODE_PART:
        raise CorruptFileError(f"{src}: root item is {root.name!r}, expected {CODE_PART!r}")
    info = _parse_caseinfo(root, src)
    if len(root.items) != 1:
        raise CorruptFileError(f"{src}: root item has {len(root.items)} child items, expected exactly one PART_%04u")
    item = root.items[0]
    if expect_name is not None and item.name != expect_name:
        raise CorruptFileError(f"{src}: child item is {item.name!r}, expected {expect_name!r}")
    part = _parse_part_item(item, src)
    if info.data2d_posy is None and part.npok:
        info.data2d_posy = float(part.pos[0, 1])  # DualSPHysics' default for files without Data2dPosY
    return info, part


def read_part(path: str | os.PathLike) -> tuple[CaseInfo, PartData]:
    """Read a Part_XXXX.bi4 (or Case.bi4) file: root values and its single PART item with arrays.

    Raises:
        ReadError, CorruptFileError: missing file, bad container, missing or mistyped values/arrays, array
            lengths different from Npok, Cpart not matching the item name.
    """
    return _read_jpartdata(path, None)


def read_case_bi4(path: str | os.PathLike) -> tuple[CaseInfo, PartData]:
    """Read a GenCase Case.bi4 (as :func:`read_part`, requiring the child item ``PART_0000``)."""
    return _read_jpartdata(path, "PART_0000")


def write_part(path: str | os.PathLike, info: CaseInfo, part: PartData, pos_double: bool | None = None,
               overwrite: bool = True) -> None:
    """Write a Part_XXXX.bi4 file atomically ("all" mode, B.2/B.4).

    Args:
        pos_double: store ``Posd`` (double3) instead of ``Pos`` (float3); None uses ``part.pos_double``.
        overwrite: False refuses to replace an existing file.
    """
    root = _caseinfo_item(info)
    root.add_item(_part_item(part, part.pos_double if pos_double is None else pos_double))
    jb.write(path, root, code=CODE_PART, overwrite=overwrite)


def write_case_bi4(path: str | os.PathLike, info: CaseInfo, part: PartData, overwrite: bool = True) -> None:
    """Write a Case.bi4 as GenCase does: cpart 0, ``Posd`` positions."""
    if part.cpart != 0:
        raise WriteError(f"{path}: Case.bi4 holds PART_0000, got cpart={part.cpart}")
    write_part(path, info, part, pos_double=True, overwrite=overwrite)


def part_file_name(dirdata: str | os.PathLike, cpart: int) -> Path:
    """``<dirdata>/Part_%04u.bi4`` (at least 4 digits: Part_12345.bi4 exists)."""
    return Path(dirdata) / f"Part_{cpart:04d}.bi4"


_PART_FILE = re.compile(r"Part_(\d{4,})\.bi4$")


def list_part_files(dirdata: str | os.PathLike) -> list[tuple[int, Path]]:
    """``(cpart, path)`` of the Part_XXXX.bi4 files of a folder, in PART order."""
    d = Path(dirdata)
    if not d.is_dir():
        raise ReadError(f"{d}: data folder not found")
    out = [(int(m.group(1)), d / e.name) for e in os.scandir(d) if (m := _PART_FILE.match(e.name))]
    return sorted(out)


# ------------------------------------------------------------------------------------------------- PartInfo.ibi4


class PartInfoWriter:
    """Writes PartInfo.ibi4: header + root (visible only, so no PART child), then one hidden PART item per part.

    The file is created by the constructor; ``overwrite=False`` refuses to replace an existing one (appending to
    a previous run's file would mix two runs).
    """

    def __init__(self, path: str | os.PathLike, info: CaseInfo, overwrite: bool = False) -> None:
        self.path = Path(path)
        root = _caseinfo_item(info)
        root.add_item("PART", hide=True)  # as DualSPHysics: a hidden child, left out in visible-only mode
        jb.write(self.path, root, code=CODE_PARTINFO, visible_only=True, overwrite=overwrite)

    def append(self, part: PartData) -> None:
        """Append the values of one PART (arrays are hidden and not written)."""
        jb.append(self.path, _part_item(part, False, with_arrays=False, hide=True), code=CODE_PARTINFO)


def read_part_info(path: str | os.PathLike) -> tuple[CaseInfo, list[PartData]]:
    """Read PartInfo.ibi4: the root values and the per-PART values (PartData without arrays), in file order."""
    src = str(path)
    items = jb.read_list(path, code=CODE_PARTINFO)
    if items[0].name != CODE_PART:
        raise CorruptFileError(f"{src}: first item is {items[0].name!r}, expected {CODE_PART!r}")
    info = _parse_caseinfo(items[0], src)
    return info, [_parse_part_item(it, src, with_arrays=False) for it in items[1:]]


# ------------------------------------------------------------------------------------------------- Part_Head.ibi4


@dataclass
class MkBlockInfo:
    """One mk block: ``ptype`` 0..3 (fixed, moving, floating, fluid), absolute ``mk``, ``mktype`` (mkbound or
    mkfluid), ``count``, and ``begin`` (first id; the running sum of the counts before it)."""

    ptype: int
    mk: int
    mktype: int
    count: int
    begin: int = 0

    @property
    def type_name(self) -> str:
        """``fixed``/``moving``/``floating``/``fluid``."""
        return PARTICLE_TYPES[self.ptype]


@dataclass
class PartHead:
    """Part_Head.ibi4 values (B.6) and its mk blocks."""

    app_name: str = ""
    date: str = ""
    run_code: str = ""
    case_name: str = ""
    data2d: bool = False
    data2d_posy: float = 0.0
    npiece: int = 1
    first_part: int = 0
    case_pos_min: tuple[float, float, float] = _Z3
    case_pos_max: tuple[float, float, float] = _Z3
    np_dynamic: bool = False
    reuse_ids: bool = False
    map_pos_min: tuple[float, float, float] = _Z3
    map_pos_max: tuple[float, float, float] = _Z3
    peri_mode: int = 0
    peri_xinc: tuple[float, float, float] = _Z3
    peri_yinc: tuple[float, float, float] = _Z3
    peri_zinc: tuple[float, float, float] = _Z3
    visco_type: int = 1
    visco_value: float = 0.0
    visco_bound_factor: float = 1.0
    symmetry: bool = False
    splitting: bool = False
    dp: float = 0.0
    h: float = 0.0
    b: float = 0.0
    gamma: float = 0.0
    rhop_zero: float = 0.0
    massbound: float = 0.0
    massfluid: float = 0.0
    gravity: tuple[float, float, float] = _Z3
    case_np: int = 0
    case_nfixed: int = 0
    case_nmoving: int = 0
    case_nfloat: int = 0
    case_nfluid: int = 0
    mk_blocks: list[MkBlockInfo] = field(default_factory=list)
    fmt_version: int = HEAD_FMT_VERSION
    extra_values: dict[str, Value] = field(default_factory=dict)

    @property
    def counts(self) -> tuple[int, int, int, int]:
        """(CaseNfixed, CaseNmoving, CaseNfloat, CaseNfluid)."""
        return self.case_nfixed, self.case_nmoving, self.case_nfloat, self.case_nfluid


_HEAD_FIELDS = [
    _F("FmtVersion", JType.UINT, "fmt_version"),
    _F("AppName", JType.TEXT, "app_name"),
    _F("Date", JType.TEXT, "date"),
    _F("RunCode", JType.TEXT, "run_code"),
    _F("CaseName", JType.TEXT, "case_name"),
    _F("Data2d", JType.BOOL, "data2d"),
    _F("Data2dPosY", JType.DOUBLE, "data2d_posy"),
    _F("Npiece", JType.UINT, "npiece"),
    _F("FirstPart", JType.UINT, "first_part"),
    _F("CasePosMin", JType.DOUBLE3, "case_pos_min"),
    _F("CasePosMax", JType.DOUBLE3, "case_pos_max"),
    _F("NpDynamic", JType.BOOL, "np_dynamic"),
    _F("ReuseIds", JType.BOOL, "reuse_ids"),
    _F("MapPosMin", JType.DOUBLE3, "map_pos_min"),
    _F("MapPosMax", JType.DOUBLE3, "map_pos_max"),
    _F("PeriMode", JType.INT, "peri_mode"),
    _F("PeriXinc", JType.DOUBLE3, "peri_xinc"),
    _F("PeriYinc", JType.DOUBLE3, "peri_yinc"),
    _F("PeriZinc", JType.DOUBLE3, "peri_zinc"),
    _F("ViscoType", JType.UINT, "visco_type"),
    _F("ViscoValue", JType.FLOAT, "visco_value"),
    _F("ViscoBoundFactor", JType.FLOAT, "visco_bound_factor"),
    _F("Symmetry", JType.BOOL, "symmetry"),
    _F("Splitting", JType.BOOL, "splitting"),
    _F("Dp", JType.DOUBLE, "dp"),
    _F("H", JType.DOUBLE, "h"),
    _F("B", JType.DOUBLE, "b"),
    _F("Gamma", JType.DOUBLE, "gamma"),
    _F("RhopZero", JType.DOUBLE, "rhop_zero"),
    _F("MassBound", JType.DOUBLE, "massbound"),
    _F("MassFluid", JType.DOUBLE, "massfluid"),
    _F("Gravity", JType.FLOAT3, "gravity"),
    *_count_fields(),
]


def _check_mk_blocks(blocks: Sequence[MkBlockInfo], counts: tuple[int, int, int, int] | None, src: str) -> None:
    """The loader's rules (B.6): type order, unique mk, unique mkbound/mkfluid, non-zero counts, totals."""
    seen_mk: set[int] = set()
    seen_type: set[tuple[bool, int]] = set()
    last = 0
    for i, b in enumerate(blocks):
        where = f"{src}: MkBlock_{i:03d}"
        if b.ptype not in range(4):
            raise CorruptFileError(f"{where}: type {b.ptype} invalid; expected 0..3 ({', '.join(PARTICLE_TYPES)})")
        if b.ptype < last:
            raise CorruptFileError(f"{where}: {b.type_name} block after a {PARTICLE_TYPES[last]} block; blocks must "
                                   "be in type order fixed, moving, floating, fluid")
        last = b.ptype
        if b.count <= 0:
            raise CorruptFileError(f"{where}: count is {b.count}; blocks must hold particles")
        if b.mk in seen_mk:
            raise CorruptFileError(f"{where}: mk {b.mk} is repeated")
        key = (b.ptype == 3, b.mktype)
        if key in seen_type:
            raise CorruptFileError(f"{where}: {'mkfluid' if key[0] else 'mkbound'} {b.mktype} is repeated")
        seen_mk.add(b.mk)
        seen_type.add(key)
    if counts is not None:
        per_type = [sum(b.count for b in blocks if b.ptype == t) for t in range(4)]
        if tuple(per_type) != tuple(counts):
            raise CorruptFileError(f"{src}: mk block counts per type {tuple(per_type)} do not match the case counts "
                                   f"{tuple(counts)}")


def write_part_head(path: str | os.PathLike, head: PartHead, overwrite: bool = True) -> None:
    """Write Part_Head.ibi4 atomically ("all" mode)."""
    _check_mk_blocks(head.mk_blocks, head.counts, str(path))
    root = Item(CODE_HEAD)
    _write_fields(root, head, _HEAD_FIELDS, head.extra_values)
    mkb = root.add_item("MkBlocks")
    mkb.set_value("Count", JType.UINT, len(head.mk_blocks))
    for i, b in enumerate(head.mk_blocks):
        it = mkb.add_item(f"MkBlock_{i:03d}")
        it.set_value("Type", JType.TEXT, _TYPE_TEXT[b.ptype])
        it.set_value("Mk", JType.UINT, b.mk)
        it.set_value("MkType", JType.UINT, b.mktype)
        it.set_value("Count", JType.UINT, b.count)
    jb.write(path, root, code=CODE_HEAD, overwrite=overwrite)


def read_part_head(path: str | os.PathLike) -> PartHead:
    """Read Part_Head.ibi4 and check its mk blocks as the DualSPHysics loader does."""
    src = str(path)
    root = jb.read(path, code=CODE_HEAD)
    if root.name != CODE_HEAD:
        raise CorruptFileError(f"{src}: root item is {root.name!r}, expected {CODE_HEAD!r}")
    vals, extras = _read_fields(root, _HEAD_FIELDS)
    head = PartHead(**vals, extra_values=extras)
    mkb = root.item("MkBlocks")
    n = mkb.value("Count", JType.UINT)
    begin = 0
    for i in range(n):
        it = mkb.item(f"MkBlock_{i:03d}")
        text = it.value("Type", JType.TEXT)
        if text not in _TYPE_TEXT:
            raise CorruptFileError(f"{src}: MkBlock_{i:03d}: Type {text!r} invalid; expected {', '.join(_TYPE_TEXT)}")
        b = MkBlockInfo(_TYPE_TEXT.index(text), it.value("Mk", JType.UINT), it.value("MkType", JType.UINT),
                        it.value("Count", JType.UINT), begin)
        begin += b.count
        head.mk_blocks.append(b)
    _check_mk_blocks(head.mk_blocks, head.counts, src)
    return head


# ------------------------------------------------------------------------------------------------- PartOut_XXX.obi4


@dataclass
class PartOutInfo:
    """Root values of a PartOut_XXX.obi4 file (B.7). ``rhop_min/max`` are 0 when there are no density limits."""

    app_name: str = ""
    piece: int = 0
    npiece: int = 1
    run_code: str = "00000000"
    date: str = "???"
    data2d: bool = False
    block: int = 0
    map_pos_min: tuple[float, float, float] = _Z3
    map_pos_max: tuple[float, float, float] = _Z3
    rhop_min: float = 0.0
    rhop_max: float = 0.0
    case_np: int = 0
    case_nfixed: int = 0
    case_nmoving: int = 0
    case_nfloat: int = 0
    case_nfluid: int = 0
    fmt_version: int = PARTOUT_FMT_VERSION
    extra_values: dict[str, Value] = field(default_factory=dict)

    @classmethod
    def from_case_info(cls, info: CaseInfo, rhop_min: float = 0.0, rhop_max: float = 0.0) -> PartOutInfo:
        """Take the shared values from a Part file's root values."""
        return cls(app_name=info.app_name, piece=info.piece, npiece=info.npiece, run_code=info.run_code,
                   date=info.date, data2d=info.data2d, map_pos_min=info.map_pos_min, map_pos_max=info.map_pos_max,
                   rhop_min=rhop_min, rhop_max=rhop_max, case_np=info.case_np, case_nfixed=info.case_nfixed,
                   case_nmoving=info.case_nmoving, case_nfloat=info.case_nfloat, case_nfluid=info.case_nfluid)


_PARTOUT_FIELDS = [
    _F("Piece", JType.UINT, "piece"),
    _F("Npiece", JType.UINT, "npiece"),
    _F("RunCode", JType.TEXT, "run_code"),
    _F("Date", JType.TEXT, "date"),
    _F("AppName", JType.TEXT, "app_name"),
    _F("Data2d", JType.BOOL, "data2d"),
    _F("FmtVersion", JType.UINT, "fmt_version"),
    _F("Block", JType.UINT, "block"),
    _F("MapPosMin", JType.DOUBLE3, "map_pos_min"),
    _F("MapPosMax", JType.DOUBLE3, "map_pos_max"),
    _F("RhopMin", JType.FLOAT, "rhop_min"),
    _F("RhopMax", JType.FLOAT, "rhop_max"),
    *_count_fields(),
]
#: Motive codes of excluded particles (B.9)
MOTIVE_POSITION, MOTIVE_DENSITY, MOTIVE_MOVEMENT = 1, 2, 3


@dataclass
class PartOutData:
    """Particles excluded in one PART: ids, position float64 (N,3), vel float32 (N,3), rhop float32 (N,),
    motive uint8 (N,) (1 position, 2 density, 3 movement)."""

    cpart: int
    time_step: float
    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    motive: np.ndarray
    pos_double: bool = False
    extra_values: dict[str, Value] = field(default_factory=dict)

    @property
    def nout(self) -> int:
        """Number of excluded particles."""
        return len(self.idp)


def partout_file_name(dirdata: str | os.PathLike, block: int) -> Path:
    """``<dirdata>/PartOut_%03u.obi4``."""
    return Path(dirdata) / f"PartOut_{block:03d}.obi4"


class PartOutWriter:
    """Writes PartOut_XXX.obi4 block files: created at start (header + root), one hidden PART item per PART with
    excluded particles; a new block file starts when the current one holds >= 500 000 excluded particles and the
    next PART would push it past 2 500 000 (B.7).

    Args:
        dirdata: output data folder.
        info: root values; ``info.block`` is set per file.
        pos_double: store ``Posd`` (double3) instead of ``Pos`` (float3).
        overwrite: False refuses to replace existing PartOut files of an earlier run.
    """

    def __init__(self, dirdata: str | os.PathLike, info: PartOutInfo, pos_double: bool = False,
                 overwrite: bool = False, block_min: int = _PARTOUT_BLOCK_MIN,
                 block_max: int = _PARTOUT_BLOCK_MAX) -> None:
        self.dirdata = Path(dirdata)
        self.info = info
        self.pos_double = pos_double
        self.overwrite = overwrite
        self.block_min, self.block_max = block_min, block_max
        self.block = -1
        self.count = 0
        self.files: list[Path] = []
        self._new_block()

    @property
    def path(self) -> Path:
        """The current block file."""
        return self.files[-1]

    def _new_block(self) -> None:
        self.block += 1
        self.count = 0
        self.info.block = self.block
        root = Item(CODE_PARTOUT)
        _write_fields(root, self.info, _PARTOUT_FIELDS, self.info.extra_values)
        root.add_item("Part", hide=True)  # hidden, left out in visible-only mode (as DualSPHysics)
        p = partout_file_name(self.dirdata, self.block)
        jb.write(p, root, code=CODE_PARTOUT, visible_only=True, overwrite=self.overwrite)
        self.files.append(p)

    def append(self, cpart: int, time_step: float, idp: np.ndarray, pos: np.ndarray, vel: np.ndarray,
               rhop: np.ndarray, motive: np.ndarray) -> None:
        """Append the particles excluded in one PART (nothing is written when there are none)."""
        n = len(idp)
        if n == 0:
            return
        for name, a, shape in (("pos", pos, (n, 3)), ("vel", vel, (n, 3)), ("rhop", rhop, (n,)),
                               ("motive", motive, (n,))):
            if np.shape(a) != shape:
                raise WriteError(f"PartOut PART_{cpart:04d}: {name} has shape {np.shape(a)}, expected {shape}")
        if self.count >= self.block_min and self.count + n > self.block_max:
            self._new_block()
        it = Item(f"PART_{cpart:04d}", hide=True)
        it.set_value("Cpart", JType.UINT, cpart)
        it.set_value("TimeStep", JType.DOUBLE, time_step)
        it.set_value("Nout", JType.UINT, n)
        it.add_array("Idp", JType.UINT, idp)
        if self.pos_double:
            it.add_array("Posd", JType.DOUBLE3, pos)
        else:
            it.add_array("Pos", JType.FLOAT3, np.asarray(pos, dtype=np.float32))
        it.add_array("Vel", JType.FLOAT3, np.asarray(vel, dtype=np.float32))
        it.add_array("Rhop", JType.FLOAT, np.asarray(rhop, dtype=np.float32))
        it.add_array("Motive", JType.UCHAR, motive)
        jb.append(self.path, it, code=CODE_PARTOUT)
        self.count += n

    def append_data(self, d: PartOutData) -> None:
        """Append a :class:`PartOutData`."""
        self.append(d.cpart, d.time_step, d.idp, d.pos, d.vel, d.rhop, d.motive)


_PARTOUT_PART = [_F("Cpart", JType.UINT, "cpart"), _F("TimeStep", JType.DOUBLE, "time_step"),
                 _F("Nout", JType.UINT, "nout")]


def read_partout(path: str | os.PathLike) -> tuple[PartOutInfo, list[PartOutData]]:
    """Read one PartOut_XXX.obi4 file: root values and the excluded particles of each PART, in file order."""
    src = str(path)
    items = jb.read_list(path, code=CODE_PARTOUT)
    if items[0].name != CODE_PARTOUT:
        raise CorruptFileError(f"{src}: first item is {items[0].name!r}, expected {CODE_PARTOUT!r}")
    vals, extras = _read_fields(items[0], _PARTOUT_FIELDS)
    info = PartOutInfo(**vals, extra_values=extras)
    out = []
    for it in items[1:]:
        m = _PART_NAME.match(it.name)
        v, ex = _read_fields(it, _PARTOUT_PART)
        if not m or v["cpart"] != int(m.group(1)):
            raise CorruptFileError(f"{src}: item {it.name!r} is not PART_%04u with a matching Cpart")
        n = v["nout"]
        posd = it.has_array("Posd") and not it.has_array("Pos")
        pos = _checked_array(it, "Posd", JType.DOUBLE3, n, src) if posd else \
            _checked_array(it, "Pos", JType.FLOAT3, n, src).astype(np.float64)
        out.append(PartOutData(v["cpart"], v["time_step"], _checked_array(it, "Idp", JType.UINT, n, src), pos,
                               _checked_array(it, "Vel", JType.FLOAT3, n, src),
                               _checked_array(it, "Rhop", JType.FLOAT, n, src),
                               _checked_array(it, "Motive", JType.UCHAR, n, src), posd, ex))
    return info, out


def read_partouts(dirdata: str | os.PathLike) -> Iterator[tuple[PartOutInfo, list[PartOutData]]]:
    """Read PartOut_000.obi4, PartOut_001.obi4, ... of a data folder in block order, until one is missing."""
    block = 0
    while (p := partout_file_name(dirdata, block)).is_file():
        yield read_partout(p)
        block += 1


# ------------------------------------------------------------------------------------------------- ids -> type, mk


def _counts_of(counts: Any) -> tuple[int, int, int, int]:
    if hasattr(counts, "case_nfixed"):
        return counts.case_nfixed, counts.case_nmoving, counts.case_nfloat, counts.case_nfluid
    c = tuple(int(x) for x in counts)
    if len(c) != 4:
        raise ValueError(f"counts must be (nfixed, nmoving, nfloat, nfluid), got {counts!r}")
    return c  # type: ignore[return-value]


def particle_type_from_id(idp: np.ndarray, counts: Any) -> np.ndarray:
    """Particle type codes (uint8: 0 fixed, 1 moving, 2 floating, 3 fluid) from ids and the case counts (B.8).

    Args:
        idp: (N,) particle ids.
        counts: (CaseNfixed, CaseNmoving, CaseNfloat, CaseNfluid) or an object with ``case_n*`` attributes
            (CaseInfo, PartHead, PartOutInfo). Ids >= CaseNp (created during the run) are fluid.
    """
    nfixed, nmoving, nfloat, _ = _counts_of(counts)
    edges = np.array([nfixed, nfixed + nmoving, nfixed + nmoving + nfloat], dtype=np.int64)
    return np.searchsorted(edges, np.asarray(idp, dtype=np.int64), side="right").astype(np.uint8)


def mk_from_id(idp: np.ndarray, blocks: Sequence[Any], unknown: int | None = -1) -> np.ndarray:
    """Absolute mk (int32) of each id from the block id ranges [begin, begin+count) (B.8).

    Args:
        idp: (N,) particle ids.
        blocks: objects with ``begin``, ``count``, ``mk`` (MkBlockInfo, casexml.MkBlock), in id order.
        unknown: mk given to ids outside every block (inlet particles); None raises CorruptFileError instead.
    """
    ids = np.asarray(idp, dtype=np.int64)
    if not blocks:
        out = np.full(ids.shape, -1 if unknown is None else unknown, dtype=np.int32)
        if unknown is None and ids.size:
            raise CorruptFileError("no mk blocks: the mk of the particles cannot be derived")
        return out
    begins = np.array([b.begin for b in blocks], dtype=np.int64)
    ends = begins + np.array([b.count for b in blocks], dtype=np.int64)
    mks = np.array([b.mk for b in blocks], dtype=np.int32)
    if np.any(np.diff(begins) < 0):
        raise ValueError("mk blocks must be given in id order")
    k = np.searchsorted(begins, ids, side="right") - 1
    kc = np.clip(k, 0, len(blocks) - 1)
    inside = (k >= 0) & (ids < ends[kc])
    if unknown is None and not inside.all():
        bad = int(ids[~inside][0])
        raise CorruptFileError(f"particle id {bad} lies in no mk block; its mk cannot be derived")
    return np.where(inside, mks[kc], np.int32(-1 if unknown is None else unknown)).astype(np.int32)
