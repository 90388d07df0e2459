"""Search cells over the case's particle limits, not the whole domain (CellGrid extent, ForceTuning.grid).

The domain's empty room (DualSPHysics's examples ask for posmax z = default + 50 %) costs no cell table: a run is
bit for bit that of the whole-domain grid while no particle is beyond the cells, and a particle beyond them keeps
every neighbour (keyed to the edge cell; only the summation order changes, so float rounding differs).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from solver_cases import tank_case
from test_sort_hold import FIELDS

from solver.config import Domain, DomainAxis
from solver.neighbours import CellGrid
from solver.passes import reproducible
from solver.run import Simulation


def with_headroom(cfg, percent: float = 50.0):
    """The case's domain grown by ``percent`` of its height above the particles (DualSPHysics's examples: 50 %)."""
    top = DomainAxis(value=percent, percent=True)
    return dataclasses.replace(cfg, domain=Domain(posmin=(DomainAxis(),) * 3, posmax=(DomainAxis(), DomainAxis(), top)))


def pair(cfg, ini, device, **tuning):
    """The run with cells over the case's particles and the one with cells over the whole domain (a force pass
    without atomics on CUDA: the comparison is bit for bit)."""
    base = dataclasses.replace(reproducible(device), **tuning)
    case = Simulation(cfg, ini, device=device, tuning=base)
    domain = Simulation(cfg, ini, device=device, tuning=dataclasses.replace(base, grid="domain"))
    return case, domain


def by_id(sim: Simulation) -> dict[str, np.ndarray]:
    """The state arrays in particle-id order (the summation order may differ between the grids)."""
    order = np.argsort(sim.state.download("idp"))
    return {f: sim.state.download(f)[order] for f in ("pos", "velrho")}


def test_cells_cover_the_extent_on_the_domain_lattice():
    """The cells cover the extent with whole cells of the domain's lattice, never beyond the domain; a periodic
    axis keeps all its cells."""
    dmin, dmax = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.5, 3.0])
    full = CellGrid(dmin, dmax, 0.1, 3, (True, False, False))
    cut = CellGrid(dmin, dmax, 0.1, 3, (True, False, False), extent=(np.array([0.2, 0.13, -1.0]),
                                                                       np.array([0.7, 0.41, 1.05])))
    assert full.ncells == (10, 5, 30)
    assert cut.ncells == (10, 4, 11)  # x periodic: whole period; y cells 1-4 (0.1-0.5); z cells 0-10 (to 1.1)
    np.testing.assert_allclose(cut.cmin, [0.0, 0.1, 0.0])
    np.testing.assert_array_equal(cut.dmin, dmin)
    np.testing.assert_array_equal(cut.dmax, dmax)  # the domain (exclusion) is unchanged
    assert cut.nkeys < full.nkeys / 2


@pytest.mark.parametrize("dim", [2, 3])
def test_run_is_the_whole_domain_run(device, dim):
    """Tank with 50 % headroom, the fluid sloshing below the walls' top: the cell table is a third smaller and every
    state array after 60 steps is bit for bit that of the whole-domain grid."""
    cfg, ini = tank_case(dim=dim, nx=12, nz=8, ny=4, params={"TimeOut": "0.005"})
    cfg = with_headroom(cfg)
    fluid = ini.idp >= cfg.particles.nfixed
    ini.vel[fluid] = (0.6, 0.1 if dim == 3 else 0.0, 0.3)
    case, domain = pair(cfg, ini, device)
    assert case.cells.ncells[2] < domain.cells.ncells[2] and case.cells.nkeys < 0.75 * domain.cells.nkeys
    np.testing.assert_array_equal(case.cells.dmax, domain.cells.dmax)
    for _ in range(60):
        case.step()
        domain.step()
    assert case.nstep == domain.nstep == 60
    for f in FIELDS:
        np.testing.assert_array_equal(case.state.download(f), domain.state.download(f), err_msg=f)


@pytest.mark.parametrize(("loop", "cull"), [("rows", True), ("rows", False), ("cells", True)])
def test_particles_beyond_the_cells_keep_their_neighbours(device, loop, cull):
    """A block of fluid in the headroom, beyond the cells (as if thrown there): keyed to the top cells, it keeps
    every pair, with the culling on too (which measures from the point clamped into the cell). Over 20 steps the run
    follows the whole-domain one to float rounding (the pairs' summation order differs): positions within 1e-6 dp."""
    cfg, ini = tank_case(dim=3, nx=8, nz=6, ny=4, params={"TimeOut": "0.005"})
    cfg = with_headroom(cfg, 300.0)
    nb = cfg.particles.nfixed
    top = ini.pos[:, 2].max()
    bounds = (ini.pos.min(axis=0), ini.pos.max(axis=0))  # the case's limits before the block moved up
    fluid = np.flatnonzero(ini.idp >= nb)
    block = fluid[ini.pos[fluid, 2] > np.quantile(ini.pos[fluid, 2], 0.6)]
    ini.pos[block, 2] += top + 4 * cfg.constants.h  # well above the walls' top, inside the domain's headroom
    ini.vel[block] = (0.2, 0.0, -0.5)
    ini = dataclasses.replace(ini, case_bounds=bounds)
    case, domain = pair(cfg, ini, device, loop=loop, cull=cull)
    cells_top = case.cells.cmin[2] + case.cells.ncells[2] * case.cells.scell[2]
    assert ini.pos[block, 2].min() > cells_top + cfg.constants.h  # the block is beyond the cells
    for _ in range(20):
        case.step()
        domain.step()
    a, b = by_id(case), by_id(domain)
    assert case.state.n == domain.state.n == len(ini.idp)
    np.testing.assert_allclose(a["pos"], b["pos"], rtol=0, atol=1e-6 * cfg.constants.dp)
    np.testing.assert_allclose(a["velrho"], b["velrho"], rtol=1e-4, atol=1e-5)
    # the block interacted (it was not left alone): its particles' densities changed from the initial rho0
    assert np.abs(a["velrho"][block, 3] - ini.rhop[block]).max() > 1e-3
