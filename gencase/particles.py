"""ParticleSet: the generated particles as numpy arrays, in DualSPHysics id order, with their mk blocks.

DualSPHysics identifies a particle's type and mk only from its id (bi4-format.md B.8): ids run through the fixed
blocks, then moving, floating and fluid blocks, each block one mk. GenCase 5.4 orders blocks by type and then by mk,
and inside a block by x, then y, then z (checked on both reference Case.bi4 files: every block of both is sorted
that way). :func:`build_particles` reproduces that order from the drawn points.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from formats.arrays import column_bounds
from formats.casexml import FloatingData
from formats.errors import CaseError, where

if TYPE_CHECKING:  # definition.py imports this module
    from .definition import FloatingDef, InitialOp

__all__ = [
    "BOUND_TYPES",
    "FIXED",
    "FLOATING",
    "FLUID",
    "MOVING",
    "TYPE_NAMES",
    "Block",
    "MkConfig",
    "ParticleSet",
    "apply_initials",
    "build_particles",
    "floating_bodies",
]

FIXED, MOVING, FLOATING, FLUID = 0, 1, 2, 3
TYPE_NAMES = ("fixed", "moving", "floating", "fluid")
BOUND_TYPES = (FIXED, MOVING, FLOATING)


@dataclass(frozen=True)
class MkConfig:
    """``<mkconfig boundcount fluidcount>``: how many mkbound/mkfluid numbers exist and where global mks start."""

    boundcount: int = 240
    fluidcount: int = 9

    @property
    def mkfluidfirst(self) -> int:
        """Global mk of mkfluid 0."""
        return 1

    @property
    def mkboundfirst(self) -> int:
        """Global mk of mkbound 0 (fluidcount + 1)."""
        return self.fluidcount + 1


@dataclass(frozen=True)
class Block:
    """One mk block: ``count`` consecutive ids from ``begin``, all of one type and mk.

    Attributes:
        ptype: FIXED, MOVING, FLOATING or FLUID.
        mktype: the block's mkbound (boundary types) or mkfluid (fluid) number.
        mk: global mk (mktype + mkboundfirst or mkfluidfirst).
        begin, count: id range.
        refmotion: motion reference index of a moving block (its rank among moving blocks), else -1.
    """

    ptype: int
    mktype: int
    mk: int
    begin: int
    count: int
    refmotion: int = -1

    @property
    def type_name(self) -> str:
        """``fixed``, ``moving``, ``floating`` or ``fluid``."""
        return TYPE_NAMES[self.ptype]


@dataclass
class ParticleSet:
    """Particles in id order (structure of arrays).

    Attributes:
        pos: (N,3) float64 positions [m].
        ptype: (N,) uint8 type code 0 fixed, 1 moving, 2 floating, 3 fluid.
        mktype: (N,) int32 mkbound or mkfluid number.
        mk: (N,) int32 global mk.
        vel: (N,3) float32 initial velocity [m/s].
        rhop: (N,) float32 initial density [kg/m^3].
        blocks: the mk blocks in id order.
        mkconfig: the mk numbering.
        normals: (Nbound,3) float32 mDBC boundary normals or None.
        floatings: mkbound -> formats.casexml.FloatingData of each floating block.
    """

    pos: np.ndarray
    ptype: np.ndarray
    mktype: np.ndarray
    mk: np.ndarray
    vel: np.ndarray
    rhop: np.ndarray
    blocks: list[Block]
    mkconfig: MkConfig
    normals: np.ndarray | None = None
    floatings: dict[int, FloatingData] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def np(self) -> int:
        """Total number of particles."""
        return len(self.pos)

    @property
    def idp(self) -> np.ndarray:
        """(N,) uint32 ids 0..N-1 (the arrays are in id order)."""
        return np.arange(len(self.pos), dtype=np.uint32)

    def count(self, ptype: int) -> int:
        """Number of particles of one type."""
        return int(sum(b.count for b in self.blocks if b.ptype == ptype))

    @property
    def nbound(self) -> int:
        """Fixed + moving + floating particles."""
        return self.np - self.count(FLUID)

    @property
    def is_fluid(self) -> np.ndarray:
        """(N,) bool mask of fluid particles."""
        return self.ptype == FLUID

    def pos_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) minimum and maximum particle position (zeros when empty)."""
        return column_bounds(self.pos)

    def block_of_mk(self, mk: int) -> Block | None:
        """The block with a given global mk, if any."""
        return next((b for b in self.blocks if b.mk == mk), None)

    def select(self, ptype: int | None = None, mktype: int | None = None) -> np.ndarray:
        """(N,) bool mask of particles of a type and/or mk number (mkfluid for FLUID, mkbound otherwise)."""
        m = np.ones(len(self.pos), dtype=bool)
        if ptype is not None:
            m &= self.ptype == ptype
        if mktype is not None:
            m &= self.mktype == mktype
        return m


