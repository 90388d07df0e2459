"""Device structure-of-arrays of the particle state: one table decides which arrays exist and what they cost.

The table :data:`FIELDS` lists every per-particle array (name, dtype, bytes per particle, the option that needs it,
whether it is carried through the cell sort). :class:`ParticleState` allocates exactly the rows whose ``needed_by``
is active for a run, with a capacity ``>= n`` so that inlet zones can append particles without reallocating, and
:func:`bytes_per_particle` reports the total (a unit test keeps the default layout under budget).

Particle ``code`` (uint32) bit fields, shared by every kernel and by the inlet/outlet zones:

====== ======= ==========================================================================================
bits   mask    meaning
====== ======= ==========================================================================================
0-1    0x3     type: 0 fixed, 1 moving, 2 floating, 3 fluid (DualSPHysics B.8 order)
2-3    0xC     excluded reason: 0 normal, 1 position (out of domain or NaN), 2 density (RhopOut), 3 movement
4      0x10    periodic copy (reserved: periodicity uses wrapped cell indices, no copies are made)
5      0x20    inactive: held in the arrays (sorted after the excluded ones) but not simulated, e.g. inlet buffers
6      0x40    dead: sorted to the tail and cut off at the next snapshot (an excluded particle once reported, or a
               buffer particle an inout zone deleted, which is never reported)
8-15   0xFF00  inlet/outlet zone: 0 none, else zone index + 1 (a neighbour, never moved by the integrator)
16-31          mk block index (position of the block in Case.xml ``<particles>``)
====== ======= ==========================================================================================

Memory: the interaction arrays (``posl``, ``acerho``, ``viscdt``), the sort buffers (``sortkey``, ``sortval``,
``scratch``) and the inout zones' list slots (``flag``, ``slot``, ``flag_code``) are never alive at the same time, so
they share one ``work`` block (:data:`WORK_VIEWS`); within the sort the keys die once the cell begin array is built,
before the gathers use the scratch. The Verlet layout costs 100 bytes
per particle of capacity (Symplectic 124).

Positions: ``pos`` is float64 (the integration state, DualSPHysics semantics); after every sort the interaction copy
``posl`` (float32 vec4) holds the position relative to the corner of the particle's cell (size >= 2h) in ``xyz`` and
the Tait pressure in ``w``, so a neighbour costs one 16-byte load and float rounding is relative to 2h, not to the
absolute coordinate (sph-core.md 8.4). Pair offsets are ``posl_a - posl_b - offset_cell * scell``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

#: six-component symmetric tensor (xx, xy, xz, yy, yz, zz) for the SPS stress tau/rho^2 and the strain rate
vec6 = wp.types.vector(length=6, dtype=wp.float32)

TYPE_FIXED = wp.constant(0)
TYPE_MOVING = wp.constant(1)
TYPE_FLOATING = wp.constant(2)
TYPE_FLUID = wp.constant(3)
TYPE_MASK = wp.constant(0x3)
OUT_SHIFT = wp.constant(2)
OUT_MASK = wp.constant(0xC)
OUT_NONE = wp.constant(0)
OUT_POS = wp.constant(1)
OUT_RHO = wp.constant(2)
OUT_MOV = wp.constant(3)
PERIODIC_BIT = wp.constant(0x10)
ZONE_SHIFT = wp.constant(8)
ZONE_MASK = wp.constant(0xFF00)
BLOCK_SHIFT = wp.constant(16)
INACTIVE_BIT = wp.constant(0x20)
DEAD_BIT = wp.constant(0x40)

#: device control block layout: ``ctl_i`` (int32) and ``ctl_f`` (float64) indices, shared by every kernel
CI_NP = wp.constant(0)  # valid particles (sorted: boundary, then fluid)
CI_NPB = wp.constant(1)  # valid boundary particles
CI_FROZEN = wp.constant(2)  # 1: the remaining launches of a batch are no-ops (output time, TimeMax or stop reached)
CI_NSTEP = wp.constant(3)  # steps done
CI_VCOUNT = wp.constant(4)  # Verlet counter
CI_EULER = wp.constant(5)  # 1: this Verlet step uses the Euler form
CI_NSUB = wp.constant(6)  # steps since the last snapshot
CI_NDTMIN = wp.constant(7)  # steps whose dt was raised to DtMin
CI_NAN = wp.constant(8)  # dt was NaN or infinite
CI_STOP = wp.constant(9)  # MinFluidStop / no fluid left
CI_SIZE = 12
CF_T = wp.constant(0)  # simulated time [s]
CF_DT = wp.constant(1)  # dt of the current step [s]
CF_TOUT = wp.constant(2)  # next output time [s]
CF_TMAX = wp.constant(3)  # TimeMax [s]
CF_DTSUM = wp.constant(4)  # sum of dt since the last snapshot
CF_DTLO = wp.constant(5)  # min dt since the last snapshot
CF_DTHI = wp.constant(6)  # max dt since the last snapshot
CF_DTP = wp.constant(7)  # Symplectic predictor dt estimate
CF_DTC = wp.constant(8)  # Symplectic corrector dt estimate
CF_SIZE = 10

#: option names that switch rows of the table on ("always" rows exist in every run)
OPTIONS = ("always", "verlet", "symplectic", "sps", "shifting")


@dataclass(frozen=True)
class Field:
    """One per-particle device array.

    Attributes:
        name: attribute name on :class:`ParticleState`.
        dtype: Warp dtype of one element.
        nbytes: bytes per particle (2 elements per particle for the radix-sort buffers).
        needed_by: option of :data:`OPTIONS` that needs the array.
        sorted: gathered into the new order at every cell sort (False: recomputed after the sort).
        doc: what it holds.
    """

    name: str
    dtype: object
    nbytes: int
    needed_by: str
    sorted: bool
    doc: str


FIELDS: tuple[Field, ...] = (
    Field("idp", wp.uint32, 4, "always", True, "particle id (Idp)"),
    Field("code", wp.uint32, 4, "always", True, "bit fields, see module docstring"),
    Field("pos", wp.vec3d, 24, "always", True, "position [m], float64 integration state"),
    Field("velrho", wp.vec4, 16, "always", True, "velocity [m/s] in xyz, density [kg/m^3] in w"),
    Field("work", wp.float32, 36, "always", False, "interaction arrays or sort buffers, see WORK_VIEWS"),
    Field("velrho_m1", wp.vec4, 16, "verlet", True, "Verlet velocity/density at step n-1"),
    Field("pos_pre", wp.vec3d, 24, "symplectic", True, "Symplectic position at step n"),
    Field("velrho_pre", wp.vec4, 16, "symplectic", True, "Symplectic velocity/density at step n"),
    Field("tau", vec6, 24, "sps", True, "SPS stress tau/rho^2 of the previous interaction"),
    Field("tau_new", vec6, 24, "sps", False, "SPS stress written by the current interaction"),
    Field("shift", wp.vec4, 16, "shifting", False, "shifting gradC xyz and divr w, then displacement xyz [m]"),
)


@dataclass(frozen=True)
class WorkView:
    """One array living inside the ``work`` block.

    The interaction arrays are written after a sort and consumed by the update before the next sort; the sort buffers
    live only inside the sort; the inout zones' list slots only between the update and their re-sort. So the groups
    share the same bytes (36 per particle instead of 84).

    Attributes:
        name: attribute name on :class:`ParticleState`.
        dtype: Warp dtype of one element.
        offset: byte offset per particle of capacity (the view starts at ``offset * capacity`` bytes).
        per_particle: elements per particle of capacity.
        phases: when it is alive: ``"interaction"`` (sort end -> update), ``"radix"`` (keys computed -> cell begin
            found), ``"gather"`` (the permutation applied to every sorted array), ``"zones"`` (the inout zones'
            bookkeeping after the update, before their re-sort).
        doc: what it holds.
    """

    name: str
    dtype: object
    offset: int
    per_particle: int
    phases: tuple[str, ...]
    doc: str

    @property
    def nbytes(self) -> int:
        """Bytes per particle of capacity."""
        return wp.types.type_size_in_bytes(self.dtype) * self.per_particle


WORK_VIEWS: tuple[WorkView, ...] = (
    WorkView("posl", wp.vec4, 0, 1, ("interaction",), "cell-local position [m] in xyz, pressure [Pa] in w"),
    WorkView("acerho", wp.vec4, 16, 1, ("interaction",), "interaction acceleration (no gravity) xyz, drho/dt in w"),
    WorkView("viscdt", wp.float32, 32, 1, ("interaction",), "max_b (v_ab.r_ab)/(r^2+eta2), >= 0 [1/s]"),
    WorkView("sortval", wp.int32, 0, 2, ("radix", "gather"), "sort permutation (2 per particle: radix-sort buffer)"),
    WorkView("sortkey", wp.int32, 8, 2, ("radix",), "cell sort key (2 per particle: radix-sort buffer); dead once "
             "the cell begin array is built, the passes take a particle's cell from its position"),
    WorkView("scratch", wp.vec3d, 8, 1, ("gather",), "gather buffer of the sort, viewed per dtype (<= 24 bytes)"),
    WorkView("flag", wp.int32, 0, 1, ("zones",), "1 where a row joins a compact list of the inout zones (between "
             "the update and the zones' re-sort; solver.compaction)"),
    WorkView("slot", wp.int32, 4, 1, ("zones",), "the row's slot in that list: exclusive prefix sum of flag"),
    WorkView("flag_code", wp.uint32, 8, 1, ("zones",), "code of a flagged row before the zones reclassified it"),
)
_SCRATCH = next(v for v in WORK_VIEWS if v.name == "scratch")


def active_fields(options: set[str] | frozenset[str]) -> tuple[Field, ...]:
    """Return the table rows a run with ``options`` (subset of :data:`OPTIONS`) allocates."""
    unknown = set(options) - set(OPTIONS)
    if unknown:
        raise ValueError(f"unknown state options {sorted(unknown)}; expected a subset of {OPTIONS}")
    return tuple(f for f in FIELDS if f.needed_by == "always" or f.needed_by in options)


def bytes_per_particle(options: set[str] | frozenset[str]) -> int:
    """Device bytes per particle of capacity for a run with ``options`` (cell arrays not included)."""
    return sum(f.nbytes for f in active_fields(options))


_MAX_LENGTH = 2**31 - 1  # Warp array dimensions are signed 32-bit
_WORK_ELEMENT = 16  # bytes: the work block is raw bytes seen only through WORK_VIEWS, allocated as vec4


def _allocation(f: Field, capacity: int) -> tuple[object, int]:
    """Element dtype and length of table row ``f`` for ``capacity`` particles.

    The ``work`` block is allocated in 16-byte elements so that its length stays below 2**31 up to ~950 M particles
    (in float32 elements it overflowed at ~600 M).
    """
    if f.name == "work":
        return wp.vec4, -(-capacity * f.nbytes // _WORK_ELEMENT)
    return f.dtype, capacity


def max_capacity(options: set[str] | frozenset[str]) -> int:
    """Largest capacity whose every array and work view has fewer than 2**31 elements."""
    per_particle = [f.nbytes / _WORK_ELEMENT if f.name == "work" else 1 for f in active_fields(options)]
    per_particle += [v.per_particle for v in WORK_VIEWS]
    return int(_MAX_LENGTH // max(per_particle))


def fit_problem(capacity: int, options: set[str] | frozenset[str], ncells_keys: int, free_bytes: int,
                device_name: str) -> str | None:
    """Why a run of ``capacity`` particles cannot be allocated on a device with ``free_bytes`` free, or None.

    The need counted is what is surely allocated (the state table and the 4-byte cell begin array); the radix sort's
    temporary storage and Warp's own buffers come on top (under 1 byte per particle on an H100, docs/PERFORMANCE.md),
    so a run refused here could never run, while one that passes may still find the memory short.
    ``free_bytes`` 0 means unknown.
    """
    limit = max_capacity(options)
    if capacity > limit:
        return (f"{capacity:,} particles exceed the {limit:,} a Warp array can index (lengths below 2**31 "
                f"elements); use a coarser dp")
    need = capacity * bytes_per_particle(options) + 4 * int(ncells_keys)
    if free_bytes > 0 and need > free_bytes:
        return (f"the case needs at least {need / 1e9:.2f} GB of device memory ({capacity:,} particles x "
                f"{bytes_per_particle(options)} bytes + the cell array), {device_name} has {free_bytes / 1e9:.2f} GB "
                f"free; use a coarser dp, a larger card or -cpu")
    return None


def make_code(ptype: np.ndarray, block: np.ndarray | None = None, zone: np.ndarray | None = None) -> np.ndarray:
    """Build ``code`` values on the host from particle type (0..3), optional mk block index and inout zone (0 none)."""
    code = np.asarray(ptype, dtype=np.uint32) & TYPE_MASK
    if block is not None:
        code |= np.asarray(block, dtype=np.uint32) << BLOCK_SHIFT
    if zone is not None:
        code |= (np.asarray(zone, dtype=np.uint32) & 0xFF) << ZONE_SHIFT
    return code


def code_type(code: np.ndarray) -> np.ndarray:
    """Particle type (0..3) of host ``code`` values."""
    return (np.asarray(code, dtype=np.uint32) & TYPE_MASK).astype(np.uint8)


def code_out(code: np.ndarray) -> np.ndarray:
    """Excluded reason (0 none, 1 position, 2 density, 3 movement) of host ``code`` values."""
    return ((np.asarray(code, dtype=np.uint32) & OUT_MASK) >> OUT_SHIFT).astype(np.uint8)


class ParticleState:
    """The device arrays of one run, allocated from the table for the active options.

    Attributes:
        n: number of particles held (valid ones first in sort order, then excluded ones awaiting the next snapshot).
        capacity: allocated length of every array (``>= n``; inlets append up to it).
        device: Warp device.
        options: active table options.
    """

    def __init__(self, capacity: int, options: set[str] | frozenset[str], device: str = "cpu") -> None:
        self.device = wp.get_device(device)
        self.options = frozenset(options) | {"always"}
        self.capacity = int(max(capacity, 1))
        self.n = 0
        self.fields = active_fields(self.options)
        problem = fit_problem(self.capacity, self.options, 0, 0, str(self.device))  # free memory: Simulation checks
        if problem:
            raise ValueError(problem)
        for f in self.fields:
            dtype, length = _allocation(f, self.capacity)
            setattr(self, f.name, wp.zeros(length, dtype=dtype, device=self.device))
        for v in WORK_VIEWS:
            setattr(self, v.name, self._work_view(v.offset, v.dtype, self.capacity * v.per_particle))
        self._views: dict[object, wp.array] = {}

    def _work_view(self, offset: int, dtype: object, length: int) -> wp.array:
        """An array of ``dtype`` over the ``work`` block from byte ``offset * capacity`` (no copy, not owning)."""
        return wp.array(ptr=self.work.ptr + offset * self.capacity, dtype=dtype, shape=(length,), device=self.device)

    @property
    def bytes_per_particle(self) -> int:
        """Bytes per particle of the allocated table rows."""
        return sum(f.nbytes for f in self.fields)

    def has(self, name: str) -> bool:
        """Whether the array ``name`` is allocated in this run (a table row or a view of the work block)."""
        return any(f.name == name for f in self.fields) or any(v.name == name for v in WORK_VIEWS)

    def sorted_fields(self) -> tuple[Field, ...]:
        """Rows carried through the cell sort (gathered into the new order)."""
        return tuple(f for f in self.fields if f.sorted)

    def scratch_view(self, dtype: object) -> wp.array:
        """The sort scratch buffer seen as an array of ``dtype`` (element size <= 24 bytes), capacity long."""
        if dtype not in self._views:
            size = wp.types.type_size_in_bytes(dtype)
            if size > _SCRATCH.nbytes:
                raise ValueError(f"scratch view of {dtype} ({size} bytes) exceeds the {_SCRATCH.nbytes}-byte scratch row")
            self._views[dtype] = self._work_view(_SCRATCH.offset, dtype, self.capacity)
        return self._views[dtype]

    def upload(self, name: str, values: np.ndarray, start: int = 0) -> None:
        """Copy host ``values`` into rows ``[start, start+len)`` of array ``name`` (setup and inlet use only)."""
        arr = getattr(self, name)
        src = wp.array(np.ascontiguousarray(values), dtype=arr.dtype, device="cpu")
        wp.copy(arr, src, dest_offset=start, src_offset=0, count=len(values))

    def download(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Host numpy copy of rows ``[start, stop)`` of array ``name`` (output times only)."""
        stop = self.n if stop is None else stop
        rows = getattr(self, name)[start:stop].numpy()
        # from a GPU, numpy() is already a fresh host copy; on the CPU device it is a view of the state
        return rows.copy() if self.device.is_cpu else rows
