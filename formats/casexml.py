"""Case.xml (the case file GenCase writes and the solver reads) <-> dataclasses, with a hardened lxml parser.

Reads what the DualSPHysics solver reads (``bi4-format.md`` C, ``case-xml.md`` 2 and 5): ``<constants>``,
``<particles>`` (with JCaseParts' checks), ``<parameters>`` (key -> text, typed getters, ``active="false"``
removal, ``<simulationdomain>``), and keeps ``<special>`` and ``<motion>`` as raw elements for the modules that
own them. Also builds the ``<particles>`` and ``<constants>`` elements GenCase writes, with GenCase's number
formatting (:func:`fmt_g`, :func:`fmt_natural`), and serialises trees the way TinyXML does
(:func:`tinyxml_string`). Every error names ``file:line <element>``.
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lxml import etree

from .errors import CaseError, reading, where

__all__ = [
    "BLOCK_KINDS",
    "CaseXml",
    "Constants",
    "DomainValue",
    "FloatingData",
    "MkBlock",
    "Parameter",
    "Parameters",
    "ParticlesDef",
    "SimulationDomain",
    "constants_element",
    "fmt_g",
    "fmt_natural",
    "fmt_range_list",
    "parse_bool",
    "parse_int",
    "parse_number",
    "parse_xml",
    "particles_element",
    "read_case_xml",
    "read_constants",
    "read_parameters",
    "read_particles",
    "tinyxml_string",
]

log = logging.getLogger(__name__)

#: block element names in the required id/type order (type codes 0..3)
BLOCK_KINDS = ("fixed", "moving", "floating", "fluid")
MAX_BLOCKS_PER_TYPE = 2047  # default solver build (16-bit particle codes)
_REQUIRED: Any = object()
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_INT = re.compile(r"[+-]?\d+")


# ------------------------------------------------------------------------------------------------- parsing


def parse_xml(path: str | os.PathLike, keep_comments: bool = False) -> etree._ElementTree:
    """Parse an XML file safely: no entity expansion, no DTD loading, no network, size limits on.

    Every element keeps ``sourceline``. Comments and processing instructions are dropped unless
    ``keep_comments`` (so ``for child in elem`` yields elements only).

    Raises:
        ReadError: the file is missing or unreadable.
        CaseError: malformed XML (``file:line: message`` from lxml) or a DOCTYPE declaring entities.
    """
    p = Path(path)
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                             remove_comments=not keep_comments, remove_pis=not keep_comments, dtd_validation=False)
    with reading(p, "an XML file"):
        data = p.read_bytes()
    try:
        root = etree.fromstring(data, parser, base_url=str(p))
    except etree.XMLSyntaxError as e:
        line = e.lineno if e.lineno else None
        raise CaseError(f"{where(p, line)}malformed XML: {e.msg}") from None
    tree = root.getroottree()
    dtd = tree.docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        raise CaseError(f"{where(p, 1)}DOCTYPE with entity declarations is not allowed in case files")
    for el in root.iter(etree.Entity):
        raise CaseError(f"{where(p, el.sourceline)}entity reference &{el.name}; is not allowed in case files")
    return tree


def _loc(src: str | os.PathLike | None, el: etree._Element | None) -> str:
    if el is None:
        return where(src)
    return where(src, el.sourceline, el.tag if isinstance(el.tag, str) else None)


def parse_number(text: str | None, what: str = "value", src: Any = None, el: etree._Element | None = None) -> float:
    """Parse a real as the DualSPHysics XML reader does (syntax check, then C ``atof``); spaces are trimmed."""
    t = (text or "").strip()
    if not _NUMBER.fullmatch(t):
        hint = " (expressions starting with # are not supported in Case.xml yet)" if t.startswith("#") else ""
        raise CaseError(f"{_loc(src, el)}{what} {text!r} is not a valid real number{hint}")
    return float(t)


def parse_int(text: str | None, what: str = "value", src: Any = None, el: etree._Element | None = None) -> int:
    """Parse an integer literal (DualSPHysics refuses ``1.0`` where an int is expected)."""
    t = (text or "").strip()
    if not _INT.fullmatch(t):
        raise CaseError(f"{_loc(src, el)}{what} {text!r} is not a valid integer")
    return int(t)


def parse_bool(text: str | None, what: str = "value", src: Any = None, el: etree._Element | None = None) -> bool:
    """Parse ``true``/``false`` (any case) or ``1``/``0``."""
    t = (text or "").strip().lower()
    if t in ("true", "1"):
        return True
    if t in ("false", "0"):
        return False
    raise CaseError(f"{_loc(src, el)}{what} {text!r} is not a valid boolean; expected true, false, 1 or 0")


def _raw(el: etree._Element, name: str, src: Any, default: Any) -> str | None:
    """The attribute's text, None when it is absent and has a default; absent and required -> CaseError."""
    v = el.get(name)
    if v is None and default is _REQUIRED:
        raise CaseError(f"{_loc(src, el)}attribute {name!r} is missing")
    return v


