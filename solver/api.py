"""Run a case from Python exactly as the ``warpsph`` command does: ``run_case(case, dirout, device=None, **overrides)``.

:func:`execute` is the one driver both use: read ``<case>.xml`` + ``<case>.bi4`` (or a restart PART), build the
validated :class:`~solver.config.SolverConfig` (XML parameters overridden by the options, as XML parameter keys),
check the output folder before writing anything, then run the time loop and hand every PART to
:class:`~solver.output.RunOutput`. Bad input raises before any file exists; a simulation that fails on the way keeps
the PARTs it wrote and its log says why (exit code 3).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import logging
import os
import platform
import random
import string
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from formats.errors import ConfigError, SimulationError
from formats.partdata import (
    CaseInfo,
    MkBlockInfo,
    PartData,
    PartHead,
    PartOutData,
    PartOutInfo,
    particle_type_from_id,
)

from . import output as out
from .config import SolverConfig, load_case, load_config
from .progress import EtaClock, Progress, format_duration

__all__ = ["RunRequest", "RunSummary", "configuration_text", "execute", "resolve_device", "run_case"]

log = logging.getLogger(__name__)

SV_DEFAULT = frozenset({"binx", "info"})


@dataclass
class RunRequest:
    """Everything one run needs (the parsed command line, or :func:`run_case`'s arguments).

    Attributes:
        case: case path without extension (``out/CaseDambreak`` reads ``out/CaseDambreak.xml`` and ``.bi4``).
        dirout: output folder (None: the case's folder).
        device: Warp device (``cpu``, ``cuda:0``) or None for the GPU when there is one.
        overrides: XML parameter key -> text (``{"TimeMax": "0.5"}``), applied over the case's ``<parameters>``.
        dirdataout: data sub-folder of ``dirout`` (``.`` = dirout itself).
        formats: ``-sv:`` set.
        partbegin: (begin PART, first PART to write or None, folder holding Part_begin) for a restart.
    """

    case: str | os.PathLike
    dirout: str | os.PathLike | None = None
    device: str | None = None
    overrides: dict[str, str] = field(default_factory=dict)
    dirdataout: str = "data"
    formats: frozenset[str] = SV_DEFAULT
    svres: bool = True
    csvsep: str = ";"
    partbegin: tuple[int, int | None, str] | None = None
    runname: str | None = None
    nortimes: bool = True
    overwrite: bool = False


@dataclass
class RunSummary:
    """What a run did (returned by :func:`execute` / :func:`run_case`)."""

    exit_code: int
    stop_reason: str
    dirout: Path
    dirdata: Path
    parts: int
    steps: int
    time: float
    runtime: float
    ms_per_step: float | None
    nout: int
    device: str
    error: str | None = None


def resolve_device(device: str | None) -> str:
    """Return the Warp device to run on: the one asked for, checked, or the first CUDA device, else the CPU.

    Raises:
        ConfigError: a CUDA device was asked for and Warp finds none (or not that id).
    """
    import warp as wp

    wp.config.quiet = True
    wp.init()
    if device is None:
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    d = str(device).lower()
    if d in ("gpu", "cuda"):
        d = "cuda:0"
    if d.startswith("cuda"):
        n = wp.get_cuda_device_count() if wp.is_cuda_available() else 0
        idx = int(d.split(":", 1)[1]) if ":" in d else 0
        if n == 0:
            raise ConfigError("-gpu: no CUDA device is available (Warp found none: no NVIDIA GPU or driver); "
                              "run with -cpu to use Warp's CPU device")
        if idx >= n:
            raise ConfigError(f"-gpu:{idx}: there is no CUDA device {idx}; this machine has {n} (ids 0-{n - 1})")
        return f"cuda:{idx}"
    if d != "cpu":
        raise ConfigError(f"device {device!r} is not valid; expected cpu, cuda or cuda:<id>")
    return "cpu"


def device_name(device: str) -> str:
    """Human-readable device (``NVIDIA H100 80GB HBM3``, the CPU's name)."""
    import warp as wp

    if device.startswith("cuda"):
        return str(wp.get_device(device).name)
    return f"CPU {platform.processor() or platform.machine()} ({os.cpu_count()} cores)"


# ------------------------------------------------------------------------------------------------- case helpers


def mk_blocks_of(case: Any) -> list[MkBlockInfo]:
    """MkBlockInfo list (type, mk, mktype, count, begin) of a CaseXml's ``<particles>``, in id order."""
    p = getattr(case, "particles", None)
    if hasattr(p, "mk_block_infos"):
        return list(p.mk_block_infos())
    blocks = []
    types = {"fixed": 0, "moving": 1, "floating": 2, "float": 2, "fluid": 3}
    for b in getattr(p, "blocks", None) or ():
        kind = str(getattr(b, "kind", getattr(b, "type", getattr(b, "tag", "")))).lower()
        ptype = types.get(kind, int(kind) if kind.isdigit() else 0)
        mktype = getattr(b, "mktype", None)
        if mktype is None:
            mktype = getattr(b, "mkfluid", None) if ptype == 3 else getattr(b, "mkbound", None)
        blocks.append(MkBlockInfo(ptype, int(b.mk), int(mktype or 0), int(b.count), int(b.begin)))
    return blocks


def _float32(v: float) -> float:
    return float(np.float32(v))


def configuration_text(cfg: SolverConfig) -> str:
    """DualSPHysics's one-line configuration (Run.csv ``Configuration``), e.g.
    ``2D - DBC - Verlet - (40) - Wendland - Visco_Artificial(0.02b1) - DDT2(0.1) - RhopOut(700-1300)``."""
    parts = [f"{cfg.dim}D", "DBC" if cfg.boundary == 1 else "mDBC"]
    parts += ["Verlet", f"({cfg.verlet_steps})"] if cfg.step_algorithm == 1 else ["Symplectic"]
    parts.append("Wendland" if cfg.kernel == 2 else "Cubic")
    vname = {1: "Visco_Artificial", 2: "Visco_LaminarSPS", 3: "Visco_Laminar"}[cfg.visco_treatment]
    parts.append(f"{vname}({cfg.visco:g}b{cfg.visco_bound_factor:g})")
    if cfg.density_dt:
        parts.append(f"DDT{cfg.density_dt}({cfg.density_dt_value:g})")
    if cfg.shifting:
        parts.append(f"Shift_{['', 'NoBound', 'NoFixed', 'Full', 'FullAdv'][cfg.shifting]}({cfg.shift_coef:g}:"
                     f"{cfg.shift_tfs:g})")
    if cfg.rhop_out_min < cfg.rhop_out_max:
        parts.append(f"RhopOut({cfg.rhop_out_min:g}-{cfg.rhop_out_max:g})")
    if cfg.periodic.any:
        parts.append("Periodic_" + "".join(a for a, on in zip("XYZ", cfg.periodic.axes, strict=True) if on))
    return " - ".join(parts)


def _config_lines(cfg: SolverConfig, case_name: str, overrides: Mapping[str, str]) -> list[str]:
    c = cfg.constants
    v = {1: "Artificial", 2: "Laminar+SPS", 3: "Laminar"}[cfg.visco_treatment]
    ddt = {0: "None", 1: "Molteni", 2: "Fourtakas", 3: "Fourtakas (full)"}[cfg.density_dt]
    sh = ["None", "NoBound", "NoFixed", "Full", "FullAdv"][cfg.shifting]
    lines = [
        "Configuration of the case:",
        f"  CaseName...........: {case_name}",
        f"  Dimension..........: {cfg.dim}D" + (f" (y={c.posy2d:g})" if cfg.dim == 2 else ""),
        "  StepAlgorithm......: " + (f"Verlet (VerletSteps={cfg.verlet_steps})" if cfg.step_algorithm == 1
                                      else "Symplectic"),
        f"  Kernel.............: {'Wendland' if cfg.kernel == 2 else 'Cubic spline'}",
        f"  Viscosity..........: {v} (Visco={cfg.visco:g}, ViscoBoundFactor={cfg.visco_bound_factor:g})",
        f"  DensityDT..........: {ddt}" + (f" (DensityDTvalue={cfg.density_dt_value:g})" if cfg.density_dt else ""),
        f"  Shifting...........: {sh}" + (f" (ShiftCoef={cfg.shift_coef:g}, ShiftTFS={cfg.shift_tfs:g})"
                                         if cfg.shifting else ""),
        f"  Boundary...........: {'DBC' if cfg.boundary == 1 else 'mDBC'}",
        f"  Dp.................: {c.dp:g} m",
        f"  H..................: {c.h:.9g} m (support 2h = {2 * c.h:.9g} m)",
        f"  B, Gamma, Rhop0....: {c.b:.9g} Pa, {c.gamma:g}, {c.rho0:g} kg/m^3 (Cs0 = {c.cs0:.6g} m/s)",
        f"  Gravity............: ({c.gravity[0]:g}, {c.gravity[1]:g}, {c.gravity[2]:g}) m/s^2",
        f"  CFL number.........: {c.cflnumber:g}",
        f"  DtIni, DtMin.......: {cfg.dt_ini:.6g} s, {cfg.dt_min:.6g} s",
        "  RhopOut............: " + (f"{cfg.rhop_out_min:g} - {cfg.rhop_out_max:g} kg/m^3"
                                      if cfg.rhop_out_min < cfg.rhop_out_max else "off"),
        "  Periodic...........: " + ("".join(a for a, on in zip("XYZ", cfg.periodic.axes, strict=True) if on)
                                      if cfg.periodic.any else "none"),
        f"  TimeMax, TimeOut...: {cfg.time_max:g} s, {cfg.time_out:g} s",
        f"  SavePosDouble......: {int(cfg.save_pos_double)}",
    ]
    if overrides:
        lines.append("  From the command line: " + ", ".join(f"{k}={v}" for k, v in overrides.items()))
    return lines


def _summary_lines(blocks: list[MkBlockInfo]) -> list[str]:
    names = ("Fixed....", "Moving...", "Floating.", "Fluid....")
    lines = ["Particles of the case:"]
    for t in range(4):
        bl = [b for b in blocks if b.ptype == t]
        n = sum(b.count for b in bl)
        if not bl:
            lines.append(f"  {names[t]}: 0")
            continue
        first, last = bl[0].begin, bl[-1].begin + bl[-1].count - 1
        lines.append(f"  {names[t]}: {n:,}  id:({first}-{last})   MKs:{len(bl)} ({','.join(str(b.mk) for b in bl)})")
    for b in blocks:
        lines.append(f"    mk {b.mk:>5} ({('mkbound', 'mkbound', 'mkbound', 'mkfluid')[b.ptype]} {b.mktype:>3}, "
                     f"{('fixed', 'moving', 'floating', 'fluid')[b.ptype]}): {b.count:>10,} particles, "
                     f"id {b.begin}-{b.begin + b.count - 1}")
    nb = sum(b.count for b in blocks if b.ptype < 3)
    nf = sum(b.count for b in blocks if b.ptype == 3)
    lines.append(f"  Total particles: {nb + nf:,} (bound={nb} fluid={nf})")
    return lines


def _run_code() -> str:
    return "".join(random.choices(string.ascii_lowercase + string.digits, k=8))


# ------------------------------------------------------------------------------------------------- the driver


def execute(req: RunRequest, console: bool = False, on_part: Callable[[Any], None] | None = None) -> RunSummary:
    """Run one simulation: read, validate, check the output folder, run, write.

    Args:
        req: what to run.
        console: print the log to stdout and show live progress (the CLI); False keeps quiet (library use).
        on_part: optional callback called with each :class:`~solver.run.Snapshot` after it is written.

    Raises:
        ToolchainError: bad input or options (nothing has been written then). A failure during the time loop does
            not raise: the summary has ``exit_code`` 3 and the error, and the log says why.
    """
    from . import restart as rst

    t_wall0 = time.perf_counter()
    base = Path(req.case)
    if base.suffix.lower() in (".xml", ".bi4"):
        base = base.with_suffix("")
    case_name = base.name
    dirout = Path(req.dirout) if req.dirout is not None else (base.parent if str(base.parent) else Path("."))
    dirdata = dirout if req.dirdataout in (".", "") else dirout / req.dirdataout
    # ---- input: everything is read and validated before the first file is written
    case, info0, part0 = load_case(base)
    cfg = load_config(case, req.overrides)
    device = resolve_device(req.device)
    blocks = mk_blocks_of(case)
    restart_state = None
    first_part = 0
    zones = _inout_zones(base, cfg, req, dirout)
    if req.partbegin is not None:
        begin, first, rdir = req.partbegin
        restart_state = rst.load_restart(Path(rdir), begin, cfg, info0, zones=bool(zones))
        cfg = rst.restart_config(cfg, restart_state)
        first_part = begin if first is None else first
        for z in zones:
            z.load_restart(z.restart_file(Path(rdir), begin), restart_state.time)
    from .run import Simulation

    initial = rst.initial_state(cfg, info0, part0, restart_state)
    sim = Simulation(cfg, initial, device, zones=zones)
    run_code = _run_code()
    now = _dt.datetime.now().strftime("%d-%m-%Y %H:%M:%S")
    runname = req.runname or case_name
    info = _part_root(info0, cfg, sim, case_name)
    head = _part_head(info, cfg, blocks, run_code, now, first_part)
    po_info = PartOutInfo.from_case_info(info, *((cfg.rhop_out_min, cfg.rhop_out_max)
                                                 if cfg.rhop_out_min < cfg.rhop_out_max else (0.0, 0.0)))
    if not req.nortimes:
        info = dataclasses.replace(info, run_code=run_code, date=now)
        po_info.run_code, po_info.date = run_code, now
    extras_every = rst.extra_parts_rule(cfg.save_extra_parts)
    writer = out.RunOutput(dirout, dirdata, info, head, po_info, req.formats, pos_double=cfg.save_pos_double,
                           nortimes=req.nortimes, svres=req.svres, csvsep=req.csvsep, overwrite=req.overwrite)
    if restart_state is not None and Path(req.partbegin[2]).resolve() == dirdata.resolve() and not req.overwrite:
        raise ConfigError(f"-partbegin:{req.partbegin[0]} {req.partbegin[2]}: the restart reads its PART from the "
                          "data folder this run would write; give another output folder (or -overwrite:1)")
    writer.check_free()
    # ---- output starts here
    progress = Progress(restart_state.time if restart_state else 0.0, cfg.time_max, enabled=console)
    echo = progress.write if console else None
    runlog = out.RunLog(dirout / "Run.out" if _mkdir(dirout) else None, echo=echo)
    try:
        return _loop(req, cfg, sim, writer, runlog, progress, blocks, info, head, restart_state, first_part,
                     case_name, runname, run_code, now, device, dirout, dirdata, t_wall0, extras_every, on_part)
    finally:
        progress.close()
        runlog.close()


def _inout_zones(base: Path, cfg: SolverConfig, req: RunRequest, dirout: Path) -> tuple:
    """The case's ``<special><inout>`` zones (empty when there are none), in the mode of ``InOutMode``; a restart
    loads their state with :meth:`~solver.inout.InOutZones.load_restart` before the Simulation is built."""
    from .inout import InOutZones

    zones = InOutZones.from_case_xml(base.with_suffix(".xml"), cfg.dim, mode=req.overrides.get("InOutMode"),
                                     config=cfg, dirout=dirout)
    return () if zones is None else (zones,)


def _mkdir(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        from formats.errors import WriteError

        raise WriteError(f"{d}: cannot create the output folder: {e.strerror}") from e
    return True


def _part_root(info0: CaseInfo, cfg: SolverConfig, sim: Any, case_name: str) -> CaseInfo:
    """Root values of the solver's Part files (B.4): map limits, periodic mode, single-precision constants."""
    c = cfg.constants
    mapmin, mapmax = _map_limits(sim, info0)
    pm = sum(v for v, on in zip((1, 2, 4), cfg.periodic.axes, strict=True) if on)
    return dataclasses.replace(
        info0, app_name=out.APP_NAME, case_name=case_name or info0.case_name, run_code="00000000", date="???",
        map_pos_min=mapmin, map_pos_max=mapmax, peri_mode=pm, axis_div=0,
        peri_xinc=tuple(cfg.periodic.inc_x), peri_yinc=tuple(cfg.periodic.inc_y), peri_zinc=tuple(cfg.periodic.inc_z),
        dp=c.dp, h=_float32(c.h), b=_float32(c.b), rhop0=_float32(c.rho0), gamma=_float32(c.gamma),
        massbound=_float32(c.massbound), massfluid=_float32(c.massfluid), symmetry=False, splitting=False,
        data2d=cfg.dim == 2, data2d_posy=c.posy2d if cfg.dim == 2 else 0.0, extra_values={})


def _map_limits(sim: Any, info0: CaseInfo) -> tuple[tuple[float, ...], tuple[float, ...]]:
    cells = getattr(sim, "cells", None)
    if cells is not None and getattr(cells, "dmin", None) is not None:
        return tuple(float(x) for x in cells.dmin), tuple(float(x) for x in cells.dmax)
    for a, b in (("map_pos_min", "map_pos_max"), ("map_min", "map_max"), ("domain_min", "domain_max")):
        lo, hi = getattr(sim, a, None), getattr(sim, b, None)
        if lo is not None and hi is not None:
            return tuple(float(x) for x in lo), tuple(float(x) for x in hi)
    dom = getattr(sim, "domain", None)
    if dom is not None:
        for a, b in (("posmin", "posmax"), ("min", "max"), ("map_min", "map_max"), ("lo", "hi")):
            lo, hi = getattr(dom, a, None), getattr(dom, b, None)
            if lo is not None and hi is not None:
                return tuple(float(x) for x in lo), tuple(float(x) for x in hi)
    return tuple(info0.case_pos_min), tuple(info0.case_pos_max)


def _part_head(info: CaseInfo, cfg: SolverConfig, blocks: list[MkBlockInfo], run_code: str, now: str,
               first_part: int) -> PartHead:
    c = cfg.constants
    return PartHead(
        app_name=out.APP_NAME, date=now, run_code=run_code, case_name=info.case_name, data2d=info.data2d,
        data2d_posy=info.data2d_posy or 0.0, npiece=1, first_part=first_part, case_pos_min=info.case_pos_min,
        case_pos_max=info.case_pos_max, np_dynamic=False, reuse_ids=False, map_pos_min=info.map_pos_min,
        map_pos_max=info.map_pos_max, peri_mode=info.peri_mode or 0, peri_xinc=info.peri_xinc,
        peri_yinc=info.peri_yinc, peri_zinc=info.peri_zinc, visco_type=cfg.visco_treatment, visco_value=cfg.visco,
        visco_bound_factor=cfg.visco_bound_factor, symmetry=False, splitting=False, dp=c.dp, h=info.h, b=info.b,
        gamma=info.gamma, rhop_zero=info.rhop0, massbound=info.massbound, massfluid=info.massfluid,
        gravity=tuple(_float32(g) for g in c.gravity), case_np=info.case_np, case_nfixed=info.case_nfixed,
        case_nmoving=info.case_nmoving, case_nfloat=info.case_nfloat, case_nfluid=info.case_nfluid,
        mk_blocks=blocks)


def _loop(req, cfg, sim, writer, runlog, progress, blocks, info, head, restart_state, first_part, case_name,
          runname, run_code, now, device, dirout, dirdata, t_wall0, extras_every, on_part) -> RunSummary:
    """The logged time loop (split from :func:`execute` so the files are closed in one place)."""

    runlog(out.APP_NAME)
    runlog("=" * len(out.APP_NAME))
    runlog(f"[Initialising {case_name}  {now}]")
    runlog(f'XmlFile="{Path(str(req.case)).with_suffix(".xml") if not str(req.case).endswith(".xml") else req.case}"')
    runlog(f'OutputDir="{dirout}"')
    runlog(f'OutputDataDir="{dirdata}"')
    runlog(f"Device: {device} ({device_name(device)})")
    t = sim.tuning
    once = ""
    rows = "" if t.once_rows == "all" else f" in the rows '{t.once_rows}'"
    if sim.chooser is not None:
        once = (f", the fastest of the passes {' / '.join(sim.chooser.modes)} by timing every "
                f"{sim.chooser.probe_every:,} steps (each pair once{rows})")
    elif sim.pairs_once:
        once = ", each pair once" + rows
    if sim.pairs_once and t.rotate:
        once += ", candidates rotated"
    # launch bounds of each pass built, in the order of sim.passes
    nblocks = [sim.once_blocks if is_once else sim.gather_blocks for _, is_once in sim.passes.values()]
    bounds = " / ".join(dict.fromkeys(f"(256, {b})" if b else "none" for b in nblocks))
    runlog(f"Force pass: {t.loop} loop, search cells of {'2h' if sim.cells.cell_div == 1 else 'h'}"
           f"{', culled' if t.cull else ''}{once}; CUDA fast math {'on' if t.fast_math else 'off'}, launch bounds "
           + bounds + " (WARPSPH_FORCE_TUNING, docs/SOLVER.md)")
    c = sim.cells
    runlog(f"Search cells: {' x '.join(str(v) for v in c.ncells)} = {c.nct:,} over "
           f"{'the case particles' if t.grid == 'case' else 'the domain'} "
           f"({', '.join(f'{a:g}' for a in c.cmin)}) - "
           f"({', '.join(f'{a + n * s:g}' for a, n, s in zip(c.cmin, c.ncells, c.scell, strict=True))}) m, "
           f"cell table {4 * c.nkeys / 2**20:.3g} MiB")
    if restart_state is not None:
        runlog(f"Restart from PART {req.partbegin[0]} of {req.partbegin[2]} (t={restart_state.time:.9g} s, "
               f"step {restart_state.step}, exact={'yes' if restart_state.exact else 'no'})")
    runlog("")
    for ln in _config_lines(cfg, case_name, req.overrides):
        runlog(ln)
    if getattr(sim, "shift_boxes", None) is not None:
        runlog(f"  Inlet release shifting: Full (ShiftCoef={sim.shift_params.coef:g}, ShiftTFS="
               f"{sim.shift_params.tfs:g}) in {sim.shift_boxes[0].shape[0]} inlet release region(s) only "
               "(deliver mode, InOutReleaseShift; docs/INOUT.md 5.5)")
    runlog("")
    for ln in _summary_lines(blocks):
        runlog(ln)
    for w in cfg.warnings:
        runlog(f"*** Warning: {w}")
    runlog("")
    writer.start(restart_state.partout_history if restart_state is not None else ())
    if restart_state is not None and writer.runparts is not None:
        old = out.RunPartsCsv.read_rows(Path(req.partbegin[2]).parent / "RunPARTs.csv", req.partbegin[0] - 1)
        writer.runparts.rows[:0] = old
        writer.runparts.finish()
    runlog(f"[Initialising simulation ({run_code})  {now}]")
    for ln in out.part_header():
        runlog(ln)
    ctx = _LoopState(cfg=cfg, sim=sim, writer=writer, runlog=runlog, progress=progress, blocks=blocks,
                     counts=(info.case_nfixed, info.case_nmoving, info.case_nfloat, info.case_nfluid),
                     cpart=first_part, extras_every=extras_every, on_part=on_part,
                     step0=restart_state.step if restart_state else 0,
                     clock=EtaClock(restart_state.time if restart_state else 0.0, cfg.time_max))
    error = None
    code = 0
    t_loop0 = time.perf_counter()
    ctx.t_loop0 = ctx.t_part = t_loop0
    try:
        sim.run(on_part=ctx.save, on_progress=ctx.progress_cb, tmax=cfg.time_max)
        reason = str(getattr(sim, "stop_reason", "") or "TimeMax reached")
    except SimulationError as exc:
        code, error, reason = exc.exit_code, str(exc), "simulation failed"
        runlog(f"*** Exception: {exc}")
    for zone in getattr(sim, "zones", ()):
        if hasattr(zone, "finish"):
            zone.finish(sim)
    t_sim = time.perf_counter() - t_loop0
    steps_done = ctx.last_step - ctx.step0
    ms = 1000.0 * t_sim / steps_done if steps_done > 0 else None
    runlog("")
    runlog(f"[Simulation {'finished' if code == 0 else 'stopped'}  {_dt.datetime.now():%d-%m-%Y %H:%M:%S}]")
    runlog(f"Stop reason: {reason}")
    runlog(f"Particles of simulation (initial): {sum(ctx.counts):,}")
    runlog(f"Excluded particles: {ctx.nout_total:,}")
    runlog(f"Total Runtime: {time.perf_counter() - t_wall0:.6f} sec.")
    runlog(f"Simulation Runtime: {t_sim:.6f} sec. ({format_duration(t_sim)})")
    runlog(f"Steps: {steps_done:,}" + (f"   Time per step: {ms:.4f} ms" if ms else ""))
    if getattr(sim, "chooser", None) is not None:
        runlog(sim.chooser.summary())
    runlog(f"Physical time: {ctx.last_time:.6f} sec.")
    mem = _mem_gpu(device)
    row = out.RunSummaryRow(
        run_name=runname, version=f"{run_code}-{out.APP_NAME}", date=now, np=sum(ctx.counts), t_simul=t_sim,
        t_total=time.perf_counter() - t_wall0, steps=ctx.last_step, physical_time=ctx.last_time,
        part_files=writer.files_written, parts_out=ctx.nout_total, max_particles=sum(ctx.counts),
        hardware=f"{device} {device_name(device)}", run_mode=("GPU" if device.startswith("cuda") else "CPU")
        + " - Warp", configuration=f"{case_name} - {configuration_text(cfg)}", nbound=ctx.counts[0] + ctx.counts[1]
        + ctx.counts[2], nfixed=ctx.counts[0], dp=cfg.constants.dp, h=cfg.constants.h, parts_out_rho=ctx.nout_rho,
        parts_out_vel=ctx.nout_mov, mem_gpu=mem)
    writer.finish(row)
    return RunSummary(exit_code=code, stop_reason=reason, dirout=dirout, dirdata=dirdata, parts=writer.files_written,
                      steps=ctx.last_step, time=ctx.last_time, runtime=t_sim, ms_per_step=ms, nout=ctx.nout_total,
                      device=device, error=error)


def _mem_gpu(device: str) -> int | None:
    if not device.startswith("cuda"):
        return None
    try:
        import warp as wp

        return int(wp.get_mempool_used_mem_current(device))
    except (RuntimeError, ValueError, AttributeError):
        return None


@dataclass
class _LoopState:
    """Book-keeping between PARTs (counts, timings) and the snapshot -> files adapter."""

    cfg: SolverConfig
    sim: Any
    writer: out.RunOutput
    runlog: out.RunLog
    progress: Progress
    blocks: list[MkBlockInfo]
    counts: tuple[int, int, int, int]
    cpart: int
    extras_every: Callable[[int], bool]
    on_part: Callable[[Any], None] | None
    step0: int
    clock: EtaClock
    t_loop0: float = 0.0
    t_part: float = 0.0
    last_step: int = 0
    last_time: float = 0.0
    nout_total: int = 0
    nout_rho: int = 0
    nout_mov: int = 0
    started: bool = False
    dts_min_prev: int = 0

    def progress_cb(self, *args: Any, **kw: Any) -> None:
        """Forward the engine's progress report (time, step) to the live line."""
        t = kw.get("time", args[0] if args else None)
        step = kw.get("step", args[1] if len(args) > 1 else 0)
        if t is not None:
            self.progress.update(float(t), int(step))

    def save(self, snap: Any) -> None:
        """Write one snapshot as the next PART (the first one is the initial state)."""
        from . import restart as rst

        first = not self.started
        self.started = True
        now = time.perf_counter()
        step = int(snap.step)
        t = float(snap.time)
        steps = 0 if first else step - self.last_step
        exc = getattr(snap, "excluded", None)
        idp_out = np.zeros(0, np.uint32) if exc is None else np.asarray(exc.idp, np.uint32)
        motive = np.zeros(0, np.uint8) if exc is None else np.asarray(_motive(exc), np.uint8)
        nout = len(idp_out)
        self.nout_total += nout
        self.nout_rho += int(np.count_nonzero(motive == 2))
        self.nout_mov += int(np.count_nonzero(motive == 3))
        idp = np.asarray(snap.idp, np.uint32)
        ptype = particle_type_from_id(idp, self.counts)
        npb = int(np.count_nonzero(ptype < 3))
        dts = {"dtmin": snap.dt_min if snap.nsteps else None, "dtmax": snap.dt_max if snap.nsteps else None,
               "dtmean": snap.dt_mean, "dts_min": snap.dtmin_adjusted - self.dts_min_prev}
        self.dts_min_prev = snap.dtmin_adjusted
        stats = out.PartStats(
            part=self.cpart, time=t, steps=steps, total_steps=step, part_runtime=0.0 if first else now - self.t_part,
            sim_runtime=now - self.t_loop0, npsave=len(idp), npb=npb, npf=len(idp) - npb, npout=nout,
            npout_pos=int(np.count_nonzero(motive == 1)), npout_rho=int(np.count_nonzero(motive == 2)),
            npout_mov=int(np.count_nonzero(motive == 3)), dtmin=_get(snap, dts, "dtmin"),
            dtmax=_get(snap, dts, "dtmax"), dts_min=_get(snap, dts, "dts_min"),
            mem_gpu=_mem_gpu(str(getattr(self.sim, "device", ""))))
        part = PartData(cpart=self.cpart, time_step=t, nout=nout, step=step, run_time=now - self.t_loop0,
                        domain_min=_tuple3(getattr(snap, "domain_min", None)),
                        domain_max=_tuple3(getattr(snap, "domain_max", None)), np_total=sum(self.counts),
                        idp=idp, pos=np.asarray(snap.pos, np.float64), vel=np.asarray(snap.vel, np.float32),
                        rhop=np.asarray(getattr(snap, "rhop", getattr(snap, "rho", None)), np.float32),
                        pos_double=self.cfg.save_pos_double)
        _add_run_values(part, snap, stats, self.cfg, dts)
        if self.extras_every(self.cpart):
            rst.add_restart_data(part, snap, self.cfg)
            for z in getattr(self.sim, "zones", ()):
                if hasattr(z, "save_restart"):
                    z.save_restart(z.restart_file(self.writer.dirdata, self.cpart))
        excluded = None
        if nout:
            excluded = PartOutData(self.cpart, t, idp_out, np.asarray(exc.pos, np.float64),
                                   np.asarray(exc.vel, np.float32),
                                   np.asarray(getattr(exc, "rhop", getattr(exc, "rho", None)), np.float32), motive,
                                   pos_double=self.cfg.save_pos_double)
        mk = _mk_of(idp, self.blocks)
        press = getattr(snap, "press", None)
        self.writer.save(out.PartFrame(part, excluded, ptype, mk, None if press is None else np.asarray(press), stats))
        self.runlog(out.part_line(stats, self.clock.finish_time(t) if not first else ""))
        if nout:
            self.runlog(f"  Particles out: {nout}  (total: {self.nout_total})")
        self.progress.update(t, step)
        self.t_part = now
        self.last_step, self.last_time = step, t
        self.cpart += 1
        if self.on_part is not None:
            self.on_part(snap)


def _motive(exc: Any) -> np.ndarray:
    for name in ("motive", "reason", "reasons", "code"):
        v = getattr(exc, name, None)
        if v is not None:
            return np.asarray(v)
    raise SimulationError("excluded particles carry no reason (motive) array")


def _get(snap: Any, d: Mapping[str, Any], name: str) -> Any:
    v = d.get(name) if d else None
    if v is None:
        v = getattr(snap, name, None)
    return v


def _tuple3(v: Any) -> tuple[float, float, float]:
    if v is None:
        return (0.0, 0.0, 0.0)
    return tuple(float(x) for x in v)  # type: ignore[return-value]


def _mk_of(idp: np.ndarray, blocks: list[MkBlockInfo]) -> np.ndarray:
    from formats.partdata import mk_from_id

    return mk_from_id(idp, blocks)


def _add_run_values(part: PartData, snap: Any, stats: out.PartStats, cfg: SolverConfig, dts: Mapping) -> None:
    """The PART values DualSPHysics adds after the standard ones (B.4), those we measure, in its order."""
    dt_pre = getattr(snap, "symplectic_dtpre", None)
    if cfg.step_algorithm == 2 and dt_pre is not None:
        part.set_extra("SymplecticDtPre", float(dt_pre))
    dtmean = _get(snap, dts, "dtmean")
    part.set_extra("dtmean", float(dtmean) if dtmean is not None else 0.0)
    part.set_extra("dtmin", float(stats.dtmin) if stats.dtmin is not None else 0.0)
    part.set_extra("dtmax", float(stats.dtmax) if stats.dtmax is not None else 0.0)
    part.set_extra("timesim", float(stats.sim_runtime))
    n = stats.npsave
    for k, v in (("npsim", n), ("npnormal", n), ("npsave", n), ("npnew", 0), ("noutpos", stats.npout_pos),
                 ("noutrho", stats.npout_rho), ("noutmov", stats.npout_mov), ("npf", stats.npf), ("npbper", 0),
                 ("npfper", 0)):
        part.set_extra(k, int(v))


def run_case(case: str | os.PathLike, dirout: str | os.PathLike | None = None, device: str | None = None, *,
             dirdataout: str = "data", formats: frozenset[str] | set[str] = SV_DEFAULT,
             partbegin: tuple[int, int | None, str] | None = None, overwrite: bool = False, progress: bool = False,
             on_part: Callable[[Any], None] | None = None, **overrides: Any) -> RunSummary:
    """Run a case from Python, as ``warpsph [-gpu|-cpu] <case> <dirout>`` with options would.

    Args:
        case: case path without extension (``out/CaseDambreak``).
        dirout: output folder (default: the case's folder).
        device: ``"cpu"``, ``"cuda:0"``/``"gpu"`` or None (the GPU when there is one).
        dirdataout, formats, partbegin, overwrite: as ``-dirdataout``, ``-sv:``, ``-partbegin:``, ``-overwrite``.
        progress: print the log and a live progress bar.
        on_part: called with every snapshot after it was written.
        **overrides: XML parameter keys with their values, e.g. ``TimeMax=0.5, StepAlgorithm=2, Visco=0.05``
            (also ``cflnumber``); they win over the case's ``<parameters>``.

    Returns:
        The :class:`RunSummary`; a failed simulation raises :class:`~formats.errors.SimulationError`.
    """
    ov = {k: (repr(float(v)) if isinstance(v, float) else str(int(v)) if isinstance(v, bool) else str(v))
          for k, v in overrides.items()}
    req = RunRequest(case=case, dirout=dirout, device=device, overrides=ov, dirdataout=dirdataout,
                     formats=frozenset(formats), partbegin=partbegin, overwrite=overwrite)
    summary = execute(req, console=progress, on_part=on_part)
    if summary.exit_code != 0:
        raise SimulationError(summary.error or summary.stop_reason)
    return summary
