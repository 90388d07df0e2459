"""Read a data folder (Part_XXXX.bi4, Part_Head.ibi4, PartOut_XXX.obi4) Part by Part as numpy arrays.

One reader serves our solver's output and DualSPHysics's: both write the JPartDataBi4 layout
(``shared/reference/bi4-format.md`` part B). Particle type and mk are not stored per particle; they follow from the
id ranges of the mk blocks (B.8), taken from ``Part_Head.ibi4`` or, without it, from the case XML ``<particles>``.
Kernel and viscosity settings, which the Part files do not carry, come from the case XML (``-filexml`` or the
solver's ``<Case>.xml`` copy next to the data).
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from formats import partdata
from formats.casexml import parse_xml
from formats.errors import CaseError, ConfigError, CorruptFileError, FormatError, ReadError

log = logging.getLogger(__name__)

__all__ = [
    "TYPE_CODES",
    "TYPE_NAMES",
    "CaseMeta",
    "MkBlockInfo",
    "Part",
    "PartOut",
    "find_case_xml",
    "iter_partout",
    "iter_parts",
    "list_parts",
    "read_case_meta",
    "read_part",
]

#: particle type codes as DualSPHysics's VTK/CSV output writes them (B.8)
TYPE_NAMES: tuple[str, ...] = ("fixed", "moving", "floating", "fluid")
TYPE_CODES: dict[str, int] = {n: i for i, n in enumerate(TYPE_NAMES)}



@dataclass(frozen=True)
class MkBlockInfo:
    """One mk block: particles with ids in [begin, begin + count) have this type and mk."""

    type: str  # fixed, moving, floating, fluid
    mk: int
    mktype: int
    begin: int
    count: int


@dataclass
class CaseMeta:
    """Case constants a post-processing tool needs (from Part_Head.ibi4 / Part root values / case XML).

    Attributes:
        dp: particle spacing [m]; h: smoothing length [m]; b: Tait constant [Pa]; rhop0: reference density
        [kg/m^3]; gamma: polytropic exponent; massbound / massfluid: particle masses [kg]; data2d: 2-D case
        (y is then fixed at data2dposy); gravity [m/s^2]; kernel: ``"wendland"`` or ``"cubic"``.
    """

    dp: float
    h: float
    b: float
    rhop0: float
    gamma: float
    massbound: float
    massfluid: float
    data2d: bool
    data2dposy: float
    casenp: int
    nfixed: int
    nmoving: int
    nfloat: int
    nfluid: int
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    kernel: str = "wendland"
    case_name: str = ""
    app_name: str = ""
    mkblocks: list[MkBlockInfo] = field(default_factory=list)
    visco_type: int | None = None
    visco_value: float | None = None
    source: str = ""
    float_masspart: dict[int, float] = field(default_factory=dict)  # floating mk -> particle mass [kg] (case XML)

    @property
    def dim(self) -> int:
        """Spatial dimension (2 or 3)."""
        return 2 if self.data2d else 3

    @property
    def nbound(self) -> int:
        """Number of boundary particles (fixed + moving + floating)."""
        return self.nfixed + self.nmoving + self.nfloat

    def type_of(self, idp: np.ndarray) -> np.ndarray:
        """Return the type code (0 fixed, 1 moving, 2 floating, 3 fluid) of each id (B.8)."""
        return partdata.particle_type_from_id(idp, (self.nfixed, self.nmoving, self.nfloat, self.nfluid))

    def mk_of(self, idp: np.ndarray) -> np.ndarray:
        """Return the mk of each id from the block id ranges; ids beyond the blocks (inlet particles) get -1."""
        return partdata.mk_from_id(idp, self.mkblocks, unknown=-1)

    def mass_of(self, ptype: np.ndarray, mk: np.ndarray | None = None) -> np.ndarray:
        """Return the particle mass [kg]: MassFluid / MassBound by type, and a floating body's ``<masspart>``
        (from the case XML) for its mk when ``mk`` is given."""
        m = np.where(ptype == TYPE_CODES["fluid"], self.massfluid, self.massbound)
        if mk is not None and self.float_masspart:
            for body_mk, mp in self.float_masspart.items():
                m = np.where(mk == body_mk, mp, m)
        return m

    def pressure(self, rhop: np.ndarray) -> np.ndarray:
        """Tait EOS p = B ((rho/rho0)^gamma - 1) [Pa] (sph-core.md section 2; Monaghan 1994)."""
        r = rhop.astype(np.float64) / self.rhop0
        return (self.b * (r**self.gamma - 1.0)).astype(np.float32)


@dataclass
class Part:
    """One PART: particle arrays in file order (not sorted), plus type and mk derived from the ids.

    Attributes:
        cpart: PART number; time: simulated time [s]; step: time steps so far; nout: particles excluded since the
        previous PART; idp: (N,) uint32; pos: (N, 3) float64 [m]; vel: (N, 3) float32 [m/s]; rhop: (N,) float32
        [kg/m^3]; ptype: (N,) uint8 codes (TYPE_NAMES); mk: (N,) int32; extra: other per-particle arrays by name.
    """

    cpart: int
    time: float
    step: int
    nout: int
    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    ptype: np.ndarray
    mk: np.ndarray
    path: str = ""
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.idp.shape[0])

    def subset(self, mask: np.ndarray) -> Part:
        """Return a copy holding only the particles where ``mask`` is True."""
        return Part(self.cpart, self.time, self.step, self.nout, self.idp[mask], self.pos[mask], self.vel[mask],
                    self.rhop[mask], self.ptype[mask], self.mk[mask], self.path,
                    {k: v[mask] for k, v in self.extra.items()})


@dataclass
class PartOut:
    """Particles excluded in one PART (PartOut_XXX.obi4 record, B.7); motive 1 position, 2 density, 3 movement."""

    cpart: int
    time: float
    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    motive: np.ndarray


# ---------------------------------------------------------------------------------------------------------------------
# file access through formats.partdata
# ---------------------------------------------------------------------------------------------------------------------


def _guard(path: Path, fn, *args):
    """Call a formats.partdata reader, turning low-level failures into ReadError/CorruptFileError with the path."""
    if not path.is_file():
        raise ReadError(f"{path}: file not found")
    try:
        return fn(*args)
    except FormatError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CorruptFileError(f"{path}: cannot read the file ({exc})") from None


def list_parts(dirdata: str | os.PathLike, first: int | None = None, last: int | None = None) -> list[tuple[int, Path]]:
    """Return ``(cpart, path)`` of the Part_XXXX.bi4 files in a folder, in PART order, within [first, last].

    Raises:
        ReadError: the folder does not exist or holds no Part file in the range.
    """
    d = Path(dirdata)
    if not d.is_dir():
        raise ReadError(f"{d}: data folder not found (expected the folder with Part_XXXX.bi4, e.g. <dirout>/data)")
    parts = partdata.list_part_files(d)
    if not parts:
        raise ReadError(f"{d}: no Part_XXXX.bi4 files in the data folder")
    sel = [(c, p) for c, p in parts if (first is None or c >= first) and (last is None or c <= last)]
    if not sel:
        raise ReadError(f"{d}: no Part file with number in [{first}, {last}] "
                        f"(available {parts[0][0]}..{parts[-1][0]})")
    return sel


def find_case_xml(dirdata: str | os.PathLike, filexml: str | None = None, case_name: str = "") -> Path | None:
    """Locate the case XML: ``filexml`` as given, or (``None``/``AUTO``) the solver's copy next to the data.

    DualSPHysics's ``-filexml AUTO`` loads the XML used by the simulation; our solver and DualSPHysics keep
    ``<dirout>/<Case>.xml`` beside ``<dirout>/data``. Returns None when AUTO finds nothing.
    """
    if filexml is not None and Path(filexml).name.upper() != "AUTO":
        p = Path(filexml)
        if not p.is_file() and p.with_suffix(".xml").is_file():
            p = p.with_suffix(".xml")
        if not p.is_file():
            raise ReadError(f"{filexml}: case XML file not found (-filexml)")
        return p
    d = Path(dirdata).resolve()
    cands: list[Path] = []
    for folder in (d, d.parent):
        if case_name:
            cands.append(folder / f"{case_name}.xml")
        cands.extend(sorted(folder.glob("*.xml")))
    for c in cands:
        if c.is_file() and _looks_like_case_xml(c):
            return c
    return None


def _looks_like_case_xml(p: Path) -> bool:
    try:
        with open(p, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    return b"<case" in head and b"_Def" not in p.name.encode()


def _xml_info(path: Path) -> tuple[list[MkBlockInfo], str | None, dict[str, float]]:
    """Read mk blocks, the kernel name and constants from a case XML (hardened lxml parser of formats).

    Floating bodies' particle masses come back in the constants as ``masspart_<mk>``.
    """
    tree = parse_xml(path)  # hardened: no entities, no DTD, no network; keeps sourceline
    root = tree.getroot()
    blocks: list[MkBlockInfo] = []
    consts: dict[str, float] = {}
    parts_el = root.find(".//casedef/particles")
    if parts_el is None:
        parts_el = root.find(".//particles")
    if parts_el is not None:
        for el in parts_el:
            if not isinstance(el.tag, str) or el.tag.startswith("_") or el.tag not in TYPE_CODES:
                continue
            try:
                blocks.append(MkBlockInfo(el.tag, int(el.get("mk")), int(el.get("mkbound", el.get("mkfluid", 0))),
                                          int(el.get("begin")), int(el.get("count"))))
            except (TypeError, ValueError):
                raise CaseError(f"{path}:{el.sourceline} <{el.tag}>: attributes mk, begin and count must be "
                                "integers") from None
            mp = el.find("masspart") if el.tag == "floating" else None
            if mp is not None:
                try:
                    consts[f"masspart_{blocks[-1].mk}"] = float(mp.get("value"))
                except (TypeError, ValueError):
                    raise CaseError(f"{path}:{mp.sourceline} <masspart>: value must be a number") from None
    kernel = None
    for p in root.iter("parameter"):
        if p.get("key", "").lower() == "kernel":
            v = p.get("value", "").strip()
            kernel = {"1": "cubic", "2": "wendland"}.get(v)
            if kernel is None:
                raise CaseError(f"{path}:{p.sourceline} <parameter key=\"Kernel\">: value \"{v}\" is not supported; "
                                "expected 1 (cubic) or 2 (Wendland)")
    ct = root.find(".//constants")
    if ct is not None:
        for name in ("dp", "h", "b", "rhop0", "gamma", "massbound", "massfluid", "data2dposy"):
            el = ct.find(name)
            if el is not None and el.get("value") is not None:
                try:
                    consts[name] = float(el.get("value"))
                except ValueError:
                    raise CaseError(f"{path}:{el.sourceline} <{name}>: value must be a number") from None
        el = ct.find("data2d")
        if el is not None:
            consts["data2d"] = float(el.get("value", "false").strip().lower() in ("true", "1"))
        el = ct.find("gravity")
        if el is not None:
            for a in "xyz":
                consts["gravity" + a] = float(el.get(a, "0"))
    return blocks, kernel, consts


def read_case_meta(dirdata: str | os.PathLike, filexml: str | None = None,
                   sample: str | os.PathLike | None = None) -> CaseMeta:
    """Collect the case constants and mk blocks of a data folder.

    Order of sources: ``Part_Head.ibi4`` (what DualSPHysics's tools require), else the root values of the first
    Part file; mk blocks from Part_Head ``MkBlocks`` or the case XML; the kernel from the XML parameter ``Kernel``
    (Wendland when no XML is found, the DualSPHysics default). ``sample`` is the Part/Case.bi4 file whose root
    values are used when the folder has no Part_Head.ibi4 (default: its first Part file).

    Raises:
        ReadError / CorruptFileError: unreadable files; CaseError: bad XML.
    """
    d = Path(dirdata)
    head_path = d / "Part_Head.ibi4"
    blocks: list[MkBlockInfo] = []
    visco_type = visco_value = None
    g: tuple[float, float, float] | None = None
    if head_path.is_file():
        head = _guard(head_path, partdata.read_part_head, head_path)
        src, rhop0, g = head_path, head.rhop_zero, tuple(head.gravity)
        visco_type, visco_value = head.visco_type, head.visco_value
        blocks = [MkBlockInfo(b.type_name, b.mk, b.mktype, b.begin, b.count) for b in head.mk_blocks]
        info = head
        data2d, posy = head.data2d, head.data2d_posy
    else:
        first = Path(sample) if sample is not None else list_parts(d)[0][1]
        info, _ = _guard(first, partdata.read_part, first)
        src, rhop0 = first, info.rhop0
        data2d, posy = info.data2d, info.data2d_posy or 0.0
    if not (info.h > 0 and info.dp > 0 and rhop0 > 0):
        raise CorruptFileError(f"{src}: Dp, H and RhopZero/Rhop0 must be positive (got {info.dp}, {info.h}, "
                               f"{rhop0}); not a valid simulation output")
    case_name = info.case_name
    xml = find_case_xml(d, filexml, case_name)
    kernel = "wendland"
    float_mass: dict[int, float] = {}
    if xml is not None:
        xblocks, xkernel, consts = _xml_info(xml)
        total = sum(b.count for b in xblocks)
        explicit = filexml is not None and Path(filexml).name.upper() != "AUTO"
        if xblocks and total != int(info.case_np):
            msg = (f"{xml}: mk blocks hold {total} particles but the data says CaseNp = {info.case_np}; the case XML "
                   "does not belong to this data folder")
            if explicit:
                raise CaseError(msg)
            log.warning("%s (ignored)", msg)
            xml, xblocks, xkernel, consts = None, [], None, {}
        float_mass = {int(k.split("_", 1)[1]): v for k, v in consts.items() if k.startswith("masspart_")}
        if not blocks:
            blocks = xblocks
        if xkernel:
            kernel = xkernel
        if g is None and "gravityz" in consts:
            g = (consts["gravityx"], consts["gravityy"], consts["gravityz"])
    meta = CaseMeta(
        dp=float(info.dp), h=float(info.h), b=float(info.b), rhop0=float(rhop0), gamma=float(info.gamma),
        massbound=float(info.massbound), massfluid=float(info.massfluid), data2d=bool(data2d),
        data2dposy=float(posy), casenp=int(info.case_np), nfixed=int(info.case_nfixed),
        nmoving=int(info.case_nmoving), nfloat=int(info.case_nfloat), nfluid=int(info.case_nfluid),
        gravity=tuple(float(x) for x in (g or (0.0, 0.0, -9.81))), kernel=kernel, case_name=case_name,
        app_name=info.app_name, mkblocks=blocks, visco_type=visco_type, visco_value=visco_value, source=str(src),
        float_masspart=float_mass,
    )
    if blocks and sum(b.count for b in blocks) != meta.casenp:
        raise CorruptFileError(f"{head_path}: MkBlocks hold {sum(b.count for b in blocks)} particles but CaseNp = "
                               f"{meta.casenp}")
    return meta


def read_part(path: str | os.PathLike, meta: CaseMeta) -> Part:
    """Read one Part_XXXX.bi4 file into a :class:`Part` (type and mk from ``meta``).

    Raises:
        ReadError: missing file; CorruptFileError: truncated file, missing arrays, wrong array sizes.
    """
    p = Path(path)
    _, pd = _guard(p, partdata.read_part, p)
    idp = np.asarray(pd.idp, dtype=np.uint32)
    n = len(idp)
    extra = {a.name: np.asarray(a.data) for a in pd.extra_arrays if np.asarray(a.data).shape[:1] == (n,)}
    return Part(cpart=int(pd.cpart), time=float(pd.time_step), step=int(pd.step), nout=int(pd.nout), idp=idp,
                pos=np.asarray(pd.pos, dtype=np.float64).reshape(n, 3),
                vel=np.asarray(pd.vel, dtype=np.float32).reshape(n, 3), rhop=np.asarray(pd.rhop, dtype=np.float32),
                ptype=meta.type_of(idp), mk=meta.mk_of(idp), path=str(p), extra=extra)


def _progress(it: Iterable, total: int, desc: str, enabled: bool | None) -> Iterable:
    """Wrap ``it`` in a tqdm bar when writing to a terminal (or when forced)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, desc=desc, unit="part", leave=False)


