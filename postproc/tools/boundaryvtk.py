"""BoundaryVTK: load boundary shapes (VTK/PLY/STL), filter them by mk, and save them as VTK/PLY/STL.

``boundaryvtk -loadvtk bound.vtk -savevtk box.vtk -onlymk:10,12``. ``-onlymk``/``-onlyid``/``-changemk`` after a
``-load...`` option affect that load; ``-onlytype``/``-onlymk``/``-onlyid`` after a ``-save...`` option affect that
output (BoundaryVTK help). Shapes moved by a motion definition (``-motiontime``, ``-motiondata`` ...) are not
supported yet and are reported as such.
"""

from __future__ import annotations

import glob
import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from formats.atomic import atomic_path
from formats.dsph_args import Fields, Flag, Int, IntRanges, OptionSpec, onlytype_kind
from formats.dsph_args import Path as PathKind
from formats.errors import ConfigError, ReadError, WriteError
from postproc.tools._common import Outputs, output_common_specs, run_main, unsupported, with_ext
from postproc.write_vtk import write_mesh_vtk

log = logging.getLogger(__name__)

PROGRAM = "boundaryvtk"
_LOADS = ("loadvtk", "loadply", "loadstl")
_SAVES = {"savevtk": ".vtk", "saveply": ".ply", "savestl": ".stl", "savevtkdata": ".vtk"}


def add_args() -> list[OptionSpec]:
    """Return BoundaryVTK's option table."""
    lg, mg, og = "Load shapes", "Configuration for a mobile boundary", "Define output files"
    mkfile = Fields(1, 1, (Int(min=0),), metavar=":<mk> <file>", then_path=True)
    return [
        OptionSpec("info", Flag, help="Shows information of loaded data"),
        OptionSpec("loadvtk", PathKind(metavar=" <file.vtk>"), repeat=True,
                   help="Loads shapes from VTK files (wildcards, [CaseName], AutoActual, AutoDp)", group=lg),
        OptionSpec("loadply", mkfile, repeat=True, help="Loads shapes from a PLY file with the given mk", group=lg),
        OptionSpec("loadstl", mkfile, repeat=True, help="Loads shapes from an STL file with the given mk", group=lg),
        OptionSpec("changemk", Int(min=0), help="Changes the mk of the previous load", group=lg),
        OptionSpec("filexml", PathKind(metavar=" <file.xml>"), help="Case XML (types of the mk values)", group=mg),
        OptionSpec("motiontime", Fields(2, 2, metavar=":<time>:<step>"), help="Motion simulation (not yet)",
                   group=mg),
        OptionSpec("motiondatatime", PathKind(metavar=" <dir>"), help="Motion from simulation times (not yet)",
                   group=mg),
        OptionSpec("motiondata", PathKind(metavar=" <dir>"), help="Motion from PartMotionRef.ibi4 (not yet)",
                   group=mg),
        OptionSpec("motiondatax", PathKind(metavar=" <dir>"), help="Motion from PartMotionRef2.ibi4 (not yet)",
                   group=mg),
        OptionSpec("motionfocus", Int(min=0), help="Fix this mk and move the rest (not yet)", group=mg),
        OptionSpec("savevtk", PathKind(metavar=" <file.vtk>"), help="VTK file with the loaded shapes", group=og),
        OptionSpec("saveply", PathKind(metavar=" <file.ply>"), help="PLY file with the loaded shapes", group=og),
        OptionSpec("savestl", PathKind(metavar=" <file.stl>"), help="STL file with the loaded shapes", group=og),
        OptionSpec("savevtkdata", PathKind(metavar=" <file.vtk>"), help="VTK with the shapes, their mk and code",
                   group=og),
        OptionSpec("savemotion", PathKind(metavar=" <file>"), help="CSV with the motion matrix (not yet)", group=og),
        OptionSpec("saveposmotion", Fields(1, None, metavar=":<def> <file>", then_path=True),
                   help="CSV with positions moved with an mk (not yet)", group=og),
        OptionSpec("onlytype", onlytype_kind(("fixed", "moving", "floating")), help="Types of the shapes",
                   group=og),
        OptionSpec("onlymk", IntRanges(), help="mk of the shapes (previous load or output)", group=og),
        OptionSpec("onlyid", IntRanges(), help="Code of the shapes (previous load or output)", group=og),
        *output_common_specs(og),
    ]


