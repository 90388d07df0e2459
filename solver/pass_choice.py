"""Choosing between the gather pass and the pair-once pass by timing them in the run (``ForceTuning.pairs = "auto"``).

The two passes give the same interaction to float rounding (tests/unit/solver/test_passes.py), but which one is faster
depends on the card and on the flow. On an H100 the pair-once pass is bound by the L2's reductions: it is 18 % slower
than the gather pass over SPHERIC Test 2's first steps and 8 % faster in the splashed flow (docs/PERFORMANCE.md). On
an H200 it is 4 % slower and 18 % faster. So the run measures both from time to time and runs the faster one.

The run loop asks :meth:`PassChooser.mode` before every batch of steps and reports the batch's steps and wall time
(the batch ends with a synchronisation) to :meth:`PassChooser.report`. Every ``probe_every`` steps a probe runs batches
of at most ``probe_batch`` steps in both modes, alternating, until each mode has ``probe_steps`` timed steps. A
mode's first batch (graph capture, module load) and batches cut short by an output time are not timed. The faster
mode, by more than ``margin``, is kept until the next probe; a tie keeps the current one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: the two passes: every particle sums all its neighbours / each pair once (solver.passes_once)
GATHER, ONCE = "all", "once"


@dataclass
class Probe:
    """One probe's result: at step ``step`` the ms per step of each mode and the mode chosen."""

    step: int
    ms: dict[str, float]
    chosen: str


@dataclass
class PassChooser:
    """Which pass the next batch runs (see the module docstring)."""

    current: str = GATHER
    probe_every: int = 4000
    probe_steps: int = 96
    probe_batch: int = 32
    margin: float = 0.02
    probes: list[Probe] = field(default_factory=list)
    steps_in: dict[str, int] = field(default_factory=lambda: {GATHER: 0, ONCE: 0})
    _since_probe: int = 0
    _probing: bool = True  # the first probe runs at the start
    _timed: dict[str, list[float]] = field(default_factory=lambda: {GATHER: [0.0, 0.0], ONCE: [0.0, 0.0]})
    _warm: set[str] = field(default_factory=set)

    def mode(self) -> tuple[str, int | None]:
        """The mode of the next batch and a cap on its steps (None: no cap)."""
        if not self._probing:
            return self.current, None
        # the mode with fewer timed steps in this probe, the other one first
        other = ONCE if self.current == GATHER else GATHER
        pick = other if self._timed[other][0] <= self._timed[self.current][0] else self.current
        return pick, self.probe_batch

    def report(self, mode: str, steps: int, seconds: float, complete: bool, step: int) -> None:
        """A batch ran ``steps`` steps in ``seconds`` of wall time in ``mode``; ``complete``: it was not cut short by
        an output time or a stop; ``step``: the step count after it."""
        self.steps_in[mode] += steps
        if not self._probing:
            self._since_probe += steps
            if self._since_probe >= self.probe_every:
                self._probing = True
                self._timed = {GATHER: [0.0, 0.0], ONCE: [0.0, 0.0]}
            return
        if mode not in self._warm:
            self._warm.add(mode)  # its first batch captured the graph (and loaded the module)
            return
        if complete and steps > 0:
            self._timed[mode][0] += steps
            self._timed[mode][1] += seconds
        if min(self._timed[GATHER][0], self._timed[ONCE][0]) >= self.probe_steps:
            ms = {m: 1000.0 * t / n for m, (n, t) in self._timed.items()}
            other = ONCE if self.current == GATHER else GATHER
            if ms[other] < ms[self.current] * (1.0 - self.margin):
                self.current = other
            self.probes.append(Probe(step, ms, self.current))
            self._probing = False
            self._since_probe = 0

    def summary(self) -> str:
        """One line for Run.out: the steps each pass ran and the last probe's figures."""
        total = sum(self.steps_in.values())
        if not self.probes:
            return f"Force pass chosen by timing: no probe completed ({total:,} steps)"
        last = self.probes[-1]
        share = self.steps_in[ONCE] / total if total else 0.0
        return (f"Force pass chosen by timing: each pair once in {share:.1%} of {total:,} steps, "
                f"{len(self.probes)} probe{'s' if len(self.probes) != 1 else ''} every {self.probe_every:,} steps; "
                f"the last at step {last.step:,}: "
                f"gather {last.ms[GATHER]:.3f} ms, each pair once {last.ms[ONCE]:.3f} ms per step")
