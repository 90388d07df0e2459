"""solver.launch.LaunchCache: a recorded launch relaunched with changed scalars gives what a fresh wp.launch gives,
and a changed array or dimension is never served by a stale record."""

from __future__ import annotations

import numpy as np
import warp as wp

from solver.launch import LaunchCache


@wp.kernel
def _axpb(x: wp.array(dtype=wp.float32), a: wp.float32, b: int, y: wp.array(dtype=wp.float32)):
    i = wp.tid()
    y[i] = a * x[i] + wp.float32(b)


def test_scalars_are_set_again_and_arrays_rerecord(device):
    cache = LaunchCache(device)
    x = wp.array(np.arange(8, dtype=np.float32), device=device)
    y = wp.zeros(8, dtype=wp.float32, device=device)
    for a, b in ((2.0, 1), (2.0, 5), (-0.5, 5), (np.float32(3.0), np.int64(-2))):
        cache.launch(_axpb, 8, [x, a, b, y])
        np.testing.assert_array_equal(y.numpy(), np.float32(a) * np.arange(8, dtype=np.float32) + np.float32(b))
    # another output array (same kernel, same dimension): the record must follow it, not write the old one
    y2 = wp.zeros(8, dtype=wp.float32, device=device)
    cache.launch(_axpb, 8, [x, 1.0, 0, y2])
    np.testing.assert_array_equal(y2.numpy(), np.arange(8, dtype=np.float32))
    np.testing.assert_array_equal(y.numpy(), 3.0 * np.arange(8, dtype=np.float32) - 2.0)
    # a shorter launch touches only its rows
    y2.zero_()
    cache.launch(_axpb, 3, [x, 1.0, 1, y2])
    np.testing.assert_array_equal(y2.numpy(), [1, 2, 3, 0, 0, 0, 0, 0])
    cache.clear()
    cache.launch(_axpb, 8, [x, 0.0, 7, y2])
    np.testing.assert_array_equal(y2.numpy(), np.full(8, 7.0, np.float32))
