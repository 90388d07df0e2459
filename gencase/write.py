"""Write GenCase's outputs: ``<out>.xml`` (Case.xml), ``<out>.bi4``, the ``-save`` VTK files and the ``<out>.out`` log.

Everything goes through one :class:`formats.atomic.OutputDir` transaction: a failure removes exactly what this run
created and never touches a file the user had, unless overwriting was asked for.

Case.xml is the input document re-serialised as GenCase's TinyXML does (4-space indentation, ``<x />`` for empty
elements, whitespace-only text dropped) with the additions of bi4-format.md C.1 in its order: ``<particles>`` (with
``<_summary>``), ``<constants>``, ``<uservars>``, ``<motion>`` and ``<vtkout>``; ``<special>`` gets its ``#expr``
attributes evaluated and deprecated parameters get the ``**DEPRECATED**`` comment prefix.
"""

from __future__ import annotations

import copy
import datetime as _dt
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lxml import etree

from formats import partdata, vtk
from formats.atomic import OutputDir, atomic_write
from formats.casexml import (
    FloatingData,
    MkBlock,
    ParticlesDef,
    constants_element,
    fmt_g,
    fmt_range_list,
    particles_element,
    tinyxml_string,
)
from formats.errors import CaseError, WriteError

from .constants import CaseConstants
from .definition import DEPRECATED_PARAMETERS, CaseDefinition, evaluated_copy
from .particles import FIXED, FLOATING, FLUID, MOVING, ParticleSet, blocks_by_type

__all__ = [
    "APP_NAME",
    "SAVE_CHOICES",
    "ShapeFile",
    "build_case_xml",
    "case_info",
    "case_part",
    "particle_summary",
    "particles_def",
    "shape_files",
    "write_outputs",
]

#: producer name written to Case.xml ``app`` and Case.bi4 ``AppName``
APP_NAME = "GenCase-warpsph v0.1.0 (GenCase v5.4 compatible)"
#: the -save formats: bi (Case.bi4, always written) and the VTK files
SAVE_CHOICES = ("bi", "vtkcells", "vtkfreept", "vtkall", "vtkbound", "vtkfluid")


@dataclass
class ShapeFile:
    """A ``<shapeout>`` file produced by the Drawer.

    Attributes:
        name: file name without folder, e.g. ``CaseDambreak_Box_Dp.vtk``.
        vertices: (V,3) float64; faces: list of vertex-index sequences (quads, triangles).
        mkbound: mkbound numbers drawn in it (for ``<vtkout>``); mkfluid likewise.
        writer: optional callable(path) that writes the file itself (then vertices/faces are unused).
    """

    name: str
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    faces: Sequence[Sequence[int]] = ()
    mkbound: tuple[int, ...] = ()
    mkfluid: tuple[int, ...] = ()
    writer: Callable[[Path], None] | None = None


def shape_files(case_name: str, shapeouts: Sequence[object], log: list[str] | None = None) -> list[ShapeFile]:
    """Turn the Drawer's ``<shapeout>`` records into ``<Case>_<file>_Dp|Actual.vtk`` files (one per geometry kind).

    Args:
        case_name: output case name (the file prefix).
        shapeouts: gencase.commands.shapes.ShapeOut records (file, format, shapes with vertices/faces/kind/mk).
        log: receives GenCase-style ``FileShapes> Box_Dp.vtk  shapes:5  points:8`` lines.
    """
    files: list[ShapeFile] = []
    for so in shapeouts:
        fmt = getattr(so, "format", "vtk")
        if fmt != "vtk":
            raise CaseError(f"line {getattr(so, 'line', '?')} <shapeout>: format {fmt!r} is not supported yet; use vtk")
        for geometry, suffix in (("dp", "Dp"), ("actual", "Actual")):
            shapes = [s for s in so.shapes if s.geometry == geometry]
            if not shapes:
                continue
            verts: list[np.ndarray] = []
            faces: list[tuple[int, ...]] = []
            base = 0
            for sh in shapes:
                v = np.asarray(sh.vertices, dtype=np.float64).reshape(-1, 3)
                verts.append(v)
                faces.extend(tuple(int(i) + base for i in f) for f in sh.faces)
                base += len(v)
            mkbound = tuple(sorted({s.mk for s in shapes if s.kind == "bound"}))
            mkfluid = tuple(sorted({s.mk for s in shapes if s.kind == "fluid"}))
            name = f"{case_name}_{so.file}_{suffix}.vtk"
            files.append(ShapeFile(name, np.vstack(verts) if verts else np.zeros((0, 3)), faces, mkbound, mkfluid))
            if log is not None:  # GenCase counts faces as shapes and the corners the faces use as points
                nfaces = sum(len(sh.faces) for sh in shapes)
                npoints = sum(len({int(i) for f in sh.faces for i in f}) for sh in shapes)
                log.append(f"FileShapes> {so.file}_{suffix}.vtk  shapes:{nfaces}  points:{npoints}")
    return files


