"""Sparse occupancy of the lattice: packed node key -> (kind, mk), overwritten command after command.

A dense grid of the drawing domain is too big for large cases (a 100 M-node domain with 5 M particles), so only the
nodes that hold a particle are stored, as three parallel numpy arrays sorted by key. Every drawing command hands a
sorted set of keys to :meth:`NodeMap.assign`, which overwrites the nodes already present and inserts the new ones
in one O(N + M) merge (``searchsorted``, then one mask of the new slots for all three arrays); ``setmkvoid``
drawing removes nodes. Later draws therefore overwrite earlier ones, as GenCase does (case-xml.md 4.1).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BOUND", "FLUID", "KIND_NAMES", "VOID", "NodeMap"]

VOID = 0
BOUND = 1
FLUID = 2
KIND_NAMES = {VOID: "void", BOUND: "bound", FLUID: "fluid"}


class NodeMap:
    """Sorted unique int64 keys with a kind (int8: BOUND or FLUID) and an mk (int32) per key."""

    def __init__(self) -> None:
        self.keys = np.empty(0, dtype=np.int64)
        self.kind = np.empty(0, dtype=np.int8)
        self.mk = np.empty(0, dtype=np.int32)

    def __len__(self) -> int:
        return int(self.keys.size)

    def copy(self) -> NodeMap:
        """An independent copy (for state save/load and tests)."""
        out = NodeMap()
        out.keys, out.kind, out.mk = self.keys.copy(), self.kind.copy(), self.mk.copy()
        return out

    def find(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions of ``keys`` in the map and a mask of those present."""
        keys = np.asarray(keys, dtype=np.int64)
        pos = np.searchsorted(self.keys, keys)
        if self.keys.size == 0:
            return pos, np.zeros(keys.shape, dtype=bool)
        found = self.keys[np.minimum(pos, self.keys.size - 1)] == keys
        found &= pos < self.keys.size
        return pos, found

    def state_of(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kind int8, mk int32) of each key; void nodes give kind VOID and mk -1."""
        pos, found = self.find(keys)
        kind = np.zeros(np.shape(keys), dtype=np.int8)
        mk = np.full(np.shape(keys), -1, dtype=np.int32)
        kind[found] = self.kind[pos[found]]
        mk[found] = self.mk[pos[found]]
        return kind, mk

    def assign(self, keys: np.ndarray, kind: int, mk: int) -> None:
        """Give every node of ``keys`` (sorted, unique int64) the kind and mk; kind VOID empties them."""
        keys = np.asarray(keys, dtype=np.int64)
        if keys.size == 0:
            return
        if self.keys.size == 0:
            if kind != VOID:
                self.keys = keys.copy()
                self.kind = np.full(keys.size, kind, dtype=np.int8)
                self.mk = np.full(keys.size, mk, dtype=np.int32)
            return
        pos, found = self.find(keys)
        if kind == VOID:
            if found.any():
                keep = np.ones(self.keys.size, dtype=bool)
                keep[pos[found]] = False
                self.keys, self.kind, self.mk = self.keys[keep], self.kind[keep], self.mk[keep]
            return
        hit = pos[found]
        self.kind[hit] = kind
        self.mk[hit] = mk
        new = ~found
        if new.any():
            # merge: new key i goes before the old key at pos[i]; its place in the result is pos + (new keys before)
            at = pos[new]
            total = self.keys.size + at.size
            slot = np.zeros(total, dtype=bool)
            slot[at + np.arange(at.size)] = True
            old = ~slot
            merged_keys = np.empty(total, dtype=np.int64)
            merged_keys[slot], merged_keys[old] = keys[new], self.keys
            merged_kind = np.full(total, kind, dtype=np.int8)
            merged_kind[old] = self.kind
            merged_mk = np.full(total, mk, dtype=np.int32)
            merged_mk[old] = self.mk
            self.keys, self.kind, self.mk = merged_keys, merged_kind, merged_mk

    def select(self, kind: int | None = None, mk: int | None = None) -> np.ndarray:
        """Mask of stored nodes of a kind (and mk, when given)."""
        m = np.ones(self.keys.size, dtype=bool)
        if kind is not None:
            m &= self.kind == kind
        if mk is not None:
            m &= self.mk == mk
        return m

    def clear(self) -> None:
        """Remove every node."""
        self.__init__()
