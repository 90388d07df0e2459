"""gencase stage of the toolchain: ``<Case>_Def.xml`` -> ``<Case>.xml`` + ``<Case>.bi4`` (+ VTK files, log).

Python API::

    import gencase
    case = gencase.run("CaseDambreak_Def", "CaseDambreak_out/CaseDambreak", save={"bi", "vtkall"})
    case.particles.pos, case.particles.rhop, case.constants.h, case.constants.b

See docs/GENCASE.md for the supported features and docs/ARCHITECTURE.md for the module contracts.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from formats.casexml import read_parameters
from formats.errors import CaseError

from .constants import CaseConstants, compute_constants, initial_density
from .definition import CaseDefinition, describe_variables, load_definition
from .draw import Drawer
from .inout import check_inout, write_inout_vtk
from .lattice import Lattice
from .normals import compute_normals
from .particles import ParticleSet, apply_initials, build_particles, floating_bodies
from .write import APP_NAME, SAVE_CHOICES, ShapeFile, constants_log, particle_summary, shape_files, write_outputs

logging.getLogger(__name__).addHandler(logging.NullHandler())
_log = logging.getLogger(__name__)

__all__ = ["DEFAULT_SAVE", "DrawnParticles", "GeneratedCase", "run"]

#: formats GenCase saves when -save is not given (its help: "Preselected formats: bi,vtkcells,vtkfreept")
DEFAULT_SAVE = frozenset({"bi", "vtkcells", "vtkfreept"})


@dataclass
class DrawnParticles:
    """What the drawing stage hands to the particle stage (any order).

    Attributes:
        pos: (N,3) float64 positions [m].
        is_fluid: (N,) bool.
        mktype: (N,) int mkfluid or mkbound number.
        node_keys: optional (N,) int64 lattice keys (x-major, z fastest) for fast ordering.
        shapes: ``<shapeout>`` files (gencase.write.ShapeFile).
        log: lines for the log (per-list operation counts, shape files, warnings).
        shapeouts: the Drawer's raw ``<shapeout>`` records (``<normals><norgeometry>`` reads them).
    """

    pos: Any
    is_fluid: Any
    mktype: Any
    node_keys: Any = None
    shapes: list[Any] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    shapeouts: list[Any] = field(default_factory=list)


@dataclass
class GeneratedCase:
    """The result of :func:`run`.

    Attributes:
        definition: the parsed _Def.xml (gencase.definition.CaseDefinition).
        constants: every derived constant at full precision (gencase.constants.CaseConstants).
        particles: the particles in id order (gencase.particles.ParticleSet: pos, vel, rhop, ptype, mk, blocks).
        files: the files written (empty when ``out_path`` was None).
        log: the log text lines (also saved as ``<out>.out``).
    """

    definition: CaseDefinition
    constants: CaseConstants
    particles: ParticleSet
    files: list[Path]
    log: list[str]


def run(
    def_path: str | Path,
    out_path: str | Path | None = None,
    save: Iterable[str] | None = None,
    dp: float | None = None,
    evars: Mapping[str, float | str] | None = None,
    overwrite: bool = False,
    echo: Callable[[str], None] | None = None,
    draw: Callable[[Any, Any], DrawnParticles] | None = None,
) -> GeneratedCase:
    """Generate a case as GenCase does.

    Args:
        def_path: ``<Case>_Def`` (``.xml`` optional).
        out_path: ``<dirout>/<Case>`` (no extension); None generates without writing anything.
        save: -save formats (gencase.write.SAVE_CHOICES); default :data:`DEFAULT_SAVE`.
        dp: override of ``<definition dp>``.
        evars: variable overrides (``-evars``).
        overwrite: allow replacing existing output files.
        echo: called with each log line as it is produced (the CLI prints them).
        draw: drawing stage ``(definition, lattice) -> DrawnParticles``; default: gencase.draw's Drawer.

    Raises:
        formats.errors.ToolchainError: bad input (CaseError), unwritable output (WriteError), ...
    """
    t0 = time.perf_counter()
    save_set = set(DEFAULT_SAVE if save is None else save)
    bad = save_set - set(SAVE_CHOICES)
    if bad:
        raise CaseError(f"unknown -save format(s) {sorted(bad)}; expected {', '.join(SAVE_CHOICES)}")
    lines: list[str] = []

    def log(s: str = "") -> None:
        lines.append(s)
        _log.debug(s)
        if echo is not None:
            echo(s)

    out = Path(out_path) if out_path is not None else None
    log(APP_NAME)
    log("=" * len(APP_NAME))
    log("")
    log("[LoadXMLInit]")
    defn = load_definition(def_path, case_name=out.name if out is not None else None, dp=dp, evars=evars)
    log(f"Case definition: {defn.path}")
    log("")
    log("[Draw]")
    log(describe_variables(defn.evaluator))
    log("")
    lattice = Lattice(defn.dp, defn.pointmin, defn.pointmax, defn.pointref, data2d=defn.data2d,
                      data2dposy=defn.data2dposy)
    defn.evaluator.lattice = lattice
    nx, ny, nz = (int(v) for v in lattice.shape)
    log(f"Case limits: ({_g3(defn.pointmin)}) - ({_g3(defn.pointmax)})")
    log(f"Distance between points (Dp): {defn.dp:g}")
    if defn.pointref is not None:
        log(f"Reference position: ({_g3(defn.pointref)})")
    log(f"Domain points: {nx} x {ny} x {nz} = {nx * ny * nz:,}")
    # <printf> and warnings of the drawing commands go to the log and the console, as GenCase prints them
    capture = _LogCapture(log)
    draw_logger = logging.getLogger(f"{__name__}.draw")
    draw_logger.addHandler(capture)
    old_level = draw_logger.level
    draw_logger.setLevel(logging.INFO)
    try:
        drawn = (draw or _default_draw)(defn, lattice)
    finally:
        draw_logger.removeHandler(capture)
        draw_logger.setLevel(old_level)
    for s in drawn.log:
        log(s)
    log(f"[Draw-End  time:{time.perf_counter() - t0:.3f}s]")
    log("")
    log("[PreparePoints]")
    pset = build_particles(drawn.pos, drawn.is_fluid, drawn.mktype, defn.mkconfig, moving=defn.moving_mkbounds,
                           floating=defn.floatings, node_keys=drawn.node_keys)
    if pset.np == 0:
        raise CaseError(f"{defn.path}: the drawing commands created no particles inside the domain "
                        f"pointmin=({_g3(defn.pointmin)}) pointmax=({_g3(defn.pointmax)})")
    log(f"Points loaded: {pset.np:,}")
    apply_initials(pset, defn.initials, "move")
    ctes = compute_constants(defn.constantsdef, defn.dp, defn.data2d, defn.data2dposy,
                             pset.pos[pset.is_fluid, 2])
    pset.rhop = initial_density(pset.pos, pset.is_fluid, ctes, defn.dp)
    pset.floatings = floating_bodies(pset, defn.floatings, defn.dp, defn.data2d, str(defn.path))
    apply_initials(pset, defn.initials, "state")
    if defn.normals is not None:
        nb = pset.nbound
        nor = compute_normals(defn.normals, defn.evaluator, pset.pos[:nb], pset.mktype[:nb], ctes.h, defn.dp,
                              lattice=lattice, shapes=drawn.shapeouts, case_name=defn.case_name, data2d=defn.data2d)
        pset.normals = np.asarray(nor, dtype=np.float32)
        log(f"Boundary normals (mDBC): {int(np.count_nonzero(np.any(pset.normals != 0, axis=1))):,} of {nb:,} "
            "boundary particles")
    zones = check_inout(defn.special, defn.evaluator, defn.path, 2 if defn.data2d else 3, defn.dp, pset,
                        defn.data2dposy, domain=_simulation_domain(defn, pset, ctes.h))
    log("")
    for s in particle_summary(pset):
        log(s)
    log("")
    for s in constants_log(ctes):
        log(s)
    log(f"[PreparePoints-End  time:{time.perf_counter() - t0:.3f}s]")
    files: list[Path] = []
    if out is not None:
        extra = []
        if zones is not None and save_set & {"vtkall", "vtkbound", "vtkfluid"}:
            extra.append(ShapeFile(f"{out.name}__InOut.vtk", writer=lambda path, z=zones: write_inout_vtk(path, z)))
        files = write_outputs(out, defn, pset, ctes, save_set, shapes=drawn.shapes, log_lines=lines,
                              overwrite=overwrite, echo=echo, extra_files=extra)
    return GeneratedCase(definition=defn, constants=ctes, particles=pset, files=files, log=lines)


class _LogCapture(logging.Handler):
    """Forward INFO-and-above records of the drawing stage to the run's log function."""

    def __init__(self, sink: Callable[[str], None]) -> None:
        super().__init__(logging.INFO)
        self.sink = sink

    def emit(self, record: logging.LogRecord) -> None:
        prefix = "" if record.levelno == logging.INFO else f"{record.levelname.capitalize()}: "
        for line in record.getMessage().splitlines() or [""]:
            self.sink(prefix + line)


