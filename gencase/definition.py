"""Read a ``<Case>_Def.xml`` into a :class:`CaseDefinition`: everything except the drawing itself.

The reader follows GenCase's rules (case-xml.md 1-5): elements and attributes whose names start with ``_`` are
ignored; every other element must be known. Features GenCase has but this toolchain does not implement yet
(``<vres>``, ``<patterns>``, ``<properties>``, ``<floatings>``, most ``<initials>``, ...) are rejected by name with
"not supported yet", never skipped. Every error names ``file:line <element>``.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from lxml import etree

from formats.casexml import parse_xml
from formats.errors import CaseError, ReadError, where

from .constants import AutoValue, ConstantsDef, particle_masses, smoothing_length
from .expressions import Evaluator, format_value
from .particles import MkConfig

__all__ = [
    "CaseDefinition",
    "FloatingDef",
    "InitialOp",
    "load_definition",
    "parse_def_xml",
    "parse_ranges",
]

#: GenCase's own name for features the toolchain does not have yet -> short reason shown to the user
_UNSUPPORTED_CASEDEF = {
    "patterns": "lattice patterns (<patterns>)",
    "vres": "variable resolution (<vres>)",
    "properties": "particle properties (<properties>)",
}
_CASEDEF_CHILDREN = ("constantsdef", "mkconfig", "geometry", "initials", "floatings", "motion", "normals",
                     *_UNSUPPORTED_CASEDEF)
_FLOATING_CHILDREN = ("massbody", "masspart", "center", "inertia", "inertiafull", "translationDOF", "rotationDOF",
                      "translation", "rotation", "linearvelini", "angularvelini", "velini", "omegaini")
_FLOATING_UNSUPPORTED = ("linearvel", "angularvel", "linearforce", "angularforce")
_CONSTANTSDEF_CHILDREN = (
    "lattice", "gravity", "rhop0", "rhopgradient", "hswl", "gamma", "speedsystem", "coefsound", "speedsound",
    "coefh", "coefficient", "hdp", "cflnumber", "eps", "h", "b", "massbound", "massfluid",
)
_INITIALS_SUPPORTED = ("velocity", "densityuniform", "move")
_INITIALS_UNSUPPORTED = (
    "velwave", "velmesh", "densitygradient", "densitydepth", "densitymesh", "moverandom", "rotateaxis",
)
#: parameters whose comment GenCase prefixes with **DEPRECATED** in the written Case.xml
DEPRECATED_PARAMETERS = (
    "PartsOutMax", "IncZ", "DomainFixed", "DomainFixedXmin", "DomainFixedXmax", "DomainFixedYmin",
    "DomainFixedYmax", "DomainFixedZmin", "DomainFixedZmax",
)


@dataclass(frozen=True)
class InitialOp:
    """One supported ``<initials>`` entry, applied to the particles after drawing.

    Attributes:
        kind: ``velocity``, ``densityuniform`` or ``move``.
        fluid: True when it selects by mkfluid, False by mkbound.
        mks: selected mkfluid/mkbound numbers.
        value: (3,) velocity [m/s] or displacement [m], or (1,) density [kg/m^3].
        posmin, posmax: (3,) ``<onlypos>`` limits (-inf/+inf where not given).
        line: source line for messages.
        profile: for ``<velocity2>``/``<velocity3>``: the (z, speed) points of the linear/parabolic profile; then
            ``value`` is the unit direction and the speed at height z is the polynomial through the points.
    """

    kind: str
    fluid: bool
    mks: tuple[int, ...]
    value: np.ndarray
    posmin: np.ndarray
    posmax: np.ndarray
    line: int | None = None
    profile: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class FloatingDef:
    """One ``<floating>`` entry (applies to each of its mkbound numbers); None means "GenCase computes it".

    Attributes:
        mkbounds: the bodies' mkbound numbers.
        rhopbody: body density [kg/m^3] (massbody = rhopbody * count * dp^D when massbody is not given).
        massbody, masspart: body and particle mass [kg].
        center: (3,) centre of mass [m]; inertia: (3,3) tensor about it [kg m^2].
        translation_dof, rotation_dof: (3,) 1 free / 0 blocked; linearvelini, angularvelini: (3,) initial velocities.
        line: source line.
    """

    mkbounds: tuple[int, ...]
    rhopbody: float | None = None
    massbody: float | None = None
    masspart: float | None = None
    center: tuple[float, float, float] | None = None
    inertia: tuple[tuple[float, float, float], ...] | None = None
    translation_dof: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation_dof: tuple[float, float, float] = (1.0, 1.0, 1.0)
    linearvelini: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angularvelini: tuple[float, float, float] = (0.0, 0.0, 0.0)
    line: int | None = None


@dataclass
class CaseDefinition:
    """Everything a _Def.xml says except the drawing commands' effect.

    Attributes:
        path: the _Def.xml.
        case_name: output case name (GenCase's ``CaseName`` variable).
        tree: the parsed document (kept for writing Case.xml; never modified).
        evaluator: variables after ``<predefinition>`` and the built-in ones; the Drawer keeps using it.
        constantsdef: the ``<constantsdef>`` entries.
        mkconfig: mk numbering.
        dp, pointref, pointmin, pointmax: ``<definition>`` (dp after any ``-dp:`` override).
        data2d, data2dposy: 2-D case (pointmin.y == pointmax.y) and its plane.
        commands: the ``<commands>`` element; lists: ``<list name>`` elements by name; mainlist: ``<mainlist>``.
        initials: supported ``<initials>`` operations in file order.
        motion: the ``<casedef><motion>`` element or None; moving_mkbounds: mkbound of every ``<objreal ref>``.
        floatings: ``<floatings>`` entries by mkbound.
        normals: the ``<normals>`` element when active, else None.
        special, parameters: the ``<execution>`` children (or None).
        lattice_bound, lattice_fluid: lattice kinds from ``<constantsdef><lattice>``.
    """

    path: Path
    case_name: str
    tree: etree._ElementTree
    evaluator: Evaluator
    constantsdef: ConstantsDef
    mkconfig: MkConfig
    dp: float
    pointref: np.ndarray | None
    pointmin: np.ndarray
    pointmax: np.ndarray
    data2d: bool
    data2dposy: float
    commands: etree._Element
    lists: dict[str, etree._Element]
    mainlist: etree._Element
    initials: list[InitialOp] = field(default_factory=list)
    motion: etree._Element | None = None
    moving_mkbounds: tuple[int, ...] = ()
    floatings: dict[int, FloatingDef] = field(default_factory=dict)
    normals: etree._Element | None = None
    special: etree._Element | None = None
    parameters: etree._Element | None = None

    @property
    def root(self) -> etree._Element:
        """The ``<case>`` element."""
        return self.tree.getroot()


# ------------------------------------------------------------------------------------------------ XML parsing
def parse_def_xml(path: Path) -> etree._ElementTree:
    """Parse the _Def.xml with the toolchain's hardened parser (no entities, DTD or network; source lines kept)."""
    try:
        return parse_xml(path)
    except ReadError as exc:
        raise CaseError(f"{path}: cannot read the case definition: {exc}") from None


_SCHEMA: etree.XMLSchema | None = None


def _schema() -> etree.XMLSchema:
    """The casedef XSD (xml_schemas/casedef.xsd, package data), parsed once."""
    global _SCHEMA
    if _SCHEMA is None:
        data = resources.files("xml_schemas").joinpath("casedef.xsd").read_bytes()
        _SCHEMA = etree.XMLSchema(etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True)))
    return _SCHEMA


