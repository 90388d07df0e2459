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
        sim = Simulation(cfg, ini, device=device, tuning=ForceTuning(loop=loop, search_div=0, cull=cull, pairs="all"))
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
    # Warp's CPU device does not cull and computes each pair once (both measured faster there); the variable still
    # overrides field by field
    assert default_tuning("cpu") == CPU_TUNING == ForceTuning(cull=False, pairs="once", once_rows="all")
    # on CUDA each pair once with the "z" split (measured fastest on an H100)
    assert (DEFAULT_TUNING.pairs, DEFAULT_TUNING.once_rows) == ("once", "z")
    monkeypatch.setenv("WARPSPH_FORCE_TUNING", "fast_math=0,search_div=1")
    assert default_tuning() == ForceTuning(fast_math=False, search_div=1)
    assert default_tuning("cpu") == ForceTuning(fast_math=False, search_div=1, cull=False, pairs="once",
                                                once_rows="all")
    monkeypatch.setenv("WARPSPH_FORCE_TUNING", "cull=1,once_rows=z")
    assert default_tuning("cpu") == DEFAULT_TUNING
    monkeypatch.setenv("WARPSPH_FORCE_TUNING", "loop=tiles")
    with pytest.raises(ConfigError, match="WARPSPH_FORCE_TUNING='loop=tiles'"):
        default_tuning()


def test_reproducible_tuning(device):
    """A run that must repeat bit for bit gets the gather pass on CUDA (the pair-once pass adds by atomics); on Warp's
    CPU device, which runs one thread at a time, every pass repeats, so the tuning is kept."""
    from solver.passes import DEFAULT_TUNING, ForceTuning, reproducible

    got = reproducible(device, DEFAULT_TUNING)
    if device == "cpu":
        assert got is DEFAULT_TUNING
    else:
        assert got == ForceTuning(pairs="all", once_rows=DEFAULT_TUNING.once_rows)
    assert reproducible(device, ForceTuning(pairs="all")) == ForceTuning(pairs="all")
    assert reproducible(device).pairs == ("once" if device == "cpu" else "all")  # the device's default tuning


def _stirred_tank(dim: int, ddt: str, pairs: str, device, params: dict[str, str] | None = None, **tuning):
    """A tank whose fluid is jittered, stirred and compressed at random (every pair term non-zero), interacted once
    with ForceTuning ``pairs`` (and the other ForceTuning fields in ``tuning``); returns the simulation."""
    from solver_cases import tank_case

    from solver.passes import ForceTuning

    # ny = 9: in 3-D some fluid lies beyond 2h of every wall, so the DBC's DDT cancel leaves it its DDT
    cfg, ini = tank_case(dim=dim, nx=12, nz=8, ny=9, params={"DensityDT": ddt, "ViscoBoundFactor": "0.5",
                                                             **(params or {})})
    rng = np.random.default_rng(5)
    nb = cfg.particles.nfixed
    axes = np.array([1.0, float(dim == 3), 1.0])
    ini.pos[nb:] += rng.uniform(-0.3, 0.3, ini.pos[nb:].shape) * cfg.constants.dp * axes
    ini.vel[nb:] = (rng.normal(0.0, 0.3, ini.vel[nb:].shape) * axes).astype(np.float32)
    ini.rhop[nb:] *= (1.0 + rng.uniform(-0.01, 0.01, len(ini.rhop) - nb)).astype(np.float32)
    sim = Simulation(cfg, ini, device=device, tuning=ForceTuning(pairs=pairs, **tuning))
    sim.interact()
    return sim


def _fluid_cell_marks(sim) -> np.ndarray:
    """Whether each fluid particle's cell is marked as having a wall in reach (the pair-once pass's ``wall_cells``)."""
    cells = sim.cells
    bits = np.unpackbits(sim.wall_cells.numpy().view(np.uint8), bitorder="little")[:cells.nct]
    pos = sim.state.download("pos")[(sim.state.download("code") & 3) == 3]
    c = np.clip(np.floor((pos - cells.cmin) / cells.scell).astype(int), 0, np.array(cells.ncells) - 1)
    return bits[c[:, 0] + cells.ncells[0] * (c[:, 1] + cells.ncells[1] * c[:, 2])].astype(bool)


