"""Array helpers shared by gencase, the solver and the post-processing tools."""

from __future__ import annotations

import numpy as np

__all__ = ["column_bounds"]


def column_bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of each column of an (N, k) array, (zeros, zeros) when N = 0.

    Column by column: numpy's axis-0 reduction of an (N, 3) array is ~4x slower (seconds at 10^8 particles).
    """
    a = np.asarray(points)
    if len(a) == 0:
        return np.zeros(a.shape[-1]), np.zeros(a.shape[-1])
    return (np.array([a[:, k].min() for k in range(a.shape[1])]),
            np.array([a[:, k].max() for k in range(a.shape[1])]))
