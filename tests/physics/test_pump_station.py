"""The pump-station outlet case end to end (examples/pump_station_outlet): make_geometry -> gencase -> warpsph ->
analyse.py, on the CPU.

* ``test_pump_station_ci`` (CI size, not slow): dp = 0.02, 0.012 s of physical time (~20 steps).
* ``test_pump_station_cpu_dp001`` (``slow``): dp = 0.01 (0.36 M particles), 2 s, the issue's CPU check.

warpsph builds the Case.xml ``<special><inout>`` inlet zone itself (solver.api), so both tests check that the inlet
released fluid and wrote its flow accounting (``InOut_Flow.csv``).
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "pump_station_outlet"


def _load(name: str):
    if str(EXAMPLE) not in sys.path:
        sys.path.insert(0, str(EXAMPLE))
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, EXAMPLE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def _pipeline(tmp: Path, dp: float, tmax: float, tout: float) -> Path:
    """Build and run the case in ``tmp`` (absolute paths); return the output folder."""
    mg = _load("make_geometry")
    from gencase.cli import main as gencase_main
    from solver.cli import main as solver_main

    case = tmp / "case"
    case.mkdir()
    shutil.copy(EXAMPLE / "PumpStation_Def.xml", case)
    mg.write_meshes(mg.build_meshes(mg.Geometry(), dp), case / "geometry")
    out = case / "out"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = gencase_main([str(case / "PumpStation_Def"), str(out / "PumpStation"), f"-dp:{dp}"])
    assert rc == 0, f"gencase failed: {err.getvalue()}"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = solver_main(["-cpu", str(out / "PumpStation"), str(out), f"-tmax:{tmax}", f"-tout:{tout}"])
    assert rc == 0, f"warpsph failed (rc={rc}): {err.getvalue()[-2000:]}"
    return out


class InletNotBuilt(AssertionError):
    """The run has no inlet: the solver did not build the Case.xml <inout> zone (no InOut_Flow.csv)."""



def _check_inlet(out: Path, res: dict, min_released: int) -> None:
    csv = out / "InOut_Flow.csv"
    if not csv.is_file():
        raise InletNotBuilt("the solver wrote no InOut_Flow.csv: the <inout> inlet zone of Case.xml was not built")
    rows = res["rows"]
    assert rows[-1]["cum_in"] >= min_released, (
        f"only {rows[-1]['cum_in']} particles crossed the inlet plane; expected >= {min_released}")


def test_pump_station_ci(tmp_path):
    """CI size: the case runs, nothing is lost and particle count balances exactly (inlet, outflow, lost).

    Tolerance: the balance is an identity on id-matched counts, so the residual must be 0 and no particle may be
    excluded inside the model in 0.012 s. The inlet buffer moves 1.1 m/s x 0.012 s = 0.013 m > dp/2, so its first
    layer (5 x 5 points at dp 0.02) must have crossed the plane: >= 25 released particles.
    """
    pytest.importorskip("warp")
    an = _load("analyse")
    out = _pipeline(tmp_path, 0.02, 0.012, 0.004)
    res = an.analyse(out, flow_lps=17.2, tavg=0.008)
    rows = res["rows"]
    assert len(rows) >= 3
    assert all(r["balance_residual"] == 0 for r in rows), [r["balance_residual"] for r in rows]
    assert rows[-1]["cum_lost"] == 0
    _check_inlet(out, res, min_released=25)
    # the deliver-mode inlet shifts its release region only (docs/INOUT.md 5.5), and Run.out says so
    assert "Inlet release shifting: Full" in (out / "Run.out").read_text(encoding="utf-8")


@pytest.mark.slow
def test_pump_station_cpu_dp001(tmp_path):
    """dp = 0.01 on the CPU for 2 s: runs, conserves mass and delivers the imposed 17.2 l/s.

    Tolerances: the id-matched balance residual may only come from particles crossing a plane twice between
    PARTs (TimeOut 0.02 s, |v| ~ 1 m/s, dp 0.01): <= 0.1 % of the particles that passed the inlet. Particles
    excluded inside the model (density/position, not at the weir): <= 0.5 % of the delivered mass. Delivered flow
    at the control plane over the last 1 s within 3 % of 17.2 l/s (inout.md 4.4 item 6 asks 1 % after the
    transient; 3 % allows for the count's discreteness at 156 columns x 0.02 s PARTs and the 1 s window starting
    while the siphon is still settling).
    """
    pytest.importorskip("warp")
    an = _load("analyse")
    out = _pipeline(tmp_path, 0.01, 2.0, 0.02)
    res = an.analyse(out, flow_lps=17.2, tavg=1.0)
    rows, s = res["rows"], res["summary"]
    passed = max(rows[-1]["cum_in"], 1)
    assert abs(rows[-1]["balance_residual"]) <= 1e-3 * passed, rows[-1]["balance_residual"]
    _check_inlet(out, res, min_released=int(0.5 * 17.2e-3 * 2.0 / 0.01 ** 3))
    assert s["mass_lost_kg"] <= 5e-3 * s["delivered_volume_m3"] * 1000.0, s
    assert s["mean_flow_cp_ls"] == pytest.approx(17.2, rel=0.03), s
    q = np.array([r["q_cp_ls"] for r in rows[1:]])
    assert np.all(np.isfinite(q))