def _attr(el: etree._Element, name: str, src: Any, default: Any = _REQUIRED) -> str:
    v = _raw(el, name, src, default)
    return default if v is None else v


def _num(el: etree._Element, name: str, src: Any, default: Any = _REQUIRED) -> float:
    v = _raw(el, name, src, default)
    if v is None:
        return default
    return parse_number(v, f"attribute {name}", src, el)


def _int(el: etree._Element, name: str, src: Any, default: Any = _REQUIRED, lo: int | None = None,
         hi: int | None = None) -> int:
    v = _raw(el, name, src, default)
    if v is None:
        return default
    i = parse_int(v, f"attribute {name}", src, el)
    if (lo is not None and i < lo) or (hi is not None and i > hi):
        raise CaseError(f"{_loc(src, el)}attribute {name}={i} out of range [{lo}, {hi}]")
    return i


def _vec3(el: etree._Element, src: Any, names: Sequence[str] = ("x", "y", "z")) -> tuple[float, float, float]:
    return tuple(_num(el, n, src) for n in names)  # type: ignore[return-value]


def _child(parent: etree._Element, name: str, src: Any, required: bool = True) -> etree._Element | None:
    el = parent.find(name)
    if el is None and required:
        raise CaseError(f"{_loc(src, parent)}element <{name}> is missing")
    return el


# ------------------------------------------------------------------------------------------------- formatting


def fmt_g(v: float) -> str:
    """C printf ``%g`` (6 significant digits, shortest of %e/%f, trailing zeros removed), as GenCase writes
    gravity, cflnumber, gamma, rhop0, dp and data2dposy."""
    return "%g" % v


def fmt_natural(v: float, digits: int = 11) -> str:
    """GenCase's fixed-point format for h, b, massbound, massfluid (bi4-format.md C.3).

    k = digits before the point of |v| in its ``%.{digits}f`` rendering (for |v| < 1: minus the number of zeros
    right after the point); print with ``%.{max(digits-k, 0)}f`` and drop trailing zeros (and a bare point).
    E.g. 0.014722431864335458 -> ``0.014722431864``, 162005.14285714287 -> ``162005.14286``.
    """
    if math.isnan(v) or math.isinf(v):
        return "%g" % v
    a = abs(v)
    base = "%.*f" % (digits, a)
    ipart, _, dec = base.partition(".")
    if a < 1 and ipart == "0":
        k = -(len(dec) - len(dec.lstrip("0")))
    else:
        k = len(ipart)
    s = "%.*f" % (max(digits - k, 0), v)
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    if s in ("-0", ""):
        s = "0"
    return s


def fmt_range_list(values: Iterable[int]) -> str:
    """``10-11,20`` notation of a set of integers (GenCase ``_summary`` mkvalues)."""
    vs = sorted(set(int(v) for v in values))
    out: list[str] = []
    i = 0
    while i < len(vs):
        j = i
        while j + 1 < len(vs) and vs[j + 1] == vs[j] + 1:
            j += 1
        out.append(str(vs[i]) if i == j else f"{vs[i]}-{vs[j]}")
        i = j + 1
    return ",".join(out)


def _fmt_bool(b: bool) -> str:
    return "true" if b else "false"


# ------------------------------------------------------------------------------------------------- constants


@dataclass
class Constants:
    """``<constants>`` of a Case.xml (C.3). Values are the parsed doubles (the solver converts most to float).

    When built by gencase the fields hold the unrounded values (Case.bi4 gets those); the XML text is rounded by
    :func:`constants_element`.
    """

    data2d: bool
    gravity: tuple[float, float, float]
    cflnumber: float
    gamma: float
    rhop0: float
    dp: float
    h: float
    b: float
    massbound: float
    massfluid: float
    data2dposy: float | None = None
    eps: float | None = None
    sourcelines: dict[str, int] = field(default_factory=dict, repr=False, compare=False)

    @property
    def cs0(self) -> float:
        """Speed of sound the solver derives: sqrt(gamma * b / rhop0) [m/s] (case-xml.md 2)."""
        return math.sqrt(self.gamma * self.b / self.rhop0)