def iter_parts(
    dirdata: str | os.PathLike,
    first: int | None = None,
    last: int | None = None,
    types: Iterable[str] | None = None,
    mks: Iterable[int] | None = None,
    ids: Iterable[int] | None = None,
    meta: CaseMeta | None = None,
    filexml: str | None = None,
    progress: bool | None = False,
) -> Iterator[Part]:
    """Yield the Parts of a data folder in order, filtered by PART range, type names, mk and id.

    Args:
        dirdata: folder with Part_XXXX.bi4 (and Part_Head.ibi4).
        first, last: inclusive PART numbers (DualSPHysics ``-first:`` / ``-last:``).
        types: type names to keep (``fixed``, ``moving``, ``floating``, ``fluid``); None keeps all.
        mks: mk values to keep; ids: particle ids to keep.
        meta: case information (read from the folder when None).
        filexml: case XML for mk blocks/kernel (``AUTO`` or None: look next to the data).
        progress: tqdm bar; None = only when stderr is a terminal.
    """
    from postproc.select import particle_mask

    meta = meta or read_case_meta(dirdata, filexml)
    files = list_parts(dirdata, first, last)
    for _cpart, path in _progress(files, len(files), "Parts", progress):
        part = read_part(path, meta)
        mask = particle_mask(part, types=types, mks=mks, ids=ids)
        yield part if mask is None else part.subset(mask)


