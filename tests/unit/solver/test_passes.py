"""Force pass: pairwise terms are antisymmetric, so the total momentum rate of an isolated fluid cloud is ~0."""

from __future__ import annotations

import numpy as np
import pytest
from solver_cases import cloud_case

from solver.run import Simulation

#: default variant (Wendland, artificial, Fourtakas) and one with every other piece (cubic + tensile, laminar+SPS,
#: Fourtakas full, full shifting), so each role is compiled in at least one CI variant
VARIANTS = {
    "default": {"DensityDT": "2"},
    "all": {"Kernel": "1", "ViscoTreatment": "2", "Visco": "1e-3", "DensityDT": "3", "Shifting": "3"},
}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_momentum_conserved(device, variant):
    """sum_a m_a a_a = 0 for equal masses (pressure, tensile, viscous and SPS terms are antisymmetric in a, b).

    Tolerance 1e-5 of sum_a m_a |a_a|: float32 accumulation of ~20 terms of either sign per particle.
    The SPS stress enters from the second interaction on (one-interaction lag), so two interactions are checked.
    """
    cfg, ini = cloud_case(VARIANTS[variant])
    sim = Simulation(cfg, ini, device=device)
    for _ in range(2):
        sim.interact()
        a = sim.state.download("acerho")[:, :3].astype(np.float64)
        total = np.abs(a).sum()
        assert total > 0
        assert np.abs(a.sum(axis=0)).max() < 1e-5 * total, f"momentum rate {a.sum(axis=0)} vs {total}"
        assert np.all(a[:, 1] == 0.0)  # 2-D: a_y := 0
    if variant == "all":
        assert np.abs(sim.state.download("tau")).max() > 0  # tau handed over to the next interaction
        assert np.abs(sim.state.download("shift")[:, :3]).max() > 0


def test_wall_particles_only_continuity(device):
    """Wall particles get drho/dt only (no acceleration); fluid particles near them do feel them (DBC)."""
    from solver_cases import tank_case

    cfg, ini = tank_case(params={"DensityDT": "2"})
    sim = Simulation(cfg, ini, device=device)
    sim.interact()
    ar = sim.state.download("acerho")
    npb = cfg.particles.nfixed
    assert np.all(ar[:npb, :3] == 0.0)
    assert np.abs(ar[npb:, 2]).max() > 1.0  # pressure gradient against gravity


@pytest.mark.parametrize("mode", ["full", "half"])
@pytest.mark.parametrize("dim", [2, 3])
def test_row_and_cell_loops_agree(device, dim, mode):
    """The two iterations of ForceTuning visit the same neighbours: culling skips candidates out of reach only (the
    same pairs in the same order, bit for bit on the CPU); cells and rows sum them in another order (a unit's fluid
    and then its boundary particles, unit by unit), so they agree to float rounding: 1e-5 of the largest value (the
    pair terms of a hydrostatic tank are 10-100 times their sum, and float32 rounds each to 6e-8; 1e-6 measured on
    the CPU); on CUDA the compiler also contracts the loop shapes into different FMAs."""
    from solver_cases import tank_case

    from solver.passes import ForceTuning

    out = {}
    for loop, cull in (("cells", False), ("rows", False), ("cells", True), ("rows", True)):
        cfg, ini = tank_case(dim=dim, nx=12, nz=8, ny=5, params={"DensityDT": "1", "CellMode": mode})
        sim = Simulation(cfg, ini, device=device, tuning=ForceTuning(loop=loop, search_div=0, cull=cull))
        assert sim.cells.cell_div == (2 if mode == "half" else 1)
        sim.interact()
        out[loop, cull] = sim.state.download("acerho").astype(np.float64)
    ref = out["cells", False]
    assert np.abs(ref).max() > 0
    for (loop, cull), other in out.items():
        if device == "cpu" and cull:
            assert np.array_equal(out[loop, False], other)
        for k in range(4):
            assert np.abs(ref[:, k] - other[:, k]).max() <= 1e-5 * max(np.abs(ref[:, k]).max(), 1e-3)


