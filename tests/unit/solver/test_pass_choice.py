"""ForceTuning.pairs "auto": the chooser's probes (solver.pass_choice) and a run that switches between the passes."""

from __future__ import annotations

import numpy as np
import pytest
from solver_cases import tank_case


from solver.pass_choice import GATHER, ONCE, ONCE_Z, PassChooser
from solver.passes import ForceTuning
from solver.run import Simulation


def _drive(ch: PassChooser, ms: dict[str, float], steps: int, batch: int = 8, step: int = 0) -> int:
    """Feed the chooser ``steps`` steps in batches, each mode taking ``ms`` per step; returns the step count."""
    done = 0
    while done < steps:
        mode, cap = ch.mode()
        n = min(batch, cap or batch)
        done += n
        ch.report(mode, n, n * ms[mode] / 1000.0, complete=True, step=step + done)
    return step + done


def test_chooser_probes_every_pass_and_keeps_the_fastest():
    """The first probe times every mode (the first batch of each untimed) and keeps the fastest, if it beats the
    current one by more than the margin; the next probe comes after probe_every steps and switches again when the
    flow changes; a tie keeps the current mode."""
    ch = PassChooser((GATHER, ONCE, ONCE_Z), probe_every=100, probe_steps=16, probe_batch=4, margin=0.02)
    assert ch.current == GATHER and ch.mode() == (GATHER, 4)
    ms = {GATHER: 5.0, ONCE: 4.5, ONCE_Z: 4.0}
    step = _drive(ch, ms, 3 * 20 + 4)
    assert ch.current == ONCE_Z and len(ch.probes) == 1
    assert ch.probes[0].ms == pytest.approx(ms) and ch.probes[0].chosen == ONCE_Z
    assert ch.mode() == (ONCE_Z, None)  # no probe until probe_every steps have run
    step = _drive(ch, ms, 96, step=step)
    assert len(ch.probes) == 1
    step = _drive(ch, {GATHER: 3.0, ONCE: 4.0, ONCE_Z: 3.5}, 8 + 3 * 16, step=step)  # the flow changed
    assert len(ch.probes) == 2 and ch.current == GATHER
    step = _drive(ch, {GATHER: 3.0, ONCE: 2.97, ONCE_Z: 3.5}, 104 + 3 * 16, step=step)  # within the margin
    assert len(ch.probes) == 3 and ch.current == GATHER
    assert sum(ch.steps_in.values()) == step
    assert "3 probes" in ch.summary() and "once_z" in ch.summary()
    with pytest.raises(ValueError, match="two modes"):
        PassChooser((GATHER,))


def test_chooser_ignores_cut_batches():
    """A batch cut short by an output time (or one that captured a graph) is not timed: a probe of such batches does
    not end until probe_every steps have run, and is then given up, keeping the current mode."""
    ch = PassChooser((GATHER, ONCE), probe_every=100, probe_steps=8, probe_batch=4)
    for _ in range(20):
        mode, cap = ch.mode()
        ch.report(mode, cap, 1.0, complete=False, step=0)
    assert not ch.probes and ch.mode()[1] == 4
    for _ in range(5):
        mode, cap = ch.mode()
        ch.report(mode, cap, 1.0, complete=False, step=0)
    assert not ch.probes and ch.abandoned == 1 and ch.mode() == (GATHER, None)
    assert "no probe completed" in ch.summary() and "1 given up" in ch.summary()


def test_auto_run_switches_passes_and_matches_the_gather_pass(device):
    """A run with pairs "auto" and a chooser that probes every few steps runs all three passes (gather, each pair
    once, the split; each with its own recorded step), and ends where the gather pass's run ends: positions within
    1e-6 of the tank's size after ~60 steps (float32 sums in another order; the still tank does not amplify them),
    the same step count."""
    params = {"DensityDT": "1", "TimeOut": "0.002", "TimeMax": "0.012"}
    runs = {}
    for pairs in ("all", "auto"):
        cfg, ini = tank_case(dim=2, nx=12, nz=8, params=params)
        sim = Simulation(cfg, ini, device=device, tuning=ForceTuning(pairs=pairs, once_rows="all"))
        if pairs == "auto":
            assert sim.chooser is not None and sim.chooser.modes == (GATHER, ONCE, ONCE_Z) == tuple(sorted(sim.passes))
            sim.chooser = PassChooser(sim.chooser.modes, probe_every=6, probe_steps=2, probe_batch=1, margin=0.0)
        parts = []
        sim.run(parts.append)
        runs[pairs] = sim, parts[-1]
    sim, last = runs["auto"]
    ref = runs["all"][1]
    assert min(sim.chooser.steps_in.values()) > 0 and sim.chooser.probes
    assert set(sim._step_records) == {GATHER, ONCE, ONCE_Z}
    assert last.step == ref.step > 40
    order, order_ref = np.argsort(last.idp), np.argsort(ref.idp)
    assert np.abs(last.pos[order] - ref.pos[order_ref]).max() < 1e-6 * 0.3
    assert np.abs(last.rhop[order] - ref.rhop[order_ref]).max() < 1e-3


def test_auto_with_the_default_split_times_it_against_the_gather_pass(device):
    """With the default ``once_rows`` "z" the pair-once pass is already the split: auto builds it and the gather
    pass only (no third pass)."""
    cfg, ini = tank_case(dim=2, nx=8, nz=6)
    sim = Simulation(cfg, ini, device=device, tuning=ForceTuning(pairs="auto"))
    assert sim.tuning.once_rows == "z" and tuple(sorted(sim.passes)) == (GATHER, ONCE) == sim.chooser.modes
