"""Restart a run from a saved PART (``-partbegin:N dir``) so that it continues as the uninterrupted run would.

A DualSPHysics restart reads ``Part_N.bi4`` (positions, velocities, densities, ``TimeStep``, ``SymplecticDtPre``)
and loses the rest of the integrator state; its continuation is close to, not equal to, the original run. To make the
continuation exact, every PART we write (or those ``SaveExtraParts`` selects) also stores, as extra arrays and values
that DualSPHysics's readers skip:

========================  ========  ============================================================================
name                      type      why
========================  ========  ============================================================================
``RstPosd``               double3   the float64 integration positions when the file keeps ``Pos`` in float32
``RstVelPre``             float3    Verlet: v^{n-1} of the leap-frog step (sph-core.md 6.1)
``RstRhopPre``            float     Verlet: rho^{n-1}
``RstVerletCount``        uint      Verlet: steps since the last Euler step
``RstTau0``, ``RstTau1``  float3    Laminar+SPS: the SPS stress tau/rho (xx, xy, xz) and (yy, yz, zz) of the step
``RstCode``               uint      runs with inout zones: the particle code (zone membership of buffer particles)
========================  ========  ============================================================================

A run with inout zones also writes ``InOut_Rst_XXXX.json`` beside each such PART: the zones' host state (counters,
flow-correction history, next particle id, accounting rows), which :meth:`solver.inout.InOutZones.load_restart`
reads back.

``SymplecticDtPre`` (the dt of the next Symplectic step) is a standard PART value. The restart also keeps the
original run's map limits (root ``MapPosMin/Max``) as the fixed domain, as DualSPHysics does, so the cell grid and
hence the neighbour order are those of the uninterrupted run.

Arrays follow the Part file's particle order, which is the solver's internal (cell-sorted) order, so the restarted
run also sums neighbours in the same order. A PART without these extras restarts as DualSPHysics does (previous
Verlet state = current state), and the log says the restart is not exact. Excluded particles recorded up to PART N
(``PartOut_XXX.obi4`` of the old run) are copied into the new run's PartOut files first.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from formats.errors import CaseError, ReadError
from formats.jbinary import JType
from formats.partdata import CaseInfo, PartData, PartOutData, part_file_name, read_part, read_partouts

__all__ = ["RestartState", "add_restart_data", "extra_parts_rule", "initial_state", "load_restart", "restart_config"]

log = logging.getLogger(__name__)

POSD = "RstPosd"
VEL_PRE = "RstVelPre"
RHOP_PRE = "RstRhopPre"
VERLET_COUNT = "RstVerletCount"
TAU = ("RstTau0", "RstTau1")
CODE = "RstCode"


@dataclass
class RestartState:
    """What a restart starts from (host arrays in the file's particle order)."""

    cpart: int
    time: float
    step: int
    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    exact: bool
    vel_pre: np.ndarray | None = None
    rhop_pre: np.ndarray | None = None
    verlet_count: int | None = None
    tau: np.ndarray | None = None
    symplectic_dt_pre: float | None = None
    code: np.ndarray | None = None
    map_pos_min: tuple[float, float, float] | None = None
    map_pos_max: tuple[float, float, float] | None = None
    partout_history: list[PartOutData] = field(default_factory=list)


def _array(part: PartData, name: str) -> np.ndarray | None:
    for a in part.extra_arrays:
        if a.name == name:
            return np.asarray(a.data)
    return None


def load_restart(dirdata: Path, begin: int, cfg: Any, case_info: CaseInfo, zones: bool = False) -> RestartState:
    """Read ``<dirdata>/Part_<begin>.bi4`` and the excluded particles up to it (``zones``: the case has inout zones,
    whose particles carry ids beyond CaseNp and whose codes the PART must hold).

    Raises:
        ReadError: the PART is missing or unreadable.
        CaseError: it does not belong to this case (particle counts or dimension differ).
    """
    path = part_file_name(dirdata, begin)
    if not path.is_file():
        raise ReadError(f"-partbegin:{begin} {dirdata}: {path.name} not found there")
    info, part = read_part(path)
    if info.counts != case_info.counts or bool(info.data2d) != bool(case_info.data2d):
        raise CaseError(f"{path}: PART of another case: counts {info.counts} / 2D={info.data2d}, the case has "
                        f"{case_info.counts} / 2D={case_info.data2d}")
    if part.npok and int(part.idp.max()) >= case_info.case_np and not zones:
        raise CaseError(f"{path}: particle id {int(part.idp.max())} is outside the case (CaseNp={case_info.case_np})")
    posd = _array(part, POSD)
    pos = np.asarray(posd, np.float64) if posd is not None else part.pos
    exact = part.pos_double or posd is not None
    st = RestartState(cpart=begin, time=float(part.time_step), step=int(part.step), idp=part.idp, pos=pos,
                      vel=part.vel, rhop=part.rhop, exact=exact)
    st.symplectic_dt_pre = part.extra("SymplecticDtPre")
    if info.map_pos_min != info.map_pos_max:
        st.map_pos_min, st.map_pos_max = tuple(info.map_pos_min), tuple(info.map_pos_max)
    code = _array(part, CODE)
    if zones:
        if code is None:
            raise CaseError(f"{path}: a restart with inout zones needs the particle codes ({CODE}), which this PART "
                            "does not hold (written without restart extras, or by another program)")
        st.code = np.asarray(code, np.uint32)
    t0, t1 = _array(part, TAU[0]), _array(part, TAU[1])
    if t0 is not None and t1 is not None:
        st.tau = np.concatenate([t0, t1], axis=1).astype(np.float32)
    elif getattr(cfg.viscosity, "has_sps", False):
        st.exact = False
    if cfg.step_algorithm == 1:
        vp, rp, cnt = _array(part, VEL_PRE), _array(part, RHOP_PRE), part.extra(VERLET_COUNT)
        if vp is not None and rp is not None and cnt is not None:
            st.vel_pre, st.rhop_pre, st.verlet_count = vp.astype(np.float32), rp.astype(np.float32), int(cnt)
        else:
            st.exact = False
    elif st.symplectic_dt_pre is None:
        st.exact = False
    if not st.exact:
        log.warning("%s holds no restart extras (or Pos only in float32): the restart continues as DualSPHysics "
                    "does, close to but not equal to the uninterrupted run", path)
    try:
        for _, items in read_partouts(dirdata):
            st.partout_history += [d for d in items if d.cpart <= begin]
    except ReadError as exc:
        log.warning("excluded particles of the old run not copied: %s", exc)
    return st


def restart_config(cfg: Any, rst: RestartState) -> Any:
    """The configuration of a restarted run: the original map limits become the fixed domain (non-periodic axes)."""
    from .config import Domain, DomainAxis

    if rst.map_pos_min is None or rst.map_pos_max is None:
        return cfg
    lo = tuple(DomainAxis(fixed=float(v)) for v in rst.map_pos_min)
    hi = tuple(DomainAxis(fixed=float(v)) for v in rst.map_pos_max)
    return dataclasses.replace(cfg, domain=Domain(posmin=lo, posmax=hi))  # type: ignore[arg-type]


def initial_state(cfg: Any, case_info: CaseInfo, case_part: PartData, rst: RestartState | None) -> Any:
    """Build the engine's :class:`~solver.run.InitialState` from Case.bi4 or from a restart PART."""
    from .run import InitialState

    lo, hi = (np.asarray(v, np.float64) for v in (case_info.case_pos_min, case_info.case_pos_max))
    bounds = (lo, hi) if np.all(hi >= lo) and np.any(hi > lo) else None  # the cells' extent, the same in a restart
    if rst is None:
        return InitialState(idp=case_part.idp, pos=case_part.pos, vel=case_part.vel, rhop=case_part.rhop,
                            case_bounds=bounds)
    extra: dict[str, np.ndarray] = {}
    if rst.vel_pre is not None and rst.rhop_pre is not None:
        extra["velrho_m1"] = np.concatenate([rst.vel_pre, rst.rhop_pre[:, None]], axis=1).astype(np.float32)
        extra["verlet_count"] = np.array([rst.verlet_count or 0], dtype=np.int32)
    if rst.tau is not None:
        extra["tau"] = rst.tau
    if rst.code is not None:
        extra["code"] = rst.code
    return InitialState(idp=rst.idp, pos=rst.pos, vel=rst.vel, rhop=rst.rhop, time=rst.time, step=rst.step,
                        symplectic_dtpre=float(rst.symplectic_dt_pre or 0.0), extra=extra, case_bounds=bounds)


def add_restart_data(part: PartData, snap: Any, cfg: Any) -> None:
    """Add the restart extras of a :class:`~solver.run.Snapshot` to the Part file contents (module table)."""
    if not part.pos_double:
        part.extra_arrays.append(_jarray(POSD, JType.DOUBLE3, np.asarray(snap.pos, np.float64)))
    ex = getattr(snap, "extra", None) or {}
    if "velrho_m1" in ex and "verlet_count" in ex:
        vr = np.asarray(ex["velrho_m1"], np.float32)
        part.extra_arrays.append(_jarray(VEL_PRE, JType.FLOAT3, vr[:, :3]))
        part.extra_arrays.append(_jarray(RHOP_PRE, JType.FLOAT, vr[:, 3]))
        part.set_extra(VERLET_COUNT, int(np.asarray(ex["verlet_count"]).ravel()[0]), JType.UINT)
    if "tau" in ex:
        tau = np.asarray(ex["tau"], np.float32)
        part.extra_arrays.append(_jarray(TAU[0], JType.FLOAT3, tau[:, :3]))
        part.extra_arrays.append(_jarray(TAU[1], JType.FLOAT3, tau[:, 3:6]))
    if "code" in ex:
        part.extra_arrays.append(_jarray(CODE, JType.UINT, np.asarray(ex["code"], np.uint32)))


def _jarray(name: str, jtype: JType, data: np.ndarray) -> Any:
    from formats.jbinary import Item

    return Item("probe").add_array(name, jtype, data)  # validated and converted to the stored dtype


def extra_parts_rule(text: str | None) -> Callable[[int], bool]:
    """Which PARTs store the restart extras, from ``SaveExtraParts`` / ``-svextraparts``.

    Empty (the default here): every PART. ``N``: every N-th PART (``0``: none, as DualSPHysics's default). A list
    ``a,b,c``: those PARTs.
    """
    t = (text or "").strip()
    if not t:
        return lambda cpart: True
    if "," in t or ":" in t:
        wanted = {int(x) for x in t.replace(":", ",").split(",") if x.strip()}
        return lambda cpart: cpart in wanted
    try:
        n = int(t)
    except ValueError:
        raise CaseError(f"SaveExtraParts={text!r}: expected a PART interval (integer) or a list a,b,c") from None
    if n <= 0:
        return lambda cpart: False
    return lambda cpart: cpart % n == 0
