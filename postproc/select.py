"""Particle selection masks for the -onlytype / -onlymk / -onlyid / -onlypos filters of the DualSPHysics tools."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from formats.errors import ConfigError
from postproc.reader import TYPE_CODES

if TYPE_CHECKING:
    from postproc.reader import Part

__all__ = ["box_mask", "particle_mask", "type_codes"]


def type_codes(types: Iterable[str]) -> np.ndarray:
    """Map type names (fixed, moving, floating, fluid; ``bound`` = the first three) to codes 0..3."""
    codes: set[int] = set()
    for t in types:
        t = t.lower()
        if t == "bound":
            codes.update((0, 1, 2))
        elif t == "all":
            codes.update((0, 1, 2, 3))
        elif t in TYPE_CODES:
            codes.add(TYPE_CODES[t])
        else:
            raise ConfigError(f"unknown particle type '{t}'; expected fixed, moving, floating, fluid or bound")
    return np.array(sorted(codes), dtype=np.uint8)


def box_mask(pos: np.ndarray, box: Sequence[float]) -> np.ndarray:
    """Return pos inside [xmin, ymin, zmin, xmax, ymax, zmax] (inclusive), as ``-onlypos`` does."""
    if len(box) != 6:
        raise ConfigError(f"-onlypos needs xmin:ymin:zmin:xmax:ymax:zmax, got {len(box)} values")
    lo = np.asarray(box[:3], dtype=np.float64)
    hi = np.asarray(box[3:], dtype=np.float64)
    if np.any(hi < lo):
        raise ConfigError(f"-onlypos: maximum {tuple(hi)} below minimum {tuple(lo)}")
    return np.all((pos >= lo) & (pos <= hi), axis=1)


def particle_mask(
    part: Part,
    types: Iterable[str] | None = None,
    mks: Iterable[int] | None = None,
    ids: Iterable[int] | None = None,
    box: Sequence[float] | None = None,
) -> np.ndarray | None:
    """Combine the filters (all must hold); None when no filter is set, so callers can skip the copy.

    Args:
        part: the PART to filter.
        types: type names to keep (None = all).
        mks: mk values to keep; ids: particle ids to keep (None = all).
        box: ``-onlypos`` limits.
    """
    mask = None

    def _and(m: np.ndarray) -> None:
        nonlocal mask
        mask = m if mask is None else (mask & m)

    if types is not None:
        tset = set(types)
        if tset != {"fixed", "moving", "floating", "fluid"} and "all" not in tset:
            _and(np.isin(part.ptype, type_codes(tset)))
    if mks is not None:
        _and(np.isin(part.mk, np.fromiter(mks, dtype=np.int64)))
    if ids is not None:
        _and(np.isin(part.idp, np.fromiter(ids, dtype=np.int64)))
    if box is not None:
        _and(box_mask(part.pos, box))
    return mask
