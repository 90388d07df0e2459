"""Checks at output times: excluded particles (recorded with their reason), boundary exclusion, NaN, MinFluidStop.

Particles are marked excluded on the device by the update kernels and sorted to the tail by the next cell sort, so
the valid ones stay contiguous; at a snapshot the tail ``[np, np + nexcluded)`` is copied to the host once, checked
and marked dead so that the following sort cuts it off (sph-core.md 9).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import warp as wp

from formats.errors import SimulationError

from .state import DEAD_BIT, TYPE_FLUID, code_out, code_type

# forward-only kernels: no adjoint code (compiles ~4x faster on the CPU backend)
wp.set_module_options({"enable_backward": False})

log = logging.getLogger(__name__)

MOTIVE_NAMES = {1: "position", 2: "density", 3: "movement"}


@dataclass
class Excluded:
    """Particles excluded since the previous snapshot (host numpy).

    Attributes:
        idp: (M,) uint32; pos: (M, 3) float64; vel: (M, 3) float32; rhop: (M,) float32;
        motive: (M,) uint8, 1 position, 2 density, 3 movement (DualSPHysics PartOut codes).
    """

    idp: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    motive: np.ndarray

    @classmethod
    def empty(cls) -> Excluded:
        """No particle."""
        return cls(np.zeros(0, np.uint32), np.zeros((0, 3)), np.zeros((0, 3), np.float32), np.zeros(0, np.float32),
                   np.zeros(0, np.uint8))

    def __len__(self) -> int:
        return len(self.idp)

    def counts(self) -> dict[str, int]:
        """Number per reason (position, density, movement)."""
        return {name: int(np.count_nonzero(self.motive == k)) for k, name in MOTIVE_NAMES.items()}


@wp.kernel
def mark_dead(code: wp.array(dtype=wp.uint32), start: int):
    """Flag rows [start, start + dim) as dead (reported) so the next sort drops them."""
    i = start + wp.tid()
    code[i] = code[i] | wp.uint32(DEAD_BIT)


def collect_excluded(state, np_valid: int, n_excluded: int) -> Excluded:
    """Copy the excluded tail to the host, raise if a boundary particle is in it, then mark it dead on the device.

    Raises:
        SimulationError: a fixed, moving or floating particle was excluded.
    """
    if n_excluded == 0:
        return Excluded.empty()
    a, b = np_valid, np_valid + n_excluded
    code = state.download("code", a, b)
    velrho = state.download("velrho", a, b)
    exc = Excluded(idp=state.download("idp", a, b), pos=state.download("pos", a, b),
                   vel=velrho[:, :3].astype(np.float32), rhop=velrho[:, 3].astype(np.float32), motive=code_out(code))
    bad = code_type(code) != TYPE_FLUID
    if bad.any():
        ids = exc.idp[bad][:10]
        raise SimulationError(f"{int(bad.sum())} boundary particle(s) excluded (idp {', '.join(map(str, ids))}); "
                              "the boundary must not leave the domain or blow up")
    wp.launch(mark_dead, dim=n_excluded, inputs=[state.code, a], device=state.device)
    return exc


def check_finite(time: float, pos: np.ndarray, vel: np.ndarray, rhop: np.ndarray) -> None:
    """Raise SimulationError when a valid particle has a NaN/inf position, velocity or density."""
    if np.isfinite(pos).all() and np.isfinite(vel).all() and np.isfinite(rhop).all():
        return  # the usual case, over the flat arrays: ~7x faster than the per-particle test (7 s at 230 M particles)
    bad = ~(np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1) & np.isfinite(rhop))
    if bad.any():
        raise SimulationError(f"t={time:.6g} s: {int(bad.sum())} particle(s) with NaN or infinite values")


def min_fluid_count(min_fluid_stop: float, nfluid_initial: int) -> int:
    """Fluid count below which the run stops (MinFluidStop rule of 5.4): floor(MinFluidStop * initial fluid)."""
    return int(np.floor(min_fluid_stop * nfluid_initial))


def warn_excluded(n_part: int, nfluid: int, thresholds_seen: set[float]) -> None:
    """Log the DualSPHysics-style warning when a part excludes more than 1, 2, 5, 10, 20, ... % of the fluid."""
    if nfluid <= 0 or n_part == 0:
        return
    frac = 100.0 * n_part / nfluid
    passed = [thr for thr in (1, 2, 5, 10, 20, 50) if frac > thr and thr not in thresholds_seen]
    if passed:
        thresholds_seen.update(passed)
        log.warning("%d fluid particles (%.3g %%) excluded in one part (more than %d %%)", n_part, frac, passed[-1])