def _simulation_domain(defn: CaseDefinition, pset: ParticleSet, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The solver's simulation domain: particle limits +- 0.05 h resized by ``<simulationdomain>`` (case-xml 5.2)."""
    lo, hi = pset.pos_bounds()
    lo, hi = lo - 0.05 * h, hi + 0.05 * h
    if defn.parameters is not None:
        params = read_parameters(defn.parameters, defn.path)
        if params.domain is not None:
            a, b = params.domain.apply(lo, hi)
            lo, hi = np.asarray(a), np.asarray(b)
    return lo, hi


def _g3(v: Any) -> str:
    return ",".join(f"{float(c):g}" for c in v)


def _default_draw(defn: CaseDefinition, lattice: Lattice) -> DrawnParticles:
    """Run the case's ``<mainlist>`` through gencase.draw's Drawer and collect its ``<shapeout>`` files."""
    drawer = Drawer(lattice, defn.evaluator)
    res = drawer.run(defn.mainlist, defn.lists)
    lines: list[str] = []
    shapes = shape_files(defn.case_name, res.shapes, lines)
    return DrawnParticles(pos=res.pos, is_fluid=res.is_fluid, mktype=res.mk_local, node_keys=res.keys,
                          shapes=shapes, log=lines, shapeouts=list(res.shapes))