def validate_schema(tree: etree._ElementTree, path: Path) -> None:
    """Check the document against xml_schemas/casedef.xsd, with ``_disabled`` elements and attributes removed.

    Raises:
        CaseError: the first violation, as ``file:line: message``.
    """
    doc = copy.deepcopy(tree.getroot())
    for el in list(doc.iter()):
        if not isinstance(el.tag, str):
            continue
        if el.tag.startswith("_"):
            parent = el.getparent()
            if parent is not None:
                parent.remove(el)
            continue
        for name in [a for a in el.attrib if a.startswith("_")]:
            del el.attrib[name]
    schema = _schema()
    if not schema.validate(doc):
        err = schema.error_log[0]
        msg = re.sub(r"^Element '([^']+)'(?:, attribute '([^']+)')?: ",
                     lambda m: f"<{m.group(1)}>{' attribute ' + repr(m.group(2)) if m.group(2) else ''}: ", err.message)
        raise CaseError(f"{where(path, err.line or None)}does not match the case schema: {msg}")


def _children(elem: etree._Element) -> Iterator[etree._Element]:
    """Child elements that count: no comments or processing instructions, no ``_disabled`` names."""
    for c in elem:
        if isinstance(c.tag, str) and not c.tag.startswith("_"):
            yield c


def _check_names(ev: Evaluator, elem: etree._Element, allowed: Iterable[str],
                 unsupported: Mapping[str, str] | None = None, once: bool = True) -> dict[str, etree._Element]:
    """Map child name -> element; unknown names list the valid ones, unsupported ones say so, repeats are errors."""
    allowed = tuple(allowed)
    unsupported = unsupported or {}
    found: dict[str, etree._Element] = {}
    for c in _children(elem):
        name = c.tag
        if name in unsupported:
            raise ev.error(c, f"{unsupported[name]} is not supported yet")
        if name not in allowed:
            raise ev.error(c, f"unknown element <{name}> in <{elem.tag}>; expected one of: {', '.join(allowed)}")
        if once and name in found:
            raise ev.error(c, f"<{name}> given twice in <{elem.tag}> (first at line {found[name].sourceline})")
        found[name] = c
    return found


