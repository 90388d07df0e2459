"""The same kernels on Warp's CPU and CUDA devices give the same dynamics over the first 100 steps.

Both devices run identical float32 pair arithmetic, but fused multiply-adds (CUDA contracts a*b+c, the CPU build
may not) and transcendental functions differ in the last bits, so results agree to float tolerance only. Over
100 steps the differences stay at the level of float32 round-off amplified by the dynamics; 1e-3 * dp is far below anything physical, so the tolerances are 1e-3 * dp for
positions, 1e-3 of the velocity scale sqrt(g H) for velocities and 1e-3 * rho0 for densities.

The GPU machine's Warp build may lack the CPU compiler; then the CPU side comes from files written here beforehand
(``python3 tests/gpu/test_cpu_cuda_agreement.py --save-cpu DIR``, then ``WARPSPH_CPU_REFERENCE=DIR`` there): the same
code, the same cases, 100 steps on Warp's CPU device.
"""

from __future__ import annotations

import numpy as np
import pytest

wp = pytest.importorskip("warp")

import os
import sys
from pathlib import Path

from solver.run import Simulation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "unit" / "solver"))
from solver_cases import cloud_case, tank_case

pytestmark = pytest.mark.gpu


def _cuda_available() -> bool:
    wp.config.quiet = True
    wp.init()
    return wp.is_cuda_available()


CASES = ("tank3d", "cloud2d")
ALGORITHMS = ("1", "2")


def run_case(device: str, algorithm: str, case: str) -> tuple:
    """(time, pos, vel, rhop) by particle id after 100 steps of ``case`` with StepAlgorithm ``algorithm``."""
    params = {"StepAlgorithm": algorithm}
    if case == "tank3d":
        config, initial = tank_case(dim=3, dp=0.02, nx=12, nz=10, ny=6, params=params)
    else:
        config, initial = cloud_case(params=params)
    sim = Simulation(config, initial, device=device)
    for _ in range(100):
        sim.step()
    snap = sim.snapshot()
    order = np.argsort(snap.idp)
    return float(snap.time), snap.pos[order], snap.vel[order], snap.rhop[order]


def _cpu_result(algorithm: str, case: str) -> tuple:
    ref = os.environ.get("WARPSPH_CPU_REFERENCE")
    if ref:
        f = Path(ref) / f"agree_{case}_{algorithm}.npz"
        if not f.is_file():
            pytest.fail(f"{f} missing: write it with --save-cpu on a machine whose Warp compiles CPU kernels")
        d = np.load(f)
        return float(d["time"]), d["pos"], d["vel"], d["rhop"]
    return run_case("cpu", algorithm, case)


@pytest.mark.skipif(not _cuda_available(), reason="no CUDA device")
@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("case", CASES)
def test_cpu_and_cuda_agree_over_100_steps(algorithm: str, case: str) -> None:
    """A 3-D hydrostatic tank on DBC walls, and a free 2-D block with random velocities, 100 steps on cpu and cuda:0."""
    results = {"cpu": _cpu_result(algorithm, case), "cuda:0": run_case("cuda:0", algorithm, case)}
    t_cpu, p_cpu, v_cpu, r_cpu = results["cpu"]
    t_gpu, p_gpu, v_gpu, r_gpu = results["cuda:0"]
    dp, vscale = 0.02, np.sqrt(9.81 * 0.3)
    assert abs(t_cpu - t_gpu) <= 1e-4 * t_cpu, (t_cpu, t_gpu)
    dpos = np.abs(p_cpu - p_gpu).max()
    dvel = np.abs(v_cpu - v_gpu).max()
    drho = np.abs(r_cpu - r_gpu).max()
    assert dpos <= 1e-3 * dp, f"max |pos cpu - pos cuda| = {dpos:.3e} m > {1e-3 * dp:.1e} m"
    assert dvel <= 1e-3 * vscale, f"max |vel cpu - vel cuda| = {dvel:.3e} m/s > {1e-3 * vscale:.1e} m/s"
    assert drho <= 1e-3 * 1000.0, f"max |rho cpu - rho cuda| = {drho:.3e} kg/m^3"


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--save-cpu":
        raise SystemExit("usage: python3 tests/gpu/test_cpu_cuda_agreement.py --save-cpu DIR")
    out = Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    for c in CASES:
        for a in ALGORITHMS:
            t, p, v, r = run_case("cpu", a, c)
            np.savez(out / f"agree_{c}_{a}.npz", time=t, pos=p, vel=v, rhop=r)
            print(f"{c} StepAlgorithm {a}: t = {t:.6f} s, {len(p)} particles")