@dataclass
class Shape:
    """Triangles/quads of one loaded file: points (P, 3), faces per type, mk and shape code per face."""

    points: np.ndarray
    tris: np.ndarray  # (T, 3) after splitting quads
    mk: np.ndarray  # (T,)
    code: np.ndarray  # (T,)


def _read_mesh(path: Path, mk: int | None, code: int) -> Shape:
    import meshio

    try:
        m = meshio.read(str(path))
    except (OSError, ValueError, KeyError, IndexError, meshio.ReadError) as exc:
        raise ReadError(f"{path}: cannot read the shape file ({exc})") from None
    tris, mks = [], []
    cell_mk = None
    for name in ("Mk", "mk", "MK"):
        if name in m.cell_data:
            cell_mk = m.cell_data[name]
            break
    for k, block in enumerate(m.cells):
        data = np.asarray(block.data)
        if block.type == "triangle":
            t = data
        elif block.type == "quad":
            t = np.concatenate([data[:, [0, 1, 2]], data[:, [0, 2, 3]]])
        elif block.type in ("vertex", "line"):
            continue  # particles or edges are not surfaces
        else:
            raise ReadError(f"{path}: cells of type '{block.type}' are not supported yet (triangles and quads)")
        tris.append(t)
        if mk is not None:
            mks.append(np.full(len(t), mk))
        elif cell_mk is not None:
            v = np.asarray(cell_mk[k]).reshape(-1)
            mks.append(np.r_[v, v] if block.type == "quad" else v)
        else:
            mks.append(np.zeros(len(t), dtype=np.int64))
    if not tris:
        raise ReadError(f"{path}: no surface cells (triangles or quads) in the file")
    t = np.concatenate(tris).astype(np.int64)
    return Shape(np.asarray(m.points, dtype=np.float64)[:, :3], t, np.concatenate(mks).astype(np.int64),
                 np.full(len(t), code, dtype=np.int64))


def _expand_vtk(pattern: str, opts: SimpleNamespace) -> list[Path]:
    case = Path(opts.filexml).stem if opts.filexml else ""
    if pattern.lower() in ("autoactual", "autodp"):
        suffix = "_Actual.vtk" if pattern.lower() == "autoactual" else "_Dp.vtk"
        folder = Path(opts.filexml).parent if opts.filexml else Path(".")
        files = sorted(folder.glob(f"*{suffix}"))
    else:
        if "[CaseName]" in pattern and not case:
            raise ConfigError(f"-loadvtk {pattern}: [CaseName] needs -filexml <case.xml>")
        files = [Path(f) for f in sorted(glob.glob(pattern.replace("[CaseName]", case)))]
    if not files:
        raise ReadError(f"-loadvtk {pattern}: no file found")
    return files


def _mk_types(opts: SimpleNamespace) -> dict[int, str]:
    if not opts.filexml:
        raise ConfigError("-onlytype needs -filexml <case.xml> to know the type of each mk")
    from postproc.reader import _xml_info

    blocks, _, _ = _xml_info(Path(opts.filexml))
    return {b.mk: b.type for b in blocks}


def _merge(shapes: list[Shape]) -> Shape:
    pts, tris, off = [], [], 0
    for s in shapes:
        pts.append(s.points)
        tris.append(s.tris + off)
        off += len(s.points)
    return Shape(np.concatenate(pts), np.concatenate(tris), np.concatenate([s.mk for s in shapes]),
                 np.concatenate([s.code for s in shapes]))