# ------------------------------------------------------------------------------------------------ XML helpers
def _sub(parent: etree._Element, tag: str, **attrs: str) -> etree._Element:
    e = etree.SubElement(parent, tag)
    for k, v in attrs.items():
        e.set(k, v)
    return e


def _number_text(v: float) -> str:
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


def build_case_xml(defn: CaseDefinition, pset: ParticleSet, ctes: CaseConstants,
                   shapes: Sequence[ShapeFile] = (), date: str | None = None) -> etree._Element:
    """The Case.xml document (a new tree; the definition's tree is not modified)."""
    ev = defn.evaluator
    root = copy.deepcopy(defn.root)
    for k in ("app", "date"):
        root.attrib.pop(k, None)
    root.set("app", APP_NAME)
    root.set("date", date or _dt.datetime.now().strftime("%d-%m-%Y %H:%M:%S"))
    execution = root.find("execution")
    if execution is None:
        execution = _sub(root, "execution")
    special = execution.find("special")
    if special is not None and defn.special is not None:
        execution.replace(special, evaluated_copy(ev, defn.special))
    params = execution.find("parameters")
    if params is not None:
        for p in params.iter("parameter"):
            if p.get("key") in DEPRECATED_PARAMETERS:
                c = p.get("comment", "")
                if not c.startswith("**DEPRECATED**"):
                    p.set("comment", f"**DEPRECATED** {c}".rstrip())
    particles = particles_element(particles_def(pset), *pset.pos_bounds())
    for fl in particles.findall("floating"):
        _floating_children(fl, pset.floatings[int(fl.get("mkbound"))])
    execution.append(particles)
    execution.append(constants_element(ctes.to_casexml()))
    uv = _sub(execution, "uservars")
    for name, value in ev.exported().items():
        if isinstance(value, str):
            _sub(uv, "varstr", name=name, value=value)
        else:
            _sub(uv, "varnum", name=name, value=_number_text(value))
    _motion_xml(execution, defn, pset)
    mkb, mkf = str(pset.mkconfig.mkboundfirst), str(pset.mkconfig.mkfluidfirst)
    vtkout = _sub(execution, "vtkout", mkboundfirst=mkb, mkfluidfirst=mkf)
    for s in shapes:
        attrs = {"name": s.name}
        mks = [m + pset.mkconfig.mkboundfirst for m in s.mkbound] + [m + pset.mkconfig.mkfluidfirst for m in s.mkfluid]
        attrs["mk"] = ",".join(str(m) for m in mks)
        if s.mkbound:
            attrs["mkbound"] = ",".join(str(m) for m in s.mkbound)
        if s.mkfluid:
            attrs["mkfluid"] = ",".join(str(m) for m in s.mkfluid)
        _sub(vtkout, "vtkfile", **attrs)
    return root