def iter_partout(dirdata: str | os.PathLike, first: int | None = None, last: int | None = None) -> Iterator[PartOut]:
    """Yield the excluded-particle records (one per PART with exclusions) of all PartOut blocks, in order."""
    d = Path(dirdata)
    if not d.is_dir():
        raise ReadError(f"{d}: data folder not found")
    block = 0
    while (path := partdata.partout_file_name(d, block)).is_file():
        _, recs = _guard(path, partdata.read_partout, path)
        for r in recs:
            if (first is not None and r.cpart < first) or (last is not None and r.cpart > last):
                continue
            n = len(r.idp)
            yield PartOut(cpart=int(r.cpart), time=float(r.time_step), idp=np.asarray(r.idp, dtype=np.uint32),
                          pos=np.asarray(r.pos, dtype=np.float64).reshape(n, 3),
                          vel=np.asarray(r.vel, dtype=np.float32).reshape(n, 3),
                          rhop=np.asarray(r.rhop, dtype=np.float32), motive=np.asarray(r.motive, dtype=np.uint8))
        block += 1


def check_range(first: int | None, last: int | None) -> None:
    """Raise ConfigError when ``-first`` is after ``-last``."""
    if first is not None and last is not None and first > last:
        raise ConfigError(f"-first:{first} is after -last:{last}")