def parse_ranges(ev: Evaluator, elem: etree._Element, attr: str) -> tuple[int, ...]:
    """An mk list attribute such as ``0,2-3`` as sorted unique integers."""
    text = ev.text(elem, attr).strip()
    out: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo or lo < 0:
                    raise ValueError
                out.update(range(lo, hi + 1))
            else:
                out.add(int(part))
                if int(part) < 0:
                    raise ValueError
        except ValueError:
            raise ev.error(elem, f"attribute {attr!r}: {text!r} is not a list of integers or ranges "
                                 "(e.g. 0,2-4)") from None
    return tuple(sorted(out))


# ------------------------------------------------------------------------------------------------ sections
def _auto(ev: Evaluator, elem: etree._Element | None) -> AutoValue:
    if elem is None:
        return AutoValue()
    return AutoValue(ev.num(elem, "value"), ev.bool_(elem, "auto"))


def _read_constantsdef(ev: Evaluator, elem: etree._Element | None, casedef: etree._Element) -> ConstantsDef:
    if elem is None:
        raise ev.error(casedef, "missing <constantsdef> (gravity, rhop0, hswl, gamma, coefsound, coefh, cflnumber)")
    c = _check_names(ev, elem, _CONSTANTSDEF_CHILDREN)

    def need(name: str) -> etree._Element:
        if name not in c:
            raise ev.error(elem, f"missing required <{name}> in <constantsdef>")
        return c[name]

    if "coefh" in c and "coefficient" in c:
        raise ev.error(c["coefficient"], "<coefficient> is the old name of <coefh>; give only one of them")
    coefh_el = c.get("coefh", c.get("coefficient"))
    if coefh_el is not None and "hdp" in c:
        raise ev.error(c["hdp"], "<coefh> and <hdp> both define h; give only one of them")
    lattice = c.get("lattice")
    lat_b = ev.int_(lattice, "bound", 1) if lattice is not None else 1
    lat_f = ev.int_(lattice, "fluid", 1) if lattice is not None else 1
    lat_b, lat_f = (1 if v == 1 else 2 for v in (lat_b, lat_f))
    if lattice is not None and (lat_b != 1 or lat_f != 1):
        raise ev.error(lattice, "body-centred lattice (<lattice bound/fluid=\"2\">) is not supported yet; use 1")
    rg = ev.int_(c["rhopgradient"], "value") if "rhopgradient" in c else 2
    if rg not in (1, 2, 3):
        raise ev.error(c["rhopgradient"], f"value {rg} is invalid; expected 1 (rhop0), 2 (water column) or 3 "
                                          "(maximum water height)")
    cfl = ev.num(need("cflnumber"), "value")
    if not (0 < cfl <= 1):
        raise ev.error(c["cflnumber"], f"value {cfl:g} is invalid; the CFL number must be > 0 and <= 1")
    gamma = ev.num(need("gamma"), "value")
    rhop0 = ev.num(need("rhop0"), "value")
    if not gamma > 0 or not rhop0 > 0:
        raise ev.error(elem, f"gamma ({gamma:g}) and rhop0 ({rhop0:g}) must be positive")
    need("hswl")
    return ConstantsDef(
        gravity=tuple(float(v) for v in ev.vec3(need("gravity"))),
        rhop0=rhop0,
        gamma=gamma,
        coefsound=ev.num(need("coefsound"), "value"),
        cflnumber=cfl,
        hswl=_auto(ev, c["hswl"]),
        rhopgradient=rg,
        speedsystem=_auto(ev, c.get("speedsystem")),
        speedsound=_auto(ev, c.get("speedsound")),
        coefh=ev.num(coefh_el, "value") if coefh_el is not None else None,
        hdp=ev.num(c["hdp"], "value") if "hdp" in c else None,
        eps=ev.num(c["eps"], "value") if "eps" in c else None,
        h=_auto(ev, c.get("h")),
        b=_auto(ev, c.get("b")),
        massbound=_auto(ev, c.get("massbound")),
        massfluid=_auto(ev, c.get("massfluid")),
        lattice_bound=lat_b,
        lattice_fluid=lat_f,
    )


