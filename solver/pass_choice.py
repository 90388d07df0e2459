"""Choosing among the force passes by timing them in the run (``ForceTuning.pairs = "auto"``).

The passes give the same interaction to float rounding (tests/unit/solver/test_passes.py), but which one is faster
depends on the card and on the flow. On an H100 the pair-once pass is bound by the L2's reductions: it is 18 % slower
than the gather pass over SPHERIC Test 2's first steps and 8 % faster in the splashed flow (docs/PERFORMANCE.md). On
an H200 it is 4 % slower and 18 % faster. A split (pairs of some stencil rows once, ``ForceTuning.once_rows``) lies
between the two. So the run measures them from time to time and runs the fastest.

The run loop asks :meth:`PassChooser.mode` before every batch of steps and reports the batch's steps and wall time
(the batch ends with a synchronisation) to :meth:`PassChooser.report`. Every ``probe_every`` steps a probe runs batches
of at most ``probe_batch`` steps of each mode in turn, until each mode has ``probe_steps`` timed steps. A mode's first
batch (graph capture, module load) and batches cut short by an output time are not timed. The fastest mode, if it
beats the current one by more than ``margin``, is kept until the next probe. A probe that has not timed enough steps
after ``probe_every`` steps (e.g. with inlet zones, whose changing particle count has the step captured anew often)
is given up, and the current mode kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: the passes by name: every particle sums all its neighbours; each pair once (solver.passes_once); each pair of the
#: other z planes' rows once, the rest from both sides (ForceTuning.once_rows "z")
GATHER, ONCE, ONCE_Z = "all", "once", "once_z"


@dataclass
class Probe:
    """One probe's result: at step ``step`` the ms per step of each mode and the mode chosen."""

    step: int
    ms: dict[str, float]
    chosen: str


@dataclass
class PassChooser:
    """Which of ``modes`` the next batch runs (see the module docstring); the first mode runs until the first probe
    has chosen."""

    modes: tuple[str, ...] = (GATHER, ONCE)
    probe_every: int = 4000
    probe_steps: int = 96
    probe_batch: int = 32
    margin: float = 0.02
    probes: list[Probe] = field(default_factory=list)
    steps_in: dict[str, int] = field(default_factory=dict)
    current: str = ""
    #: probes given up (too few steps timed within probe_every steps)
    abandoned: int = 0
    _since_probe: int = 0
    _in_probe: int = 0  # steps run by the current probe
    _probing: bool = True  # the first probe runs at the start
    _timed: dict[str, list[float]] = field(default_factory=dict)
    _warm: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        if len(self.modes) < 2:
            raise ValueError(f"a pass chooser needs two modes or more, not {self.modes!r}")
        self.current = self.current or self.modes[0]
        self.steps_in = {m: 0 for m in self.modes}
        self._timed = {m: [0.0, 0.0] for m in self.modes}

    def mode(self) -> tuple[str, int | None]:
        """The mode of the next batch and a cap on its steps (None: no cap)."""
        if not self._probing:
            return self.current, None
        # the mode with the fewest timed steps in this probe (the first such in ``modes``)
        return min(self.modes, key=lambda m: self._timed[m][0]), self.probe_batch

    def report(self, mode: str, steps: int, seconds: float, complete: bool, step: int) -> None:
        """A batch ran ``steps`` steps in ``seconds`` of wall time in ``mode``; ``complete``: it was not cut short by
        an output time or a stop and captured no graph; ``step``: the step count after it."""
        self.steps_in[mode] += steps
        if not self._probing:
            self._since_probe += steps
            if self._since_probe >= self.probe_every:
                self._probing = True
                self._in_probe = 0
                self._timed = {m: [0.0, 0.0] for m in self.modes}
            return
        self._in_probe += steps
        if mode not in self._warm:
            self._warm.add(mode)  # its first batch captured the graph (and loaded the module)
            return
        if complete and steps > 0:
            self._timed[mode][0] += steps
            self._timed[mode][1] += seconds
        if min(n for n, _ in self._timed.values()) >= self.probe_steps:
            ms = {m: 1000.0 * t / n for m, (n, t) in self._timed.items()}
            best = min(self.modes, key=ms.__getitem__)
            if ms[best] < ms[self.current] * (1.0 - self.margin):
                self.current = best
            self.probes.append(Probe(step, ms, self.current))
            self._probing = False
            self._since_probe = 0
        elif self._in_probe >= self.probe_every:
            self.abandoned += 1
            self._probing = False
            self._since_probe = 0

    def summary(self) -> str:
        """One line for Run.out: the share of the steps each mode ran and the last probe's figures."""
        total = sum(self.steps_in.values())
        if not self.probes:
            return (f"Force pass chosen by timing: no probe completed ({total:,} steps, {self.abandoned} given up); "
                    f"{self.current} ran")
        last = self.probes[-1]
        shares = ", ".join(f"{m} {self.steps_in[m] / total:.1%}" for m in self.modes) if total else "-"
        figures = ", ".join(f"{m} {last.ms[m]:.3f}" for m in self.modes)
        return (f"Force pass chosen by timing: steps {shares} of {total:,}; {len(self.probes)} "
                f"probe{'s' if len(self.probes) != 1 else ''} every {self.probe_every:,} steps, the last at step "
                f"{last.step:,}: {figures} ms per step" + (f"; {self.abandoned} given up" if self.abandoned else ""))