def test_force_tuning_parse():
    from solver.passes import ForceTuning

    assert ForceTuning.parse("loop=cells,fast_math=0,min_blocks=0,search_div=1,cull=1") == ForceTuning(
        "cells", False, 0, 1, True)
    assert ForceTuning.parse("") == ForceTuning()
    with pytest.raises(ValueError, match="expected loop"):
        ForceTuning.parse("unroll=2")
    with pytest.raises(ValueError, match="'cells' or 'rows'"):
        ForceTuning.parse("loop=tiles")


def test_launch_blocks_per_variant():
    """-1 (the default) compiles SPHERIC's kind of variant for 6 blocks of 256 per SM, shifting variants for 5 and SPS
    variants for 4 (the most at which their neighbour loops do not spill); an explicit value is kept."""
    from solver.passes import ForceTuning, launch_blocks
    from solver.physics.shifting import NoShifting, ShiftFull
    from solver.physics.viscosity import Artificial, LaminarSps

    assert ForceTuning().min_blocks == -1
    assert launch_blocks(ForceTuning(), Artificial, NoShifting) == 6
    assert launch_blocks(ForceTuning(), LaminarSps, NoShifting) == 4
    assert launch_blocks(ForceTuning(), Artificial, ShiftFull) == 5
    assert launch_blocks(ForceTuning(), LaminarSps, ShiftFull) == 4
    assert launch_blocks(ForceTuning(min_blocks=5), LaminarSps, ShiftFull) == 5
    assert launch_blocks(ForceTuning(min_blocks=0), Artificial, NoShifting) == 0


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_mode_half_gives_the_same_interaction(device, dim):
    """Cells of h (CellMode half, 5-cell rows) find the same neighbours as cells of 2h: every interaction output
    agrees within float32 summation-order rounding (1e-5 of the largest value of each output)."""
    from solver_cases import tank_case

    from solver.passes import ForceTuning

    out = {}
    for mode in ("full", "half"):
        cfg, ini = tank_case(dim=dim, nx=12, nz=8, ny=5, params={"DensityDT": "1", "CellMode": mode})
        sim = Simulation(cfg, ini, device=device, tuning=ForceTuning(search_div=0))  # the grid as CellMode says
        sim.interact()
        order = np.argsort(sim.state.download("idp"))
        out[mode] = sim.state.download("acerho")[order].astype(np.float64)
    full, half = out["full"], out["half"]
    assert np.abs(full[:, 2]).max() > 1.0  # a_z: the pressure gradient against gravity
    for k in range(4):  # acceleration and drho/dt
        assert np.abs(full[:, k] - half[:, k]).max() <= 1e-5 * max(np.abs(full[:, k]).max(), 1e-3)


def test_default_tuning_from_the_environment(monkeypatch):
    from formats.errors import ConfigError
    from solver.passes import CPU_TUNING, DEFAULT_TUNING, ForceTuning, default_tuning

    monkeypatch.delenv("WARPSPH_FORCE_TUNING", raising=False)
    assert default_tuning() == DEFAULT_TUNING == ForceTuning()
    # Warp's CPU device does not cull (measured slower there); the variable still overrides field by field
    assert default_tuning("cpu") == CPU_TUNING == ForceTuning(cull=False)
    monkeypatch.setenv("WARPSPH_FORCE_TUNING", "fast_math=0,search_div=1")
    assert default_tuning() == ForceTuning(fast_math=False, search_div=1)
    assert default_tuning("cpu") == ForceTuning(fast_math=False, search_div=1, cull=False)
    monkeypatch.setenv("WARPSPH_FORCE_TUNING", "cull=1")
    assert default_tuning("cpu") == DEFAULT_TUNING
    monkeypatch.setenv("WARPSPH_FORCE_TUNING", "loop=tiles")
    with pytest.raises(ConfigError, match="WARPSPH_FORCE_TUNING='loop=tiles'"):
        default_tuning()