def read_constants(el: etree._Element, src: Any = None) -> Constants:
    """Read a ``<constants>`` element; the solver's required entries must be present."""

    def value(name: str, required: bool = True) -> tuple[float | None, etree._Element | None]:
        c = el.find(name)
        if c is None:
            if required:
                raise CaseError(f"{_loc(src, el)}element <{name}> is missing (required by the solver)")
            return None, None
        lines[name] = c.sourceline
        return _num(c, "value", src), c

    lines: dict[str, int] = {}
    d2 = el.find("data2d")
    if d2 is None:
        raise CaseError(f"{_loc(src, el)}element <data2d> is missing (required by the solver)")
    data2d = parse_bool(_attr(d2, "value", src), "data2d value", src, d2)
    g = _child(el, "gravity", src)
    lines["gravity"] = g.sourceline
    posy, _ = value("data2dposy", required=data2d)
    vals = {n: value(n)[0] for n in ("cflnumber", "gamma", "rhop0", "dp", "h", "b", "massbound", "massfluid")}
    eps, _ = value("eps", required=False)
    c = Constants(data2d=data2d, gravity=_vec3(g, src), data2dposy=posy, eps=eps, sourcelines=lines, **vals)
    if c.b == 0:
        raise CaseError(f"{where(src, lines.get('b'), 'b')}constant b cannot be zero")
    return c


def constants_element(c: Constants) -> etree._Element:
    """The ``<constants>`` element GenCase writes (order, attributes and number formats of C.3)."""
    el = etree.Element("constants")

    def sub(name: str, units: str | None = None, **attrs: str) -> None:
        e = etree.SubElement(el, name)
        for k, v in attrs.items():
            e.set(k, v)
        if units:
            e.set("units_comment", units)

    sub("data2d", value=_fmt_bool(c.data2d))
    if c.data2d:
        sub("data2dposy", "metres (m)", value=fmt_g(c.data2dposy or 0.0))
    sub("gravity", "m/s^2", x=fmt_g(c.gravity[0]), y=fmt_g(c.gravity[1]), z=fmt_g(c.gravity[2]))
    sub("cflnumber", value=fmt_g(c.cflnumber))
    sub("gamma", value=fmt_g(c.gamma))
    sub("rhop0", "kg/m^3", value=fmt_g(c.rhop0))
    if c.eps is not None:
        sub("eps", value=fmt_g(c.eps))
    sub("dp", "metres (m)", value=fmt_g(c.dp))
    sub("h", "metres (m)", value=fmt_natural(c.h, 11))
    sub("b", "Pascal (Pa)", value=fmt_natural(c.b, 11))
    sub("massbound", "kg", value=fmt_natural(c.massbound, 11))
    sub("massfluid", "kg", value=fmt_natural(c.massfluid, 11))
    return el


# ------------------------------------------------------------------------------------------------- particles


@dataclass
class FloatingData:
    """Body data of a ``<floating>`` block (C.2). ``inertia`` is the full 3x3 matrix (diagonal when given as
    x, y, z). Optional motion restrictions default to free (1, 1, 1); initial velocities to zero."""

    massbody: float
    masspart: float
    center: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    translation_dof: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation_dof: tuple[float, float, float] = (1.0, 1.0, 1.0)
    linearvelini: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angularvelini: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class MkBlock:
    """One block of ``<particles>``: ids [begin, begin+count), absolute ``mk`` = mktype + mkboundfirst (bound) or
    mktype + mkfluidfirst (fluid); ``mktype`` is the mkbound/mkfluid number."""

    kind: str
    mktype: int
    mk: int
    begin: int
    count: int
    refmotion: int | None = None
    property_name: str | None = None  # the ``property`` attribute
    floating: FloatingData | None = None
    sourceline: int | None = field(default=None, compare=False)
    element: etree._Element | None = field(default=None, repr=False, compare=False)

    @property
    def ptype(self) -> int:
        """Type code 0 fixed, 1 moving, 2 floating, 3 fluid."""
        return BLOCK_KINDS.index(self.kind)

    @property
    def is_bound(self) -> bool:
        """True for fixed, moving and floating blocks."""
        return self.kind != "fluid"

    @property
    def end(self) -> int:
        """One past the last id."""
        return self.begin + self.count


