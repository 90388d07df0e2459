"""Deterministic stream compaction: rows that pass a test get the slots of a compact list in row order.

An atomic counter hands out slots in the order threads happen to reach it, which on CUDA changes from run to run:
a list built that way (the fluid near the inout zones, the zones' new buffer particles and their ids) puts the
same particles in a different order each run, the sums over it change in the last bits, and two runs of one case
are never bit-identical. Here a kernel writes a 0/1 flag per row, :func:`exclusive_slots` turns the flags into
slots (an exclusive prefix sum, ``wp.utils.array_scan``), and a second kernel writes row ``i`` to slot ``slot[i]``.
The slots are those a serial loop would give, the same on every run and device; Warp's CPU device runs threads in
row order, so there the lists are exactly the ones its atomic counter gave.
"""

from __future__ import annotations

import warp as wp


def exclusive_slots(flag: wp.array, slot: wp.array, n: int) -> None:
    """``slot[i] = flag[0] + ... + flag[i-1]`` for ``i < n`` (int32 arrays of length >= n; nothing when n = 0)."""
    if n > 0:
        wp.utils.array_scan(flag[:n], slot[:n], inclusive=False)

