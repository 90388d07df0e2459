"""Launch recorder: a step is launched once while recording, then replayed from pre-packed commands.

Packing the arguments of a ``wp.launch`` costs ~40 us of Python per kernel; a step has ~13 launches, which dominates
small cases on the CPU device. ``Launcher.record`` runs a step body in recording mode (``wp.launch(...,
record_cmd=True)`` plus closures for the non-kernel operations: radix sort, copies); ``replay`` calls them in order.
On CUDA a recorded step can be captured into a graph as well. Records stay valid as long as no array is reallocated,
the particle count ``n`` does not change and no parameter struct is refilled; the owner re-records otherwise.

``LaunchCache`` serves launches made one by one between host decisions (the inout zones' per-step bookkeeping): each
kernel is recorded on first use and relaunched with only its changed scalar arguments set again.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
import warp as wp

_SCALARS = (bool, int, float, np.number)


class Launcher:
    """Launch kernels now, or record them for replay."""

    def __init__(self, device: Any) -> None:
        self.device = wp.get_device(device)
        self._rec: list[Callable[[], Any]] | None = None

    @property
    def recording(self) -> bool:
        """Whether launches are being recorded instead of run."""
        return self._rec is not None

    def launch(self, kernel: Any, dim: int, inputs: list) -> None:
        """``wp.launch`` on the launcher's device, or record it."""
        if self._rec is not None:
            cmd = wp.launch(kernel, dim=dim, inputs=inputs, device=self.device, record_cmd=True)
            self._rec.append(cmd.launch)
        else:
            wp.launch(kernel, dim=dim, inputs=inputs, device=self.device)

    def call(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        """Run a non-kernel device operation (radix sort, copy) now, or record it."""
        if self._rec is not None:
            self._rec.append(partial(fn, *args, **kwargs))
        else:
            fn(*args, **kwargs)

    def record(self, body: Callable[[], None]) -> list[Callable[[], Any]]:
        """Run ``body`` in recording mode and return its operations (nothing is executed)."""
        self._rec = []
        try:
            body()
            return self._rec
        finally:
            self._rec = None


def replay(ops: list[Callable[[], Any]]) -> None:
    """Execute recorded operations in order."""
    for op in ops:
        op()


class LaunchCache:
    """Kernel launches recorded on first use (``wp.launch(record_cmd=True)``) and relaunched with only their changed
    scalar arguments set again (``Launch.set_param_at_index``).

    For hooks that launch the same few kernels every step between host decisions (the inout zones), where packing
    every argument anew costs ~40 us of Python per launch. A launch is recorded again when its dimension or the
    identity of any non-scalar argument (array, struct, vector value) changes. A struct whose array fields are
    reassigned keeps its identity: its owner calls :meth:`clear` then.
    """

    def __init__(self, device: Any) -> None:
        self.device = wp.get_device(device)
        self._cmds: dict[Any, tuple[tuple, list, Any]] = {}

    def launch(self, kernel: Any, dim: int, inputs: list) -> None:
        """Launch ``kernel`` over ``dim`` threads with ``inputs`` (as ``wp.launch`` on the cache's device)."""
        key = (dim, *(id(a) for a in inputs if not isinstance(a, _SCALARS)))
        rec = self._cmds.get(kernel)
        if rec is None or rec[0] != key:
            cmd = wp.launch(kernel, dim=dim, inputs=inputs, device=self.device, record_cmd=True)
            # the inputs are kept: an argument freed while its record lives could hand its id() to a new array
            self._cmds[kernel] = (key, list(inputs), cmd)
        else:
            _, old, cmd = rec
            for i, a in enumerate(inputs):
                if isinstance(a, _SCALARS) and a != old[i]:
                    cmd.set_param_at_index(i, a)
                    old[i] = a
        cmd.launch()

    def clear(self) -> None:
        """Forget every recorded launch."""
        self._cmds.clear()