@pytest.mark.parametrize("dim", [2, 3])
def test_pairs_once_agrees_with_the_gather_pass(device, dim):
    """Each pair computed once, the partner's share added by atomics (ForceTuning.pairs "once"), gives the gather
    pass's interaction, with every row computed once and with only some (``once_rows`` "z", "outer": the others
    summed from both sides), and with each thread's candidates in its own order (``rotate``): acceleration and
    drho/dt of every particle (walls included: their continuity comes from the fluid's scatter) within 1e-5 of the largest value (float32 sums in another order, as the loop tests above);
    the DDT part alone (DDT on minus off, Molteni and Fourtakas, whose wall neighbours cancel it, and Fourtakas full,
    whose walls are skipped) within 1e-4 of its largest value (it is ~1 % of drho/dt here, so it carries more of
    the continuity sum's rounding); the viscous dt term's maximum, which the pair-once pass puts straight into the dt
    reduction, within 1e-6; the pass's near-wall flag is cleared from ``code`` again. Some fluid lies in cells with
    a wall in reach and some does not, so both ways of a partner's DDT summand are checked."""
    variants = [("all", "all", False), ("once", "all", False), ("once", "z", False), ("once", "outer", False),
                ("once", "all", True)]
    out = {}
    for pairs, rows, rotate in variants:
        for ddt in ("0", "1", "2", "3"):
            sim = _stirred_tank(dim, ddt, pairs, device, once_rows=rows, rotate=rotate)
            assert sim.pairs_once == (pairs == "once")
            if sim.pairs_once:  # both ways of a partner's DDT summand are taken (kept apart, or with its continuity)
                marks = _fluid_cell_marks(sim)
                assert marks.any() and not marks.all()
            order = np.argsort(sim.state.download("idp"))
            vdt = (float(sim.timestep.red.numpy()[2]) if sim.once_now
                   else float(sim.state.download("viscdt").max()))
            code = sim.state.download("code")
            out[pairs, rows, rotate, ddt] = sim.state.download("acerho")[order].astype(np.float64), vdt, code[order]
    for variant in variants[1:]:
        for ddt in ("0", "1", "2", "3"):
            (ref, vref, cref), (got, vgot, cgot) = out["all", "all", False, ddt], out[(*variant, ddt)]
            assert np.abs(ref[:, 2]).max() > 1.0 and vref > 0
            for k in range(4):
                err = np.abs(ref[:, k] - got[:, k]).max()
                assert err <= 1e-5 * max(np.abs(ref[:, k]).max(), 1e-3), (variant, ddt, k)
            assert abs(vgot - vref) <= 1e-6 * vref
            assert np.array_equal(cref, cgot)
            if ddt != "0":
                dref = ref[:, 3] - out["all", "all", False, "0"][0][:, 3]
                dgot = got[:, 3] - out[(*variant, "0")][0][:, 3]
                assert np.abs(dref).max() > 0
                assert np.abs(dref - dgot).max() <= 1e-4 * np.abs(dref).max(), (variant, ddt)


def test_once_row_masks():
    """The row sets of ForceTuning.once_rows: symmetric (a row and its mirror together), the own row only in "all",
    and which rows they hold (5 x 5 in 3-D, 5 in 2-D)."""
    from solver.passes_once import once_row_mask

    for dim, nrows in ((3, 25), (2, 5)):
        for rows in ("all", "z", "outer"):
            m = once_row_mask(rows, dim, 2)
            bits = [(m >> u) & 1 for u in range(nrows)]
            assert bits == bits[::-1], (dim, rows)
            assert bits[nrows // 2] == int(rows == "all")
        assert once_row_mask("all", dim, 2) == (1 << nrows) - 1
    assert bin(once_row_mask("z", 3, 2)).count("1") == 25 - 5  # every row but those of oz = 0
    assert bin(once_row_mask("outer", 3, 2)).count("1") == 25 - 1 - 4  # not the own row and its 4 side rows
    assert once_row_mask("z", 2, 2) == 0b11011 and once_row_mask("outer", 2, 2) == 0b10001


def test_pairs_once_falls_back_where_unsupported(device):
    """Options the pair-once pass does not implement (here laminar viscosity) keep the gather pass."""
    sim = _stirred_tank(2, "1", "once", device, {"ViscoTreatment": "3", "Visco": "1e-6"})
    assert not sim.pairs_once