def _read_mkconfig(ev: Evaluator, elem: etree._Element | None) -> MkConfig:
    if elem is None:
        return MkConfig()
    for c in _children(elem):
        if c.tag in ("mkorientbound", "mkorientfluid"):
            raise ev.error(c, f"<{c.tag}> (particle orientation per mk) is not supported yet")
        raise ev.error(c, f"unknown element <{c.tag}> in <mkconfig>; expected mkorientbound, mkorientfluid")
    cfg = MkConfig(ev.int_(elem, "boundcount"), ev.int_(elem, "fluidcount"))
    if cfg.boundcount < 0 or cfg.fluidcount < 0 or cfg.boundcount + cfg.fluidcount + 1 > 65535:
        raise ev.error(elem, f"boundcount ({cfg.boundcount}) and fluidcount ({cfg.fluidcount}) must be >= 0 and "
                             "fit 16-bit mk values")
    return cfg


def _read_initials(ev: Evaluator, elem: etree._Element | None, cfg: MkConfig) -> list[InitialOp]:
    ops: list[InitialOp] = []
    if elem is None:
        return ops
    for c in _children(elem):
        if c.tag in _INITIALS_UNSUPPORTED:
            raise ev.error(c, f"<initials><{c.tag}> is not supported yet; supported: {', '.join(_INITIALS_SUPPORTED)}")
        if c.tag not in _INITIALS_SUPPORTED:
            raise ev.error(c, f"unknown element <{c.tag}> in <initials>; expected one of: "
                              f"{', '.join(_INITIALS_SUPPORTED + _INITIALS_UNSUPPORTED)}")
        if not ev.bool_(c, "active", True):
            continue
        has_f, has_b = c.get("mkfluid") is not None, c.get("mkbound") is not None
        if has_f == has_b:
            raise ev.error(c, "give exactly one of the attributes mkfluid or mkbound")
        if c.tag != "move" and has_b:
            raise ev.error(c, f"<{c.tag}> applies to fluid particles: use mkfluid, not mkbound")
        mks = parse_ranges(ev, c, "mkfluid" if has_f else "mkbound")
        posmin = np.full(3, -np.inf)
        posmax = np.full(3, np.inf)
        value: np.ndarray | None = None
        for sub in _children(c):
            if sub.tag == "onlypos":
                for lim in _children(sub):
                    if lim.tag not in ("posmin", "posmax"):
                        raise ev.error(lim, "unknown element in <onlypos>; expected posmin, posmax")
                    target = posmin if lim.tag == "posmin" else posmax
                    target[:] = ev.vec3(lim, default=target)
            elif c.tag == "velocity" and sub.tag in ("direction", "velocity", "velocity2", "velocity3"):
                continue
            else:
                raise ev.error(sub, f"unknown element <{sub.tag}> in <{c.tag}>")
        profile: tuple[tuple[float, float], ...] = ()
        if c.tag == "velocity":
            d = c.find("direction")
            kinds = [k for k in ("velocity", "velocity2", "velocity3") if c.find(k) is not None]
            if len(kinds) > 1:
                raise ev.error(c, f"give one velocity profile, found {', '.join('<' + k + '>' for k in kinds)}")
            if (d is None) != (not kinds):
                raise ev.error(c, "a velocity profile needs both <direction> and one of <velocity>, <velocity2>, "
                                  "<velocity3>")
            if d is not None:
                direction = ev.vec3(d, default=0.0)
                norm = float(np.linalg.norm(direction))
                if norm == 0:
                    raise ev.error(d, "direction must not be zero")
                v = c.find(kinds[0])
                if kinds[0] == "velocity":
                    value = direction / norm * ev.num(v, "v")
                else:  # linear (2 points) or parabolic (3 points) speed profile along z
                    npts = 2 if kinds[0] == "velocity2" else 3
                    names = [("v", "z"), ("v2", "z2"), ("v3", "z3")][:npts]
                    profile = tuple((ev.num(v, zn), ev.num(v, vn)) for vn, zn in names)
                    if len({z for z, _ in profile}) != npts:
                        raise ev.error(v, "the profile heights z, z2[, z3] must differ")
                    value = direction / norm
            else:
                value = ev.vec3(c, default=0.0)
        elif c.tag == "densityuniform":
            value = np.array([ev.num(c, "rhop")])
        else:  # move
            value = ev.vec3(c, default=0.0)
        ops.append(InitialOp(c.tag, has_f, mks, value, posmin, posmax, c.sourceline, profile))
    return ops