def build_particles(
    pos: np.ndarray,
    is_fluid: np.ndarray,
    mktype: np.ndarray,
    mkconfig: MkConfig,
    moving: Iterable[int] = (),
    floating: Iterable[int] = (),
    node_keys: np.ndarray | None = None,
) -> ParticleSet:
    """Order drawn points into DualSPHysics id order and split them into mk blocks.

    Args:
        pos: (N,3) float64 positions of the drawn particles [m] (any order).
        is_fluid: (N,) bool, True for fluid and False for boundary particles.
        mktype: (N,) integer mkfluid (fluid) or mkbound (boundary) number.
        mkconfig: ``<mkconfig>`` numbering.
        moving: mkbound numbers of moving bodies (``<motion>`` objects).
        floating: mkbound numbers of floating bodies (``<floatings>``).
        node_keys: optional (N,) int64 lattice keys ordered x, then y, then z fastest (gencase.lattice); sorting by
            them is faster than by three float coordinates and gives the same order.

    Raises:
        CaseError: an mk beyond ``<mkconfig>``'s counts, or an mkbound both moving and floating.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 3)
    is_fluid = np.asarray(is_fluid, dtype=bool).reshape(-1)
    mktype = np.asarray(mktype).astype(np.int64).reshape(-1)
    if not (len(pos) == len(is_fluid) == len(mktype)):
        raise ValueError(f"pos ({len(pos)}), is_fluid ({len(is_fluid)}) and mktype ({len(mktype)}) differ in length")
    moving_set, floating_set = set(int(m) for m in moving), set(int(m) for m in floating)
    both = moving_set & floating_set
    if both:
        raise CaseError(f"mkbound {sorted(both)} is both a moving (<motion>) and a floating (<floatings>) body")
    for fluid, limit, label in ((True, mkconfig.fluidcount, "mkfluid"), (False, mkconfig.boundcount, "mkbound")):
        sel = mktype[is_fluid == fluid]
        if len(sel) and (sel.min() < 0 or sel.max() >= limit):
            bad = int(sel.max() if sel.max() >= limit else sel.min())
            raise CaseError(f"{label} {bad} is outside 0..{limit - 1} allowed by <mkconfig "
                            f"{'fluidcount' if fluid else 'boundcount'}=\"{limit}\">")

    ptype = np.full(len(pos), FLUID, dtype=np.uint8)
    bound = ~is_fluid
    ptype[bound] = FIXED
    if moving_set:
        ptype[bound & np.isin(mktype, list(moving_set))] = MOVING
    if floating_set:
        ptype[bound & np.isin(mktype, list(floating_set))] = FLOATING
    mk = np.where(is_fluid, mktype + mkconfig.mkfluidfirst, mktype + mkconfig.mkboundfirst).astype(np.int32)

    if node_keys is not None:
        order = np.lexsort((np.asarray(node_keys, dtype=np.int64).reshape(-1), mk, ptype))
    else:
        order = np.lexsort((pos[:, 2], pos[:, 1], pos[:, 0], mk, ptype))
    pos, ptype, mktype, mk = pos[order], ptype[order], mktype[order].astype(np.int32), mk[order]

    blocks: list[Block] = []
    if len(pos):
        change = np.flatnonzero((np.diff(ptype.astype(np.int64)) != 0) | (np.diff(mk) != 0)) + 1
        starts = np.concatenate(([0], change))
        ends = np.concatenate((change, [len(pos)]))
        nmoving = 0
        for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
            t = int(ptype[s])
            ref = -1
            if t == MOVING:
                ref, nmoving = nmoving, nmoving + 1
            blocks.append(Block(t, int(mktype[s]), int(mk[s]), s, e - s, ref))
    n = len(pos)
    return ParticleSet(
        pos=pos, ptype=ptype, mktype=mktype, mk=mk, vel=np.zeros((n, 3), dtype=np.float32),
        rhop=np.zeros(n, dtype=np.float32), blocks=blocks, mkconfig=mkconfig,
    )


def blocks_by_type(blocks: Iterable[Block]) -> Mapping[int, list[Block]]:
    """Blocks grouped by type code (every type present as a key)."""
    out: dict[int, list[Block]] = {t: [] for t in (FIXED, MOVING, FLOATING, FLUID)}
    for b in blocks:
        out[b.ptype].append(b)
    return out


def apply_initials(pset: ParticleSet, ops: Iterable[InitialOp], stage: str) -> None:
    """Apply ``<initials>`` operations of one stage in file order.

    Stages: ``"move"`` (displacements, before the constants so that hswl sees final positions) and ``"state"``
    (``velocity`` and ``densityuniform``, after the density gradient so that they override it).

    Args:
        pset: particles, changed in place.
        ops: :class:`gencase.definition.InitialOp` entries.
        stage: ``"move"`` or ``"state"``.
    """
    for op in ops:
        kind = op.kind
        if (kind == "move") != (stage == "move"):
            continue
        sel = (pset.ptype == FLUID) if op.fluid else (pset.ptype != FLUID)
        sel &= np.isin(pset.mktype, np.asarray(op.mks, dtype=np.int64))
        sel &= np.all((pset.pos >= op.posmin) & (pset.pos <= op.posmax), axis=1)
        if kind == "move":
            pset.pos[sel] += op.value
        elif kind == "velocity" and op.profile:
            z = pset.pos[sel, 2]
            speed = np.zeros(len(z))
            for i, (zi, vi) in enumerate(op.profile):  # Lagrange polynomial through the profile points
                term = np.full(len(z), vi, dtype=np.float64)
                for j, (zj, _) in enumerate(op.profile):
                    if j != i:
                        term *= (z - zj) / (zi - zj)
                speed += term
            pset.vel[sel] = (speed[:, None] * np.asarray(op.value)[None, :]).astype(np.float32)
        elif kind == "velocity":
            pset.vel[sel] = np.asarray(op.value, dtype=np.float32)
        elif kind == "densityuniform":
            pset.rhop[sel] = np.float32(op.value[0])
        else:  # pragma: no cover - definition.py only builds the kinds above
            raise CaseError(f"<initials><{kind}> is not supported yet")


def floating_bodies(pset: ParticleSet, floatings: Mapping[int, FloatingDef], dp: float, data2d: bool,
                    src: str | None = None) -> dict[int, FloatingData]:
    """Body data of every floating block (``<particles><floating>`` of Case.xml), as GenCase derives it.

    massbody = rhopbody * count * dp^D unless given; masspart = massbody / count unless given; center = mean particle
    position unless given; inertia = the point-mass tensor sum(masspart * (|r|^2 E - r r^T)), r = x - center, unless
    given. The point-mass inertia matches GenCase's values reported for cubes (edge 1, dp 0.125: 0.208333 for
    massbody 1); the rhopbody rule is the documented meaning of rhopbody.

    Args:
        pset: the particles (floating blocks already typed).
        floatings: mkbound -> gencase.definition.FloatingDef.
        dp: lattice spacing [m]; data2d: 2-D case (volume per particle dp^2).
        src: the _Def.xml, for error messages.

    Returns:
        mkbound -> formats.casexml.FloatingData.

    Raises:
        CaseError: a floating mkbound without particles.
    """
    out: dict[int, FloatingData] = {}
    vol = dp * dp * (1.0 if data2d else dp)
    for mk, fd in floatings.items():
        block = next((b for b in pset.blocks if b.ptype == FLOATING and b.mktype == mk), None)
        if block is None:
            raise CaseError(f"{where(src, fd.line, 'floating')}no boundary particles with mkbound {mk} were drawn")
        pos = pset.pos[block.begin : block.begin + block.count]
        n = block.count
        massbody = fd.massbody if fd.massbody is not None else (fd.rhopbody or 0.0) * n * vol
        masspart = fd.masspart if fd.masspart is not None else massbody / n
        center = np.asarray(fd.center if fd.center is not None else pos.mean(axis=0), dtype=np.float64)
        if fd.inertia is not None:
            inertia = np.asarray(fd.inertia, dtype=np.float64)
        else:
            r = pos - center
            inertia = masspart * (np.eye(3) * np.einsum("ij,ij->", r, r) - r.T @ r)
        out[mk] = FloatingData(
            massbody=float(massbody), masspart=float(masspart), center=tuple(float(v) for v in center),
            inertia=tuple(tuple(float(v) for v in row) for row in inertia),
            translation_dof=fd.translation_dof, rotation_dof=fd.rotation_dof,
            linearvelini=fd.linearvelini, angularvelini=fd.angularvelini,
        )
    return out
