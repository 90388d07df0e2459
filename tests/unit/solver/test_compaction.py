"""Deterministic stream compaction (solver.compaction): slots in row order, on every device and run."""

from __future__ import annotations

import numpy as np
import warp as wp

from solver.compaction import exclusive_slots


@wp.kernel
def _scatter_rows(flag: wp.array(dtype=wp.int32), slot: wp.array(dtype=wp.int32), out: wp.array(dtype=wp.int32)):
    i = wp.tid()
    if flag[i] != 0:
        out[slot[i]] = i


def test_slots_follow_row_order(device):
    """Random flags over 300,000 rows (enough blocks for an atomic counter to reorder them on CUDA): every flagged row
    lands at its rank among the flagged rows, so the compact list is np.flatnonzero(flags), exactly, twice."""
    rng = np.random.default_rng(7)
    flags = (rng.random(300_000) < 0.3).astype(np.int32)
    want = np.flatnonzero(flags).astype(np.int32)
    for _ in range(2):
        flag = wp.array(flags, dtype=wp.int32, device=device)
        slot = wp.zeros(len(flags), dtype=wp.int32, device=device)
        out = wp.full(len(want), -1, dtype=wp.int32, device=device)
        exclusive_slots(flag, slot, len(flags))
        wp.launch(_scatter_rows, dim=len(flags), inputs=[flag, slot, out], device=device)
        np.testing.assert_array_equal(out.numpy(), want)
        np.testing.assert_array_equal(slot.numpy(), np.concatenate([[0], np.cumsum(flags)[:-1]]))


def test_no_rows_is_a_no_op(device):
    flag = wp.zeros(4, dtype=wp.int32, device=device)
    slot = wp.full(4, 9, dtype=wp.int32, device=device)
    exclusive_slots(flag, slot, 0)
    assert slot.numpy().tolist() == [9, 9, 9, 9]