@dataclass
class ParticlesDef:
    """``<particles>``: totals, mk numbering and the blocks in id order."""

    np: int
    nb: int
    nbf: int
    mkboundfirst: int
    mkfluidfirst: int
    blocks: list[MkBlock]
    properties: etree._Element | None = field(default=None, repr=False, compare=False)

    @property
    def counts(self) -> tuple[int, int, int, int]:
        """(nfixed, nmoving, nfloat, nfluid)."""
        return tuple(sum(b.count for b in self.blocks if b.kind == k) for k in BLOCK_KINDS)  # type: ignore

    def blocks_of(self, kind: str) -> list[MkBlock]:
        """Blocks of one kind (``fixed``, ``moving``, ``floating``, ``fluid``)."""
        return [b for b in self.blocks if b.kind == kind]

    def block_by_mk(self, mk: int) -> MkBlock | None:
        """The block with absolute mk ``mk``."""
        return next((b for b in self.blocks if b.mk == mk), None)

    def mk_block_infos(self) -> list[Any]:
        """The blocks as :class:`formats.partdata.MkBlockInfo` (for Part_Head.ibi4)."""
        from .partdata import MkBlockInfo

        return [MkBlockInfo(b.ptype, b.mk, b.mktype, b.count, b.begin) for b in self.blocks]

    def check(self, src: Any = None, line: int | None = None) -> None:
        """JCaseParts' rules (C.2): totals, type order, running begins, unique mkbound/mkfluid, 32-bit counts."""
        loc = where(src, line, "particles")
        last = 0
        running = 0
        seen: set[tuple[bool, int]] = set()
        per_type = [0, 0, 0, 0]
        for b in self.blocks:
            bl = where(src, b.sourceline, b.kind)
            if b.ptype < last:
                raise CaseError(f"{bl}{b.kind} block after a {BLOCK_KINDS[last]} block; blocks must be ordered "
                                "fixed, moving, floating, fluid")
            last = b.ptype
            key = (b.is_bound, b.mktype)
            if key in seen:
                name = "mkbound" if b.is_bound else "mkfluid"
                raise CaseError(f"{bl}{name}={b.mktype} is used by more than one block")
            seen.add(key)
            if b.count < 0 or b.count >= 2**32:
                raise CaseError(f"{bl}count={b.count} must be in [0, 2^32)")
            if b.begin != running:
                raise CaseError(f"{bl}begin={b.begin}, expected {running} (the sum of the counts before it)")
            running += b.count
            per_type[b.ptype] += 1
        for t, n in enumerate(per_type):
            if n > MAX_BLOCKS_PER_TYPE:
                raise CaseError(f"{loc}{n} {BLOCK_KINDS[t]} blocks; at most {MAX_BLOCKS_PER_TYPE} are supported")
        nfixed, _, _, nfluid = self.counts
        if self.np != running or self.nb != self.np - nfluid or self.nbf != nfixed:
            raise CaseError(f"{loc}the amount of particles does not match the header: np={self.np}, nb={self.nb}, "
                            f"nbf={self.nbf}; the blocks give np={running}, nb={running - nfluid}, nbf={nfixed}")