def _read_floatings(ev: Evaluator, elem: etree._Element | None) -> dict[int, FloatingDef]:
    out: dict[int, FloatingDef] = {}
    if elem is None:
        return out
    for f in _children(elem):
        if f.tag != "floating":
            raise ev.error(f, f"unknown element <{f.tag}> in <floatings>; expected floating")
        if f.get("property") is not None:
            raise ev.error(f, "floating property links (attribute 'property') are not supported yet")
        mks = parse_ranges(ev, f, "mkbound")
        kw: dict = {"mkbounds": mks, "line": f.sourceline}
        if f.get("rhopbody") is not None:
            kw["rhopbody"] = ev.num(f, "rhopbody")
        c = {}
        for sub in _children(f):
            if sub.tag in _FLOATING_UNSUPPORTED:
                raise ev.error(sub, f"<{sub.tag}> (imposed floating velocity/force time series) is not supported yet")
            if sub.tag not in _FLOATING_CHILDREN:
                raise ev.error(sub, f"unknown element <{sub.tag}> in <floating>; expected one of: "
                                    f"{', '.join(_FLOATING_CHILDREN + _FLOATING_UNSUPPORTED)}")
            c[{"translation": "translationDOF", "rotation": "rotationDOF", "velini": "linearvelini",
               "omegaini": "angularvelini"}.get(sub.tag, sub.tag)] = sub
        if "massbody" in c:
            kw["massbody"] = ev.num(c["massbody"], "value")
        if "masspart" in c and c["masspart"].get("value", "").strip() != "distributed_bodymass":
            kw["masspart"] = ev.num(c["masspart"], "value")
        if "center" in c:
            kw["center"] = tuple(float(v) for v in ev.vec3(c["center"]))
        if "inertia" in c and "inertiafull" in c:
            raise ev.error(c["inertiafull"], "give <inertia> or <inertiafull>, not both")
        if "inertia" in c:
            kw["inertia"] = tuple(tuple(float(v) for v in row) for row in np.diag(ev.vec3(c["inertia"])))
        if "inertiafull" in c:
            rows = [r for r in _children(c["inertiafull"]) if r.tag == "values"]
            if len(rows) != 3:
                raise ev.error(c["inertiafull"], f"expected 3 <values> rows, found {len(rows)}")
            kw["inertia"] = tuple(tuple(ev.num(r, f"v{i + 1}{j + 1}") for j in range(3)) for i, r in enumerate(rows))
        for key, attr in (("translationDOF", "translation_dof"), ("rotationDOF", "rotation_dof")):
            if key in c:
                kw[attr] = tuple(float(v) for v in ev.vec3(c[key], default=1.0))
        for key in ("linearvelini", "angularvelini"):
            if key in c:
                kw[key] = tuple(float(v) for v in ev.vec3(c[key], default=0.0))
        if kw.get("rhopbody") is None and kw.get("massbody") is None:
            raise ev.error(f, "a floating body needs rhopbody or <massbody value>")
        fd = FloatingDef(**kw)
        for mk in mks:
            if mk in out:
                raise ev.error(f, f"mkbound {mk} is defined as floating twice (first at line {out[mk].line})")
            out[mk] = fd
    return out