def particles_def(pset: ParticleSet) -> ParticlesDef:
    """The ``<particles>`` model of formats.casexml for a particle set (checked by JCaseParts' rules)."""
    blocks = [MkBlock(kind=b.type_name, mktype=b.mktype, mk=b.mk, begin=b.begin, count=b.count,
                      refmotion=b.refmotion if b.ptype == MOVING else None,
                      floating=pset.floatings.get(b.mktype) if b.ptype == FLOATING else None) for b in pset.blocks]
    n_fluid = pset.count(FLUID)
    p = ParticlesDef(np=pset.np, nb=pset.np - n_fluid, nbf=pset.count(FIXED), mkboundfirst=pset.mkconfig.mkboundfirst,
                     mkfluidfirst=pset.mkconfig.mkfluidfirst, blocks=blocks)
    p.check()
    return p


def _floating_children(el: etree._Element, f: FloatingData) -> None:
    """Body data of a floating block as GenCase writes it: %g numbers, diagonal ``<inertia x y z>`` when the tensor
    is diagonal, else three ``<values>`` rows; DOF and initial velocities only when not the defaults."""
    for c in list(el):
        el.remove(c)
    g = fmt_g
    _sub(el, "massbody", value=g(f.massbody), units_comment="kg")
    _sub(el, "masspart", value=g(f.masspart), units_comment="kg")
    cx, cy, cz = f.center
    _sub(el, "center", x=g(cx), y=g(cy), z=g(cz), units_comment="metres (m)")
    m = np.asarray(f.inertia, dtype=np.float64)
    if np.count_nonzero(m - np.diag(np.diag(m))) == 0:
        _sub(el, "inertia", x=g(m[0, 0]), y=g(m[1, 1]), z=g(m[2, 2]), units_comment="kg*m^2")
    else:
        inertia = _sub(el, "inertia", units_comment="kg*m^2")
        for i in range(3):
            _sub(inertia, "values", **{f"v{i + 1}{j + 1}": g(m[i, j]) for j in range(3)})
    for name, attr, default in (("translationDOF", "translation_dof", (1.0, 1.0, 1.0)),
                                ("rotationDOF", "rotation_dof", (1.0, 1.0, 1.0)),
                                ("linearvelini", "linearvelini", (0.0, 0.0, 0.0)),
                                ("angularvelini", "angularvelini", (0.0, 0.0, 0.0))):
        v = tuple(getattr(f, attr))
        if v != default:
            _sub(el, name, x=g(v[0]), y=g(v[1]), z=g(v[2]))


def _motion_xml(execution: etree._Element, defn: CaseDefinition, pset: ParticleSet) -> None:
    """``<motion>`` for the solver: the casedef motion with each ``<objreal ref=mkbound>`` renumbered to the
    block's ``refmotion`` (the solver expects motion references 0..n-1 in moving-block order)."""
    if defn.motion is None:
        _sub(execution, "motion")
        return
    ev = defn.evaluator
    mot = evaluated_copy(ev, defn.motion)
    refs = {b.mktype: b.refmotion for b in pset.blocks if b.ptype == MOVING}
    for src, obj in zip(defn.motion.iter("objreal"), mot.iter("objreal"), strict=True):
        if any(isinstance(a.tag, str) and a.tag.startswith("_") for a in src.iterancestors()):
            continue
        mkbound = ev.int_(src, "ref")
        if mkbound not in refs:
            raise ev.error(src, f"<objreal ref=\"{mkbound}\">: no boundary particles with mkbound {mkbound} were "
                                "drawn, so there is nothing to move")
        obj.set("ref", str(refs[mkbound]))
    execution.append(mot)


# ------------------------------------------------------------------------------------------------ Case.bi4
def case_info(pset: ParticleSet, ctes: CaseConstants, case_name: str) -> partdata.CaseInfo:
    """Root values of Case.bi4 as GenCase writes them (bi4-format.md B.3 "Observed")."""
    lo, hi = pset.pos_bounds()
    return partdata.CaseInfo(
        app_name=APP_NAME, case_name=case_name, data2d=ctes.data2d, data2d_posy=ctes.data2dposy,
        case_np=pset.np, case_nfixed=pset.count(FIXED), case_nmoving=pset.count(MOVING),
        case_nfloat=pset.count(FLOATING), case_nfluid=pset.count(FLUID),
        case_pos_min=tuple(float(v) for v in lo), case_pos_max=tuple(float(v) for v in hi),
        dp=ctes.dp, h=ctes.h, b=ctes.b, rhop0=ctes.rhop0, gamma=ctes.gamma, massbound=ctes.massbound,
        massfluid=ctes.massfluid,
    )


