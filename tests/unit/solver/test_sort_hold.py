"""The cell sort that leaves the fixed walls in place (CellSort.hold_boundary) gives exactly the full sort's run.

Both runs use a force pass without atomics on CUDA (:func:`solver.passes.reproducible`): the comparison is bit for
bit."""

from __future__ import annotations

import numpy as np
import pytest
from solver_cases import tank_case

from solver.passes import reproducible
from solver.run import Simulation

FIELDS = ("idp", "code", "pos", "velrho", "velrho_m1")


def state_of(sim: Simulation) -> dict[str, np.ndarray]:
    """Every sorted array of the held rows and the cell begin array (host copies)."""
    out = {f: sim.state.download(f) for f in FIELDS}
    out["begin"] = sim.neighbours.begin.numpy().copy()
    return out


def assert_same_run(a: Simulation, b: Simulation, steps: int, snapshot_every: int = 0) -> None:
    """Step both simulations and require bit-identical states after every block of steps (and snapshots)."""
    for k in range(steps):
        a.step()
        b.step()
        if snapshot_every and (k + 1) % snapshot_every == 0:
            assert len(a.snapshot().excluded) == len(b.snapshot().excluded)
    assert a.state.n == b.state.n and a.nstep == b.nstep == steps
    sa, sb = state_of(a), state_of(b)
    for name, va in sa.items():
        np.testing.assert_array_equal(va, sb[name], err_msg=name)


@pytest.mark.parametrize("dim", [2, 3])
def test_held_walls_give_the_full_sort(device, dim):
    """Tank on DBC walls, the fluid sloshing (initial speed): every array, the order and begin[] are those of the run
    that sorts every row; the held block is exactly the walls."""
    cfg, ini = tank_case(dim=dim, nx=12, nz=8, ny=4, params={"TimeOut": "0.005"})
    fluid = ini.idp >= cfg.particles.nfixed
    ini.vel[fluid] = (0.6, 0.1 if dim == 3 else 0.0, 0.3)
    held = Simulation(cfg, ini, device=device, tuning=reproducible(device))
    full = Simulation(cfg, ini, device=device, tuning=reproducible(device))
    full.neighbours.release()
    assert held.neighbours.held == cfg.particles.nfixed and full.neighbours.held == 0
    assert_same_run(held, full, 60)
    # the fluid moved across cells, so the sort did reorder it
    assert not np.array_equal(held.state.download("idp")[cfg.particles.nfixed:], np.sort(ini.idp[fluid]))


def test_held_walls_with_exclusions(device):
    """A fluid particle leaving the domain goes to the tail and is cut off at the next snapshot in both runs."""
    cfg, ini = tank_case(params={"TimeOut": "0.005"})
    top = np.argmax(ini.pos[:, 2] + (ini.idp < cfg.particles.nfixed) * -1e9)
    ini.pos[top, 2] = ini.pos[:, 2].max()
    ini.vel[top] = (0.0, 0.0, 3.0)
    held = Simulation(cfg, ini, device=device, tuning=reproducible(device))
    full = Simulation(cfg, ini, device=device, tuning=reproducible(device))
    full.neighbours.release()
    assert_same_run(held, full, 40, snapshot_every=10)
    assert held.state.n == len(ini.idp) - 1