def _read_motion(ev: Evaluator, elem: etree._Element | None) -> tuple[int, ...]:
    if elem is None:
        return ()
    refs: list[int] = []
    for obj in elem.iter("objreal"):
        if any(isinstance(a.tag, str) and a.tag.startswith("_") for a in obj.iterancestors()):
            continue
        r = ev.int_(obj, "ref")
        if r in refs:
            raise ev.error(obj, f"<objreal ref=\"{r}\"> appears twice in <motion>")
        refs.append(r)
    return tuple(sorted(refs))


# ------------------------------------------------------------------------------------------------ entry point
def load_definition(
    path: str | Path,
    case_name: str | None = None,
    dp: float | None = None,
    evars: Mapping[str, float | str] | None = None,
) -> CaseDefinition:
    """Read a _Def.xml (``.xml`` optional in ``path``).

    Args:
        path: the case definition.
        case_name: the output case name (``CaseName`` variable); default: the input name without ``_Def``.
        dp: ``-dp:`` override of ``<definition dp>``.
        evars: ``-evars:`` variable overrides.

    Raises:
        CaseError: malformed XML, a missing or unknown element, a bad value or an unsupported feature.
    """
    p = Path(path)
    if p.suffix.lower() != ".xml" and not p.is_file():
        p = p.with_name(p.name + ".xml")
    tree = parse_def_xml(p)
    root = tree.getroot()
    ev = Evaluator(p, overrides=evars)
    if root.tag != "case":
        raise ev.error(root, "the root element must be <case>")
    top = _check_names(ev, root, ("casedef", "execution"))
    casedef = top.get("casedef")
    if casedef is None:
        raise ev.error(root, "missing <casedef>")
    sections = _check_names(ev, casedef, _CASEDEF_CHILDREN, _UNSUPPORTED_CASEDEF)
    cdef = _read_constantsdef(ev, sections.get("constantsdef"), casedef)
    mkconfig = _read_mkconfig(ev, sections.get("mkconfig"))

    name = case_name if case_name else (p.stem[:-4] if p.stem.lower().endswith("_def") else p.stem)
    g = cdef.gravity
    for axis, v in zip("xyz", g, strict=True):
        ev.set_builtin(f"Gravity_{axis}", v)
    ev.set_builtin("Rhop0", cdef.rhop0)
    ev.define("VResId", 0.0)

    geometry = sections.get("geometry")
    if geometry is None:
        raise ev.error(casedef, "missing <geometry> (with <definition> and <commands>)")
    geo = _check_names(ev, geometry, ("predefinition", "definition", "commands"))
    if "predefinition" in geo:
        for c in _children(geo["predefinition"]):
            if not ev.run_var_command(c):
                raise ev.error(c, f"<{c.tag}> is not allowed in <predefinition>; expected variable commands "
                                  "(newvar, newvarcte, setvar, newvarstr, ...)")
    defin = geo.get("definition")
    if defin is None:
        raise ev.error(geometry, "missing <definition dp=...> with <pointmin> and <pointmax>")
    dparts = _check_names(ev, defin, ("pointref", "pointmin", "pointmax"))
    dp_value = float(dp) if dp is not None else ev.num(defin, "dp")
    if not (dp_value > 0):
        raise ev.error(defin, f"dp must be positive, got {format_value(dp_value)}")
    for need in ("pointmin", "pointmax"):
        if need not in dparts:
            raise ev.error(defin, f"missing <{need} x= y= z=> in <definition>")
    pmin = ev.vec3(dparts["pointmin"])
    pmax = ev.vec3(dparts["pointmax"])
    if np.any(pmax < pmin):
        axes = ", ".join(a for a, lo, hi in zip("xyz", pmin, pmax, strict=True) if hi < lo)
        raise ev.error(dparts["pointmax"], f"pointmax is below pointmin on {axes}")
    pref = ev.vec3(dparts["pointref"]) if "pointref" in dparts else None
    data2d = bool(pmin[1] == pmax[1])
    data2dposy = float(pmin[1]) if data2d else 0.0

    ev.set_builtin("Dp", dp_value)
    for label, vec in (("PosMin", pmin), ("PosMax", pmax)):
        for axis, v in zip("xyz", vec, strict=True):
            ev.set_builtin(f"{label}_{axis}", float(v))
    ev.set_builtin("CaseName", name)
    ev.set_builtin("Data2D", 1.0 if data2d else 0.0)
    ev.set_builtin("Data2DPosy", data2dposy)
    # h and the masses do not depend on the particles, so GenCase offers them to the drawing commands
    ev.set_builtin("H", smoothing_length(cdef, dp_value, data2d)[1])
    massbound, massfluid = particle_masses(cdef, dp_value, data2d)
    ev.set_builtin("MassBound", massbound)
    ev.set_builtin("MassFluid", massfluid)

    commands = geo.get("commands")
    if commands is None:
        raise ev.error(geometry, "missing <commands> with a <mainlist>")
    lists: dict[str, etree._Element] = {}
    mainlist = None
    for c in _children(commands):
        if c.tag == "list":
            lname = ev.text(c, "name")
            if lname in lists:
                raise ev.error(c, f"<list name=\"{lname}\"> defined twice (first at line {lists[lname].sourceline})")
            lists[lname] = c
        elif c.tag == "mainlist":
            if mainlist is not None:
                raise ev.error(c, f"<mainlist> given twice (first at line {mainlist.sourceline})")
            mainlist = c
        else:
            raise ev.error(c, f"unknown element <{c.tag}> in <commands>; expected list, mainlist")
    if mainlist is None:
        raise ev.error(commands, "missing <mainlist>")

    initials = _read_initials(ev, sections.get("initials"), mkconfig)
    motion = sections.get("motion")
    moving = _read_motion(ev, motion)
    floatings = _read_floatings(ev, sections.get("floatings"))
    both = sorted(set(moving) & set(floatings))
    if both:
        raise ev.error(sections["floatings"], f"mkbound {both} is both floating and moving (<motion>)")
    normals = sections.get("normals")
    if normals is not None and not ev.bool_(normals, "active", True):
        normals = None

    special = parameters = None
    execution = top.get("execution")
    if execution is not None:
        ex = _check_names(ev, execution, ("special", "parameters"),
                          {"vres": "variable resolution (<execution><vres>)",
                           "particles": "<particles> belongs to a Case.xml written by GenCase; give the _Def.xml",
                           "constants": "<constants> belongs to a Case.xml written by GenCase; give the _Def.xml"})
        special = ex.get("special")
        parameters = ex.get("parameters")
        if parameters is not None:
            _check_parameters(ev, parameters)
    validate_schema(tree, p)
    return CaseDefinition(
        path=p, case_name=name, tree=tree, evaluator=ev, constantsdef=cdef, mkconfig=mkconfig, dp=dp_value,
        pointref=pref, pointmin=pmin, pointmax=pmax, data2d=data2d, data2dposy=data2dposy, commands=commands,
        lists=lists, mainlist=mainlist, initials=initials, motion=motion, moving_mkbounds=moving, floatings=floatings,
        normals=normals,
        special=special, parameters=parameters,
    )