def case_part(pset: ParticleSet) -> partdata.PartData:
    """``PART_0000`` of Case.bi4: ids, double positions, velocities, densities (and BoundNor when normals exist)."""
    part = partdata.PartData(cpart=0, idp=pset.idp, pos=pset.pos, vel=pset.vel, rhop=pset.rhop, pos_double=True)
    if pset.normals is not None:
        from formats.jbinary import Array, JType

        part.extra_arrays.append(Array("BoundNor", JType.FLOAT3, np.asarray(pset.normals, dtype=np.float32)))
    return part


# ------------------------------------------------------------------------------------------------ log text
def particle_summary(pset: ParticleSet) -> list[str]:
    """GenCase's ``List of Points`` and ``Particle summary`` lines."""
    by_type = blocks_by_type(pset.blocks)
    lines = ["List of Points:"]
    labels = {FIXED: "Fixed-Boundary", MOVING: "Moving-Boundary", FLOATING: "Floating-Boundary", FLUID: "Fluid"}
    for i, b in enumerate(pset.blocks):
        if i == 0 or pset.blocks[i - 1].ptype != b.ptype:
            lines.append(f"Points -> {labels[b.ptype]} particles:")
        lines.append(f"  block[{i:3d}] (mk:{b.mk:3d}): {b.count:6d}  -->  {b.count:6d}")
    lines += ["", "Particle summary:"]
    names = {FIXED: "Fixed....", MOVING: "Moving...", FLOATING: "Floating.", FLUID: "Fluid...."}
    for t in (FIXED, MOVING, FLOATING, FLUID):
        bl = by_type[t]
        n = sum(b.count for b in bl)
        if n == 0:
            lines.append(f"  {names[t]}: 0")
        else:
            lines.append(f"  {names[t]}: {n:,}  id:({bl[0].begin}-{bl[0].begin + n - 1})   "
                         f"MKs:{len(bl)} ({fmt_range_list(b.mk for b in bl)})")
    nf, nx, nm, nt = (pset.count(t) for t in (FLUID, FIXED, MOVING, FLOATING))
    nb = nx + nm + nt
    bf, bm, bt = (len(by_type[t]) for t in (FIXED, MOVING, FLOATING))
    lines += [
        "",
        f"Total particles: {pset.np:,} (bound={nb} (fx={nx} mv={nm} ft={nt}) fluid={nf})",
        f"Total MK blocks: {len(pset.blocks)} (bound={bf + bm + bt} (fx={bf} mv={bm} ft={bt}) "
        f"fluid={len(by_type[FLUID])})",
    ]
    return lines


def constants_log(c: CaseConstants) -> list[str]:
    """GenCase's lines on depth, speeds and coefh."""
    auto = lambda flag: "automatic" if flag else "fixed"
    lines = [
        f"Maximum depth: {c.hswl:g} ({auto(c.hswl_auto)})",
        f"Speed of system: {c.speedsystem:g} ({auto(c.speedsystem_auto)})",
    ]
    if c.speedsound_auto:
        lines += [
            "Speed of sound: max(coefsound*speedsystem,10*sqrt(g*depth))",
            f"Speed of sound: {c.speedsound:g} max({c.cs_coef:g},{c.cs_min:g})",
        ]
    lines += [f"Speed of sound: {c.speedsound:g} ({auto(c.speedsound_auto)})", "", f"Coefh:{c.coefh:f} (hdp:{c.hdp:f})"]
    return lines