def _floating(el: etree._Element, src: Any) -> FloatingData:
    def v3(names: Sequence[str], default: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
        for n in names:
            c = el.find(n)
            if c is not None:
                return _vec3(c, src)
        if default is None:
            raise CaseError(f"{_loc(src, el)}element <{names[0]}> is missing")
        return default

    inertia_el = _child(el, "inertia", src)
    rows = inertia_el.findall("values")
    if rows:
        if len(rows) != 3:
            raise CaseError(f"{_loc(src, inertia_el)}full inertia needs 3 <values> rows, found {len(rows)}")
        inertia = tuple(tuple(_num(r, f"v{i + 1}{j + 1}", src) for j in range(3)) for i, r in enumerate(rows))
    else:
        d = _vec3(inertia_el, src)
        inertia = ((d[0], 0.0, 0.0), (0.0, d[1], 0.0), (0.0, 0.0, d[2]))
    return FloatingData(
        massbody=_num(_child(el, "massbody", src), "value", src),
        masspart=_num(_child(el, "masspart", src), "value", src),
        center=_vec3(_child(el, "center", src), src),
        inertia=inertia,  # type: ignore[arg-type]
        translation_dof=v3(("translationDOF", "translation"), (1.0, 1.0, 1.0)),
        rotation_dof=v3(("rotationDOF", "rotation"), (1.0, 1.0, 1.0)),
        linearvelini=v3(("linearvelini", "velini"), (0.0, 0.0, 0.0)),
        angularvelini=v3(("angularvelini", "omegaini"), (0.0, 0.0, 0.0)),
    )


def read_particles(el: etree._Element, src: Any = None) -> ParticlesDef:
    """Read and check a ``<particles>`` element (JCaseParts)."""
    mkboundfirst = _int(el, "mkboundfirst", src, lo=0, hi=65535)
    mkfluidfirst = _int(el, "mkfluidfirst", src, lo=0, hi=65535)
    blocks: list[MkBlock] = []
    properties = None
    for c in el:
        tag = c.tag
        if not isinstance(tag, str) or tag.startswith("_"):
            continue
        if tag == "properties":
            properties = c
            continue
        if tag not in BLOCK_KINDS:
            raise CaseError(f"{_loc(src, c)}unknown element in <particles>; expected "
                            f"{', '.join(BLOCK_KINDS)}, properties or a name starting with _")
        bound = tag != "fluid"
        mktype = _int(c, "mkbound" if bound else "mkfluid", src, lo=0, hi=65535)
        mk = mktype + (mkboundfirst if bound else mkfluidfirst)
        if c.get("mk") is not None and c.get("mk") != str(mk):
            log.warning("%smk=%s differs from the computed mk %d; the computed one is used", _loc(src, c),
                        c.get("mk"), mk)
        blk = MkBlock(kind=tag, mktype=mktype, mk=mk, begin=_int(c, "begin", src, lo=0),
                      count=_int(c, "count", src, lo=0), property_name=c.get("property"), sourceline=c.sourceline,
                      element=c)
        if tag == "moving":
            blk.refmotion = _int(c, "refmotion", src, lo=0)
        if tag == "floating":
            blk.floating = _floating(c, src)
        blocks.append(blk)
    p = ParticlesDef(np=_int(el, "np", src, lo=0), nb=_int(el, "nb", src, lo=0), nbf=_int(el, "nbf", src, lo=0),
                     mkboundfirst=mkboundfirst, mkfluidfirst=mkfluidfirst, blocks=blocks, properties=properties)
    p.check(src, el.sourceline)
    return p


def particles_element(p: ParticlesDef, pos_min: Sequence[float], pos_max: Sequence[float]) -> etree._Element:
    """The ``<particles>`` element GenCase writes, ``<_summary>`` first (C.2).

    ``pos_min``/``pos_max`` are the particle limits. Floating body values are written with ``repr`` precision
    (GenCase's exact number format for them has not been checked against a real file).
    """
    p.check()
    el = etree.Element("particles")
    for k in ("np", "nb", "nbf", "mkboundfirst", "mkfluidfirst"):
        el.set(k, str(getattr(p, k)))
    summ = etree.SubElement(el, "_summary")
    pos = etree.SubElement(summ, "positions", units_comment="metres (m)")
    for name, v in (("posmin", pos_min), ("posmax", pos_max)):
        etree.SubElement(pos, name, x=fmt_g(v[0]), y=fmt_g(v[1]), z=fmt_g(v[2]))
    for kind in BLOCK_KINDS:
        bl = p.blocks_of(kind)
        n = sum(b.count for b in bl)
        if n == 0:
            continue
        first = min(b.begin for b in bl if b.count)
        etree.SubElement(summ, kind, count=str(n), id=f"{first}-{first + n - 1}", mkcount=str(len(bl)),
                         mkvalues=fmt_range_list(b.mk for b in bl))
    for b in p.blocks:
        e = etree.SubElement(el, b.kind)
        e.set("mkbound" if b.is_bound else "mkfluid", str(b.mktype))
        e.set("mk", str(b.mk))
        e.set("begin", str(b.begin))
        e.set("count", str(b.count))
        if b.kind == "moving":
            e.set("refmotion", str(b.refmotion if b.refmotion is not None else 0))
        if b.property_name:
            e.set("property", b.property_name)
        if b.kind == "floating" and b.floating is not None:
            _floating_children(e, b.floating)
    if p.properties is not None:
        el.append(_copy(p.properties))
    return el


def _floating_children(e: etree._Element, f: FloatingData) -> None:
    r = repr

    etree.SubElement(e, "massbody", value=r(f.massbody), units_comment="kg")
    etree.SubElement(e, "masspart", value=r(f.masspart), units_comment="kg")
    etree.SubElement(e, "center", x=r(f.center[0]), y=r(f.center[1]), z=r(f.center[2]), units_comment="metres (m)")
    inertia = etree.SubElement(e, "inertia", units_comment="kg*m^2")
    for i, row in enumerate(f.inertia):
        etree.SubElement(inertia, "values", **{f"v{i + 1}{j + 1}": r(row[j]) for j in range(3)})
    for name, v, default in (("translationDOF", f.translation_dof, (1.0, 1.0, 1.0)),
                             ("rotationDOF", f.rotation_dof, (1.0, 1.0, 1.0)),
                             ("linearvelini", f.linearvelini, (0.0, 0.0, 0.0)),
                             ("angularvelini", f.angularvelini, (0.0, 0.0, 0.0))):
        if tuple(v) != default:
            etree.SubElement(e, name, x=r(v[0]), y=r(v[1]), z=r(v[2]))


def _copy(el: etree._Element) -> etree._Element:
    from copy import deepcopy

    return deepcopy(el)


# ------------------------------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class DomainValue:
    """One axis of a ``<simulationdomain>`` limit: ``mode`` is ``default``, ``fixed`` (value = coordinate),
    ``delta`` (value = metres to add outward) or ``percent`` (value = fraction of the default size)."""

    mode: str
    value: float = 0.0

    def text(self, is_max: bool) -> str:
        """GenCase's normalised text (``default``, ``0.5``, ``default - 2``, ``default + 50%``)."""
        if self.mode == "default":
            return "default"
        if self.mode == "fixed":
            return fmt_g(self.value)
        sign = "+" if is_max else "-"
        if self.mode == "delta":
            return f"default {sign} {fmt_g(self.value)}"
        return f"default {sign} {fmt_g(self.value * 100)}%"


_DOMAIN_RE = re.compile(r"default(?:([+-])(.+?)(%)?)?")


def _domain_value(text: str, is_max: bool, axis: str, src: Any, el: etree._Element) -> DomainValue:
    t = re.sub(r"[ \t]", "", text).lower()
    m = _DOMAIN_RE.fullmatch(t)
    if m:
        if m.group(1) is None:
            return DomainValue("default")
        if m.group(1) != ("+" if is_max else "-"):
            raise CaseError(f"{_loc(src, el)}{axis}={text!r}: the domain can only grow; use 'default "
                            f"{'+' if is_max else '-'} value' in <{'posmax' if is_max else 'posmin'}>")
        v = parse_number(m.group(2), f"attribute {axis}", src, el)
        if v < 0:
            raise CaseError(f"{_loc(src, el)}{axis}={text!r}: the increment must not be negative")
        return DomainValue("percent", v / 100.0) if m.group(3) else DomainValue("delta", v)
    if "%" in t:
        raise CaseError(f"{_loc(src, el)}{axis}={text!r}: a percentage needs 'default' (e.g. 'default + 10%')")
    return DomainValue("fixed", parse_number(t, f"attribute {axis}", src, el))


@dataclass
class SimulationDomain:
    """``<simulationdomain>`` limits per axis (case-xml.md 5.2)."""

    posmin: tuple[DomainValue, DomainValue, DomainValue]
    posmax: tuple[DomainValue, DomainValue, DomainValue]
    sourceline: int | None = field(default=None, compare=False)

    @property
    def is_default(self) -> bool:
        """True when every axis is ``default``."""
        return all(v.mode == "default" for v in (*self.posmin, *self.posmax))

    def apply(self, dmin: Sequence[float], dmax: Sequence[float]) -> tuple[list[float], list[float]]:
        """Resize default limits (particle limits with the solver's border already added) per axis.

        size = max - min; min -= size*prcmin; max += size*prcmax; min -= valmin; max += valmax; fixed values
        replace the result. 2-D and periodic-axis exceptions are the caller's (solver's) business.
        """
        lo, hi = [float(x) for x in dmin], [float(x) for x in dmax]
        for a in range(3):
            size = hi[a] - lo[a]
            vmin, vmax = self.posmin[a], self.posmax[a]
            new_lo = lo[a] - (size * vmin.value if vmin.mode == "percent" else 0.0) \
                - (vmin.value if vmin.mode == "delta" else 0.0)
            new_hi = hi[a] + (size * vmax.value if vmax.mode == "percent" else 0.0) \
                + (vmax.value if vmax.mode == "delta" else 0.0)
            lo[a] = vmin.value if vmin.mode == "fixed" else new_lo
            hi[a] = vmax.value if vmax.mode == "fixed" else new_hi
        return lo, hi


def _read_domain(el: etree._Element, src: Any) -> SimulationDomain:
    out = []
    for name, is_max in (("posmin", False), ("posmax", True)):
        c = el.find(name)
        if c is None:
            out.append((DomainValue("default"),) * 3)
            continue
        out.append(tuple(_domain_value(c.get(ax, "default"), is_max, ax, src, c) for ax in "xyz"))
    for c in el:
        if isinstance(c.tag, str) and not c.tag.startswith("_") and c.tag not in ("posmin", "posmax"):
            raise CaseError(f"{_loc(src, c)}unknown element in <simulationdomain>; expected posmin, posmax")
    return SimulationDomain(out[0], out[1], el.sourceline)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Parameter:
    """One active ``<parameter>``: key, raw value text and where it was written."""

    key: str
    value: str
    sourceline: int | None = None
    comment: str | None = None
    units_comment: str | None = None


@dataclass
class Parameters:
    """``<parameters>``: active entries by exact key, typed getters with file:line errors, and the domain."""

    entries: dict[str, Parameter] = field(default_factory=dict)
    domain: SimulationDomain | None = None
    source: str | None = None

    def __contains__(self, key: str) -> bool:
        return key in self.entries

    def has(self, key: str) -> bool:
        """True when an active parameter ``key`` exists (presence matters for the periodic keys)."""
        return key in self.entries

    def keys(self) -> list[str]:
        """Active keys in file order."""
        return list(self.entries)

    def _get(self, key: str, default: Any) -> Parameter | None:
        p = self.entries.get(key)
        if p is None and default is _REQUIRED:
            raise CaseError(f"{where(self.source)}<parameters>: parameter {key!r} is missing (required)")
        return p

    def _err_where(self, p: Parameter) -> str:
        return where(self.source, p.sourceline, "parameter")

    def text(self, key: str, default: Any = _REQUIRED) -> str:
        """Raw value text."""
        p = self._get(key, default)
        return default if p is None else p.value

    get_text = text

    def get_float(self, key: str, default: Any = _REQUIRED) -> float:
        """Real value (DualSPHysics syntax); ``default`` when absent, CaseError when required and absent."""
        p = self._get(key, default)
        if p is None:
            return default
        return self._parse(p, parse_number)

    def get_int(self, key: str, default: Any = _REQUIRED) -> int:
        """Integer literal value."""
        p = self._get(key, default)
        if p is None:
            return default
        return self._parse(p, parse_int)

    def get_bool(self, key: str, default: Any = _REQUIRED) -> bool:
        """Boolean value (``true``/``false``/``1``/``0``)."""
        p = self._get(key, default)
        if p is None:
            return default
        return self._parse(p, parse_bool)

    def get_floats(self, key: str, default: Any = _REQUIRED) -> list[float]:
        """``:``-separated list of reals (e.g. ``DomainFixed``)."""
        p = self._get(key, default)
        if p is None:
            return default
        return [self._parse(Parameter(p.key, t, p.sourceline), parse_number) for t in p.value.split(":")]

    def get_choice(self, key: str, choices: dict[int, Any], default: Any = _REQUIRED) -> Any:
        """Integer parameter mapped through ``choices`` (e.g. ``{1: "verlet", 2: "symplectic"}``)."""
        p = self._get(key, default)
        if p is None:
            return default
        i = self._parse(p, parse_int)
        if i not in choices:
            raise CaseError(f"{self._err_where(p)}parameter {key}={i} is not valid; expected one of "
                            + ", ".join(f"{k} ({v})" for k, v in choices.items()))
        return choices[i]

    def _parse(self, p: Parameter, fn: Any) -> Any:
        try:
            return fn(p.value, f"value of parameter {p.key}")
        except CaseError as e:
            raise CaseError(f"{self._err_where(p)}{e}") from None

    def line(self, key: str) -> int | None:
        """Source line of a parameter (for error messages of callers)."""
        p = self.entries.get(key)
        return None if p is None else p.sourceline


def read_parameters(el: etree._Element, src: Any = None) -> Parameters:
    """Read ``<parameters>``: ``parameter`` (skipping ``active="false"``) and ``simulationdomain`` children."""
    params = Parameters(source=None if src is None else str(src))
    for c in el:
        tag = c.tag
        if not isinstance(tag, str) or tag.startswith("_"):
            continue
        if tag == "simulationdomain":
            if params.domain is not None:
                raise CaseError(f"{_loc(src, c)}<simulationdomain> is repeated")
            params.domain = _read_domain(c, src)
            continue
        if tag != "parameter":
            raise CaseError(f"{_loc(src, c)}unknown element in <parameters>; expected parameter or simulationdomain")
        if c.get("active") is not None and not parse_bool(c.get("active"), "attribute active", src, c):
            continue
        key = _attr(c, "key", src)
        if key in params.entries:
            raise CaseError(f"{_loc(src, c)}parameter {key!r} is repeated (first at line "
                            f"{params.entries[key].sourceline})")
        params.entries[key] = Parameter(key, _attr(c, "value", src), c.sourceline, c.get("comment"),
                                        c.get("units_comment"))
    return params


# ------------------------------------------------------------------------------------------------- whole file


@dataclass
class CaseXml:
    """What the solver reads from a Case.xml, plus the raw tree for the modules that read more."""

    path: Path
    app: str | None
    date: str | None
    constants: Constants
    particles: ParticlesDef
    parameters: Parameters
    special: etree._Element | None = field(default=None, repr=False)
    motion: etree._Element | None = field(default=None, repr=False)
    tree: etree._ElementTree | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        """Case name (file name without ``.xml``)."""
        return self.path.stem


def read_case_xml(path: str | os.PathLike) -> CaseXml:
    """Read a Case.xml (``<case><execution>`` with parameters, particles, constants; optional special, motion).

    Raises:
        ReadError: missing file. CaseError: malformed XML or content, with file:line and element.
    """
    p = Path(path)
    tree = parse_xml(p)
    root = tree.getroot()
    if root.tag != "case":
        raise CaseError(f"{_loc(p, root)}root element must be <case>")
    ex = _child(root, "execution", p)
    c = read_constants(_child(ex, "constants", p), p)
    parts = read_particles(_child(ex, "particles", p), p)
    params = read_parameters(_child(ex, "parameters", p), p)
    return CaseXml(path=p, app=root.get("app"), date=root.get("date"), constants=c, particles=parts,
                   parameters=params, special=ex.find("special"), motion=ex.find("motion"), tree=tree)


# ------------------------------------------------------------------------------------------------- TinyXML output


def _esc(s: str) -> str:
    return (s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
            .replace("'", "&apos;"))


def _write_el(el: etree._Element, depth: int, out: list[str], indent: str) -> None:
    pad = indent * depth
    if isinstance(el, etree._Comment):
        out.append(f"{pad}<!--{el.text or ''}-->")
        return
    if not isinstance(el.tag, str):
        return
    attrs = "".join(f' {k}="{_esc(v)}"' for k, v in el.attrib.items())
    children = [c for c in el if isinstance(c.tag, str) or isinstance(c, etree._Comment)]
    text = (el.text or "").strip()
    if not children and not text:
        out.append(f"{pad}<{el.tag}{attrs} />")
    elif not children:
        out.append(f"{pad}<{el.tag}{attrs}>{_esc(text)}</{el.tag}>")
    else:
        out.append(f"{pad}<{el.tag}{attrs}>" + (_esc(text) if text else ""))
        for c in children:
            _write_el(c, depth + 1, out, indent)
        out.append(f"{pad}</{el.tag}>")


def tinyxml_string(root: etree._Element, indent: str = "    ") -> str:
    """Serialise as TinyXML (GenCase) does: ``<?xml version="1.0" encoding="UTF-8" ?>``, 4-space indentation,
    empty elements as ``<x />``, attribute order kept, surrounding whitespace of text dropped, ``\\n`` line
    ends and a final newline. Mixed content (text between child elements) is not preserved."""
    out = ['<?xml version="1.0" encoding="UTF-8" ?>']
    _write_el(root, 0, out, indent)
    return "\n".join(out) + "\n"