def _check_parameters(ev: Evaluator, params: etree._Element) -> None:
    seen: dict[str, int | None] = {}
    for c in _children(params):
        if c.tag == "simulationdomain":
            for lim in _children(c):
                if lim.tag not in ("posmin", "posmax"):
                    raise ev.error(lim, "unknown element in <simulationdomain>; expected posmin, posmax")
            continue
        if c.tag != "parameter":
            raise ev.error(c, f"unknown element <{c.tag}> in <parameters>; expected parameter, simulationdomain")
        key = ev.text(c, "key")
        if c.get("value") is None:
            raise ev.error(c, f"parameter {key!r}: missing required attribute 'value'")
        if not ev.bool_(c, "active", True):
            continue
        if key in seen:
            raise ev.error(c, f"parameter {key!r} given twice (first at line {seen[key]})")
        seen[key] = c.sourceline


def evaluated_copy(ev: Evaluator, elem: etree._Element) -> etree._Element:
    """Deep copy of an element with every ``#expr`` attribute replaced by its value (GenCase 5.4 does this in
    ``<execution><special>``). Disabled (``_``) elements and attributes and comments are copied unchanged."""
    out = copy.deepcopy(elem)
    stack: list[tuple[etree._Element, etree._Element]] = [(out, elem)]
    while stack:
        node, src = stack.pop()
        if not isinstance(node.tag, str) or node.tag.startswith("_"):
            continue
        for name, raw in list(node.attrib.items()):
            if name.startswith("_") or not raw.strip().startswith("#"):
                continue
            value = ev.evaluate(raw.strip()[1:], src, name)
            node.set(name, value if isinstance(value, str) else _number_text(value))
        stack.extend(zip(list(node), list(src), strict=True))
    return out


def _number_text(v: float) -> str:
    """Shortest text that reads back as the same double (integral values without decimals)."""
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


def describe_variables(ev: Evaluator) -> str:
    """GenCase's log line ``List of available variables: Gravity_x=[0]  ...`` (texts in quotes)."""
    parts = []
    for name, value in ev.variables.items():
        parts.append(f'{name}=["{value}"]' if isinstance(value, str) else f"{name}=[{value:g}]")
    return "List of available variables: " + "  ".join(parts)