def _select(shape: Shape, keep: np.ndarray) -> Shape:
    used = np.unique(shape.tris[keep])
    remap = np.full(len(shape.points), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return Shape(shape.points[used], remap[shape.tris[keep]], shape.mk[keep], shape.code[keep])


def _save(kind: str, path: Path, s: Shape) -> None:
    if kind in ("savevtk", "savevtkdata"):
        data = {"Mk": s.mk.astype(np.int32)}
        if kind == "savevtkdata":
            data["ShapeCode"] = s.code.astype(np.int32)
        write_mesh_vtk(path, s.points, s.tris, cell_data=data)
        return
    import meshio

    try:
        with atomic_path(path) as tmp:
            meshio.write(str(tmp), meshio.Mesh(s.points, [("triangle", s.tris)]),
                         file_format="ply" if kind == "saveply" else "stl", binary=True)
    except OSError as exc:
        raise WriteError(f"{path}: cannot write ({exc.strerror or exc})") from None


def _run(opts: SimpleNamespace, outputs: Outputs) -> int:
    unsupported(opts, ("motiontime", "motiondatatime", "motiondata", "motiondatax", "motionfocus", "savemotion",
                       "saveposmotion"), PROGRAM)
    shapes: list[Shape] = []
    saves: list[tuple[str, str, dict]] = []
    last: str | None = None  # "load" or "save"
    start = 0  # first shape of the latest load
    for name, value in opts.sequence:
        if name in _LOADS:
            if name == "loadvtk":
                files = _expand_vtk(value, opts)
                for f in files:
                    shapes.append(_read_mesh(f, None, len(shapes)))
            else:
                shapes.append(_read_mesh(Path(value.path), int(value.fields[0]), len(shapes)))
            last = "load"
            start = len(shapes) - (len(files) if name == "loadvtk" else 1)
        elif name in _SAVES:
            saves.append((name, value, {}))
            last = "save"
        elif name in ("onlymk", "onlyid", "changemk", "onlytype"):
            if last == "save":
                saves[-1][2][name] = value
            elif last == "load" and name != "onlytype":
                for i in range(start, len(shapes)):
                    sh = shapes[i]
                    if name == "changemk":
                        sh.mk[:] = value
                    else:
                        shapes[i] = _select(sh, np.isin(sh.mk if name == "onlymk" else sh.code, value))
            else:
                raise ConfigError(f"-{name} must follow a -load... option (or -onlytype a -save... option)")
    if not shapes:
        raise ConfigError("no shapes loaded: give -loadvtk <file>, -loadply:<mk> <file> or -loadstl:<mk> <file>")
    merged = _merge(shapes)
    if opts.info:
        for mk in np.unique(merged.mk):
            log.info("  mk=%d: %d triangles", mk, int((merged.mk == mk).sum()))
    if not saves:
        if not opts.info:
            raise ConfigError("no output requested: give -savevtk, -saveply, -savestl or -savevtkdata <file>")
        return 0
    for kind, target, filt in saves:
        keep = np.ones(len(merged.tris), dtype=bool)
        if "onlymk" in filt:
            keep &= np.isin(merged.mk, filt["onlymk"])
        if "onlyid" in filt:
            keep &= np.isin(merged.code, filt["onlyid"])
        if "onlytype" in filt:
            types = _mk_types(opts)
            keep &= np.isin(merged.mk, [m for m, t in types.items() if t in filt["onlytype"]])
        if not keep.any():
            raise ConfigError(f"-{kind} {target}: the filters leave no shape")
        path = outputs.target(with_ext(target, _SAVES[kind]))
        _save(kind, path, _select(merged, keep))
        log.info("  %s: %d triangles", path, int(keep.sum()))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run BoundaryVTK with DualSPHysics's command line; return the exit code."""
    return run_main(PROGRAM, add_args(), _run, argv, title="BoundaryVTK")


def console() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    console()