# ------------------------------------------------------------------------------------------------ the transaction
def write_outputs(
    out_path: Path,
    defn: CaseDefinition,
    pset: ParticleSet,
    ctes: CaseConstants,
    save: Iterable[str],
    shapes: Sequence[ShapeFile] = (),
    log_lines: list[str] | None = None,
    overwrite: bool = False,
    echo: Callable[[str], None] | None = None,
    extra_files: Sequence[ShapeFile] = (),
) -> list[Path]:
    """Write every output of one GenCase run inside one OutputDir transaction; returns the files written.

    Args:
        out_path: ``<dirout>/<Case>`` (no extension).
        defn, pset, ctes: the case.
        save: chosen -save formats (subset of :data:`SAVE_CHOICES`).
        shapes: ``<shapeout>`` files from the Drawer.
        log_lines: the log so far; file lines and the end of the log are appended, then it is saved as ``.out``.
        overwrite: allow replacing files that exist already.
        echo: called with every log line added here (the CLI prints them).
        extra_files: further files written by their own ``writer`` (e.g. the inlet/outlet zone preview VTK).
    """
    save = set(save)
    lines = log_lines if log_lines is not None else []

    def log(s: str = "") -> None:
        lines.append(s)
        if echo is not None:
            echo(s)

    name = out_path.name
    written: list[Path] = []
    with OutputDir(out_path.parent, overwrite=overwrite) as out:
        if defn.path.resolve() == (out_path.parent / f"{name}.xml").resolve():
            raise WriteError(f"{out_path}.xml: the output would replace the input definition {defn.path}")
        log("")
        log(f"[SaveCase{'2D' if ctes.data2d else '3D'}]")
        for s in (*shapes, *extra_files):
            target = out.target(s.name)
            _write_shape(target, s)
            written.append(target)
            log(f"{out_path.parent / s.name}")
        if "vtkcells" in save:
            log("Warning: -save:vtkcells (cells VTK of the initial configuration) is not supported yet; not written")
        target = out.target(f"{name}.bi4")
        partdata.write_case_bi4(target, case_info(pset, ctes, name), case_part(pset), overwrite=True)
        written.append(target)
        log(f"{target}<double>")
        for key, suffix, mask in (
            ("vtkall", "_All", np.ones(pset.np, dtype=bool)),
            ("vtkbound", "_Bound", ~pset.is_fluid),
            ("vtkfluid", "_Fluid", pset.is_fluid),
        ):
            if key in save:
                target = out.target(f"{name}{suffix}.vtk")
                _write_particles_vtk(target, pset, mask)
                written.append(target)
                log(f"{target}")
        xml_text = tinyxml_string(build_case_xml(defn, pset, ctes, shapes))
        target = out.target(f"{name}.xml")
        with atomic_write(target, "w") as f:
            f.write(xml_text)
        written.append(target)
        log(f"{target}")
        log("")
        log("Particle limits:")
        lo, hi = pset.pos_bounds()
        for axis in range(3):
            log(f"  {'XYZ'[axis]} range: {lo[axis]:g} to {hi[axis]:g} [m]")
        log("")
        log("Finished execution (code=0).")
        target = out.target(f"{name}.out")
        with atomic_write(target, "w") as f:
            f.write("\n".join(lines) + "\n")
        written.append(target)
    return written


def _write_particles_vtk(path: Path, pset: ParticleSet, mask: np.ndarray) -> None:
    data = {
        "Idp": pset.idp[mask],
        "Vel": pset.vel[mask],
        "Rhop": pset.rhop[mask],
        "Type": pset.ptype[mask].astype(np.uint8),
        "Mk": pset.mk[mask].astype(np.uint16),
    }
    vtk.write_points(path, pset.pos[mask].astype(np.float32), data)


def _write_shape(path: Path, shape: ShapeFile) -> None:
    if shape.writer is not None:
        shape.writer(path)
        return
    faces = [tuple(f) for f in shape.faces]
    sizes = {len(f) for f in faces}
    if len(sizes) == 1 and sizes <= {3, 4}:
        arr = np.asarray(faces, dtype=np.int64)
    else:  # mixed polygons: fan-triangulate so that one cell type remains
        arr = np.asarray([(f[0], f[i], f[i + 1]) for f in faces for i in range(1, len(f) - 1)],
                         dtype=np.int64).reshape(-1, 3)
    vtk.write_mesh(path, shape.vertices, arr, overwrite=True)

