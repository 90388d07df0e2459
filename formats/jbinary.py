"""Read and write the DualSPHysics JBinaryData container (.bi4, .ibi4, .obi4), byte-compatible with DualSPHysics 5.4.

The container is a tree of items (values, arrays, child items) behind a 64-byte header; see
``bi4-format.md`` Part A. This module knows no particle semantics (that is :mod:`formats.partdata`).
Arrays are numpy arrays, converted with ``np.frombuffer``/``tobytes`` only, so a multi-megabyte file is
parsed in milliseconds. The reader is strict: anything DualSPHysics would never write (bad codes, wrong
sizes, duplicate names, non-0/1 booleans, trailing bytes, bool arrays, big-endian files) raises
:class:`~formats.errors.CorruptFileError` naming the file, the byte offset and what was expected.
"""

from __future__ import annotations

import contextlib
import math
import mmap
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .atomic import atomic_write
from .errors import CorruptFileError, FormatError, ReadError, WriteError, reading

__all__ = [
    "DEFAULT_FMTDOUBLE",
    "DEFAULT_FMTFLOAT",
    "HEADER_SIZE",
    "SI64_THRESHOLD",
    "Array",
    "ContentError",
    "FileHeader",
    "Item",
    "JType",
    "Value",
    "append",
    "from_bytes",
    "list_from_bytes",
    "read",
    "read_header",
    "read_list",
    "to_bytes",
    "tree_size",
    "write",
]

HEADER_SIZE = 64
#: DualSPHysics writes 64-bit counts only when the 32-bit serialized tree (no header) reaches this size (A.10)
SI64_THRESHOLD = 4_228_102_018
DEFAULT_FMTFLOAT = "%.7E"
DEFAULT_FMTDOUBLE = "%.15E"
_TITLE = b"#FileJBD "
_TITLE_LEN = 58
_CODE_ITEM = b"\nITEM\n"
_CODE_VALUES = b"\nVALUES"
_CODE_ARRAY = b"\nARRAY"
_MAX_VALUE_NAME = 120
_MAX_DEF = 1024  # DualSPHysics' definition buffer
_MMAP_MIN = 1 << 20  # files from 1 MiB on are memory-mapped
_MAX_DEPTH = 200  # nesting guard against hostile files (DualSPHysics files nest 2 levels)
_U32_LIMIT = 0xFFFFFFFF  # lengths/counts must be < 2^32-1
_MISSING: Any = object()


class JType(IntEnum):
    """JBinaryData type codes (A.3)."""

    NULL = 0
    TEXT = 1
    BOOL = 2
    CHAR = 3
    UCHAR = 4
    SHORT = 5
    USHORT = 6
    INT = 7
    UINT = 8
    LLONG = 9
    ULLONG = 10
    FLOAT = 11
    DOUBLE = 12
    INT3 = 20
    UINT3 = 21
    FLOAT3 = 22
    DOUBLE3 = 23

    @property
    def label(self) -> str:
        """The DualSPHysics spelling (``uint``, ``double3``, ...), for messages."""
        return self.name.lower()

    @property
    def is_triple(self) -> bool:
        """True for int3/uint3/float3/double3."""
        return self in _TRIPLE_BASE

    @property
    def dtype(self) -> np.dtype:
        """Little-endian numpy dtype of one component (of one element for scalar types)."""
        try:
            return _DTYPES[self]
        except KeyError:
            raise ContentError(f"type {self.label} has no numpy dtype") from None

    @property
    def size(self) -> int:
        """Bytes of one value payload / one array element (text: variable, returns 0)."""
        if self is JType.TEXT:
            return 0
        if self is JType.BOOL:
            return 4
        n = _DTYPES[self].itemsize
        return 3 * n if self.is_triple else n


_DTYPES: dict[JType, np.dtype] = {
    JType.CHAR: np.dtype("<i1"),
    JType.UCHAR: np.dtype("<u1"),
    JType.SHORT: np.dtype("<i2"),
    JType.USHORT: np.dtype("<u2"),
    JType.INT: np.dtype("<i4"),
    JType.UINT: np.dtype("<u4"),
    JType.LLONG: np.dtype("<i8"),
    JType.ULLONG: np.dtype("<u8"),
    JType.FLOAT: np.dtype("<f4"),
    JType.DOUBLE: np.dtype("<f8"),
    JType.INT3: np.dtype("<i4"),
    JType.UINT3: np.dtype("<u4"),
    JType.FLOAT3: np.dtype("<f4"),
    JType.DOUBLE3: np.dtype("<f8"),
}
_TRIPLE_BASE = {JType.INT3: JType.INT, JType.UINT3: JType.UINT, JType.FLOAT3: JType.FLOAT, JType.DOUBLE3: JType.DOUBLE}
_STRUCT = {
    JType.CHAR: "<b",
    JType.UCHAR: "<B",
    JType.SHORT: "<h",
    JType.USHORT: "<H",
    JType.INT: "<i",
    JType.UINT: "<I",
    JType.LLONG: "<q",
    JType.ULLONG: "<Q",
    JType.FLOAT: "<f",
    JType.DOUBLE: "<d",
    JType.INT3: "<3i",
    JType.UINT3: "<3I",
    JType.FLOAT3: "<3f",
    JType.DOUBLE3: "<3d",
}
_VALID_CODES = {int(t) for t in JType if t is not JType.NULL}


class ContentError(FormatError, ValueError):
    """An in-memory item violates the JBinaryData rules (bad name, type, value range or array shape)."""


def _jtype(jtype: JType | int | str) -> JType:
    """Normalise a type given as JType, code or DualSPHysics name; reject null."""
    try:
        t = JType[jtype.upper()] if isinstance(jtype, str) else JType(jtype)
    except (KeyError, ValueError):
        raise ContentError(f"invalid JBinaryData type {jtype!r}; expected one of "
                           f"{', '.join(t.label for t in JType if t is not JType.NULL)}") from None
    if t is JType.NULL:
        raise ContentError("type null cannot hold a value or an array")
    return t


def _enc(s: str | bytes) -> bytes:
    """Encode a name or text; surrogateescape keeps arbitrary file bytes round-tripping unchanged."""
    return s if isinstance(s, bytes) else s.encode("utf-8", "surrogateescape")


def _dec(b: bytes) -> str:
    return b.decode("utf-8", "surrogateescape")


# ------------------------------------------------------------------------------------------------- in-memory model


class Value(NamedTuple):
    """One named value: its type and its Python value (str, bool, int, float or a 3-tuple)."""

    jtype: JType
    value: Any


@dataclass(eq=False)
class Array:
    """One named array: ``data`` is (N,) for scalar types, (N, 3) for triples, a list of str for text."""

    name: str
    jtype: JType
    data: Any
    hide: bool = False

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Array):
            return NotImplemented
        if (self.name, self.jtype, bool(self.hide)) != (other.name, other.jtype, bool(other.hide)):
            return False
        if self.jtype is JType.TEXT:
            return list(self.data) == list(other.data)
        a, b = np.asarray(self.data), np.asarray(other.data)
        return a.dtype == b.dtype and a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))

    @property
    def count(self) -> int:
        """Number of elements (of triples, of strings) as stored in the file."""
        return len(self.data)


def _convert_value(name: str, jtype: JType, v: Any) -> Any:
    """Check and convert a Python value to the canonical form stored for ``jtype`` (float32 rounding included)."""
    if jtype is JType.TEXT:
        if not isinstance(v, (str, bytes)):
            raise ContentError(f"value {name!r}: text expected, got {type(v).__name__}")
        s = _dec(v) if isinstance(v, bytes) else v
        if len(_enc(s)) >= _U32_LIMIT:
            raise ContentError(f"value {name!r}: text too long")
        return s
    if jtype is JType.BOOL:
        if isinstance(v, (bool, np.bool_)) or (isinstance(v, (int, np.integer)) and v in (0, 1)):
            return bool(v)
        raise ContentError(f"value {name!r}: bool expected (True/False or 0/1), got {v!r}")
    if jtype.is_triple:
        try:
            comps = list(v)
        except TypeError:
            raise ContentError(f"value {name!r}: {jtype.label} needs 3 components, got {v!r}") from None
        if len(comps) != 3:
            raise ContentError(f"value {name!r}: {jtype.label} needs 3 components, got {len(comps)}")
        base = _TRIPLE_BASE[jtype]
        return tuple(_convert_scalar(name, base, c) for c in comps)
    return _convert_scalar(name, jtype, v)


def _convert_scalar(name: str, jtype: JType, v: Any) -> int | float:
    dt = _DTYPES[jtype]
    if dt.kind in "iu":
        if isinstance(v, (float, np.floating)) and float(v).is_integer():
            v = int(v)
        if not isinstance(v, (int, np.integer)):
            raise ContentError(f"value {name!r}: integer expected for {jtype.label}, got {v!r}")
        info = np.iinfo(dt)
        if not info.min <= int(v) <= info.max:
            raise ContentError(f"value {name!r}: {v} is out of range for {jtype.label} [{info.min}, {info.max}]")
        return int(v)
    if not isinstance(v, (int, float, np.integer, np.floating)) or isinstance(v, (bool, np.bool_)):
        raise ContentError(f"value {name!r}: number expected for {jtype.label}, got {v!r}")
    f = float(v)
    if jtype is JType.FLOAT:
        f32 = np.float32(f) if (math.isnan(f) or math.isinf(f) or abs(f) <= float(np.finfo(np.float32).max)) else None
        if f32 is None:
            raise ContentError(f"value {name!r}: {f} overflows float")
        f = float(f32)
    return f


def _convert_array(name: str, jtype: JType, data: Any, copy: bool = True) -> Any:
    """Check and convert array data to the exact stored dtype and shape: a copy the caller cannot alias, or with
    ``copy=False`` the data itself when it already has that dtype and is contiguous."""
    if jtype is JType.BOOL:
        raise ContentError(f"array {name!r}: bool arrays are broken in DualSPHysics 5.4 (A.13); use uchar")
    if jtype is JType.TEXT:
        if isinstance(data, (str, bytes)):
            raise ContentError(f"array {name!r}: text array needs a sequence of strings, got one string")
        out = []
        for s in data:
            if not isinstance(s, (str, bytes)):
                raise ContentError(f"array {name!r}: text array element {s!r} is not a string")
            out.append(_dec(s) if isinstance(s, bytes) else str(s))
        return out
    dt = _DTYPES[jtype]
    src = np.asarray(data)
    if src.dtype.kind not in "biuf":
        raise ContentError(f"array {name!r}: numeric data expected for {jtype.label}, got dtype {src.dtype}")
    if jtype.is_triple:
        if src.size == 0:
            src = src.reshape(0, 3)
        if src.ndim != 2 or src.shape[1] != 3:
            raise ContentError(f"array {name!r}: {jtype.label} needs shape (N, 3), got {src.shape}")
    elif src.ndim != 1:
        raise ContentError(f"array {name!r}: {jtype.label} needs a 1-D array, got shape {src.shape}")
    if dt.kind in "iu":
        if src.dtype.kind == "f":
            raise ContentError(f"array {name!r}: float data {src.dtype} cannot be stored as {jtype.label}")
        if src.size and src.dtype != dt:
            info = np.iinfo(dt)
            lo, hi = int(src.min()), int(src.max())
            if lo < info.min or hi > info.max:
                raise ContentError(f"array {name!r}: values [{lo}, {hi}] out of range for {jtype.label}")
    if not copy:
        return np.ascontiguousarray(src, dtype=dt)
    return np.array(src, dtype=dt, order="C", copy=True)


@dataclass
class Item:
    """One JBinaryData item: flags, print formats, ordered values, arrays and child items.

    Lookups are exact and case-sensitive, as in DualSPHysics. ``source`` (file path of a read item) only
    serves error messages.
    """

    name: str
    hide: bool = False
    hidevalues: bool = False
    fmtfloat: str = DEFAULT_FMTFLOAT
    fmtdouble: str = DEFAULT_FMTDOUBLE
    values: dict[str, Value] = field(default_factory=dict)
    arrays: list[Array] = field(default_factory=list)
    items: list[Item] = field(default_factory=list)
    source: str | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ContentError(f"item name must be a non-empty string, got {self.name!r}")

    # -------------------------------------------------------------------- values
    def _where(self) -> str:
        return f"{self.source}: item {self.name!r}" if self.source else f"item {self.name!r}"

    def set_value(self, name: str, jtype: JType | int | str, v: Any) -> None:
        """Add a value (appended in order) or replace an existing one of the same type (keeps its position)."""
        t = _jtype(jtype)
        raw = _enc(name) if isinstance(name, str) else b""
        if not raw or len(raw) > _MAX_VALUE_NAME:
            raise ContentError(f"{self._where()}: value name {name!r} must be 1..{_MAX_VALUE_NAME} bytes")
        old = self.values.get(name)
        if old is not None and old.jtype is not t:
            raise ContentError(f"{self._where()}: value {name!r} already exists as {old.jtype.label}, not {t.label}")
        self.values[name] = Value(t, _convert_value(name, t, v))

    def value(self, name: str, jtype: JType | int | str | None = None, default: Any = _MISSING) -> Any:
        """Return a value, checking its type exactly when ``jtype`` is given (as DualSPHysics does).

        A missing value returns ``default`` when one is given, else raises CorruptFileError.
        """
        v = self.values.get(name)
        if v is None:
            if default is not _MISSING:
                return default
            raise CorruptFileError(f"{self._where()}: value {name!r} not found"
                                   + (f" (expected {_jtype(jtype).label})" if jtype is not None else ""))
        if jtype is not None and v.jtype is not _jtype(jtype):
            raise CorruptFileError(f"{self._where()}: value {name!r} has type {v.jtype.label}, "
                                   f"expected {_jtype(jtype).label}")
        return v.value

    def value_type(self, name: str) -> JType | None:
        """Type of a value, None when absent."""
        v = self.values.get(name)
        return None if v is None else v.jtype

    def has_value(self, name: str) -> bool:
        """True when a value of this name exists."""
        return name in self.values

    def remove_value(self, name: str) -> None:
        """Remove a value if present."""
        self.values.pop(name, None)

    # -------------------------------------------------------------------- arrays
    def add_array(self, name: str, jtype: JType | int | str, data: Any, hide: bool = False, copy: bool = True) -> Array:
        """Append an array; the data is converted (copied) to the exact little-endian dtype of ``jtype``.

        ``copy=False`` keeps the caller's array when it needs no conversion: for an item written at once, whose
        caller does not change the data meanwhile (a PART of hundreds of millions of particles: no second copy).
        """
        t = _jtype(jtype)
        if not isinstance(name, str) or not name:
            raise ContentError(f"{self._where()}: array name must be a non-empty string, got {name!r}")
        if 38 + len(_enc(name)) > _MAX_DEF:
            raise ContentError(f"{self._where()}: array name {name[:40]!r}... too long")
        if self.find_array(name) is not None:
            raise ContentError(f"{self._where()}: array {name!r} already exists")
        arr = Array(name, t, _convert_array(name, t, data, copy), bool(hide))
        self.arrays.append(arr)
        return arr

    def find_array(self, name: str) -> Array | None:
        """The Array record of this name, None when absent."""
        for a in self.arrays:
            if a.name == name:
                return a
        return None

    def array(self, name: str, jtype: JType | int | str | None = None) -> Any:
        """Return an array's data, checking its type exactly when ``jtype`` is given; missing -> CorruptFileError."""
        a = self.find_array(name)
        if a is None:
            raise CorruptFileError(f"{self._where()}: array {name!r} not found"
                                   + (f" (expected {_jtype(jtype).label})" if jtype is not None else ""))
        if jtype is not None and a.jtype is not _jtype(jtype):
            raise CorruptFileError(f"{self._where()}: array {name!r} has type {a.jtype.label}, "
                                   f"expected {_jtype(jtype).label}")
        return a.data

    def has_array(self, name: str) -> bool:
        """True when an array of this name exists."""
        return self.find_array(name) is not None

    # -------------------------------------------------------------------- child items
    def add_item(self, name: str | Item, hide: bool = False) -> Item:
        """Append a new child item (or attach an existing Item) and return it; sibling names must be unique."""
        child = name if isinstance(name, Item) else Item(name, hide=bool(hide))
        if self.find_item(child.name) is not None:
            raise ContentError(f"{self._where()}: there is already an item named {child.name!r}")
        if 42 + len(_enc(child.name)) + len(_enc(child.fmtfloat)) + len(_enc(child.fmtdouble)) > _MAX_DEF:
            raise ContentError(f"{self._where()}: item name {child.name[:40]!r}... too long")
        self.items.append(child)
        return child

    def find_item(self, name: str) -> Item | None:
        """The child item of this name, None when absent."""
        for it in self.items:
            if it.name == name:
                return it
        return None

    def item(self, name: str) -> Item:
        """Return a child item; missing -> CorruptFileError."""
        it = self.find_item(name)
        if it is None:
            raise CorruptFileError(f"{self._where()}: child item {name!r} not found")
        return it


# ------------------------------------------------------------------------------------------------- writer


def _s(b: bytes) -> bytes:
    return struct.pack("<I", len(b)) + b


def _value_payload(jtype: JType, v: Any) -> bytes:
    if jtype is JType.TEXT:
        return _s(_enc(v))
    if jtype is JType.BOOL:
        return struct.pack("<i", 1 if v else 0)
    if jtype.is_triple:
        return struct.pack(_STRUCT[jtype], *v)
    return struct.pack(_STRUCT[jtype], v)


def _values_block(item: Item) -> bytes:
    parts = [_s(_CODE_VALUES), struct.pack("<I", len(item.values))]
    for name, (t, v) in item.values.items():
        try:
            parts += [_s(_enc(name)), struct.pack("<i", int(t)), _value_payload(JType(t), v)]
        except (struct.error, TypeError, ValueError, AttributeError) as e:
            raise ContentError(f"item {item.name!r}: value {name!r} cannot be stored as {JType(t).label}: {e}") \
                from None
    return b"".join(parts)


def _array_payload(a: Array) -> tuple[int, int, Any]:
    """(count, data size, payload) of an array, re-checking data that was assigned directly to ``Array.data``."""
    if a.jtype is JType.TEXT:
        if isinstance(a.data, (str, bytes)) or not all(isinstance(s, (str, bytes)) for s in a.data):
            raise ContentError(f"array {a.name!r}: text arrays hold a sequence of strings")
        enc = [_enc(s) for s in a.data]
        return len(enc), sum(4 + len(e) for e in enc), enc
    if a.jtype is JType.BOOL or a.jtype is JType.NULL:
        raise ContentError(f"array {a.name!r}: type {a.jtype.label} cannot be written as an array (A.13)")
    try:
        arr = np.ascontiguousarray(a.data, dtype=a.jtype.dtype)
    except (TypeError, ValueError) as e:
        raise ContentError(f"array {a.name!r}: data cannot be stored as {a.jtype.label}: {e}") from None
    if a.jtype.is_triple:
        if arr.size == 0:
            arr = arr.reshape(0, 3)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise ContentError(f"array {a.name!r}: {a.jtype.label} needs shape (N, 3), got {arr.shape}")
    elif arr.ndim != 1:
        raise ContentError(f"array {a.name!r}: {a.jtype.label} needs a 1-D array, got shape {arr.shape}")
    return arr.shape[0], int(arr.nbytes), arr


def _item_def(item: Item, narrays: int, nitems: int, sizevalues: int) -> bytes:
    body = b"".join([
        _s(_CODE_ITEM),
        _s(_enc(item.name)),
        struct.pack("<ii", int(bool(item.hide)), int(bool(item.hidevalues))),
        _s(_enc(item.fmtfloat)),
        _s(_enc(item.fmtdouble)),
        struct.pack("<III", narrays, nitems, sizevalues),
    ])
    return struct.pack("<I", len(body)) + body


def _visible(item: Item, visible_only: bool) -> tuple[list[Array], list[Item], bool]:
    """Arrays and children written, and whether the values block is written (A.9)."""
    if not visible_only:
        return item.arrays, item.items, True
    return [a for a in item.arrays if not a.hide], [c for c in item.items if not c.hide], not item.hidevalues


def _record_size(item: Item, visible_only: bool, si64: bool, depth: int = 0) -> int:
    if depth > _MAX_DEPTH:
        raise ContentError(f"item {item.name!r}: nesting deeper than {_MAX_DEPTH} levels")
    arrays, items, with_values = _visible(item, visible_only)
    size = 4 + 42 + len(_enc(item.name)) + len(_enc(item.fmtfloat)) + len(_enc(item.fmtdouble))
    if with_values:
        size += 15 + sum(8 + len(_enc(n)) + (4 + len(_enc(v)) if t is JType.TEXT else t.size)
                         for n, (t, v) in item.values.items())
    for a in arrays:
        size += 4 + (38 if si64 else 30) + len(_enc(a.name)) + _array_payload(a)[1]
    return size + sum(_record_size(c, visible_only, si64, depth + 1) for c in items)


def tree_size(root: Item, visible_only: bool = False, si64: bool = False) -> int:
    """Serialized size of one top-level item record in bytes (header excluded), computed without serializing."""
    return _record_size(root, visible_only, si64)


def _iter_record(item: Item, visible_only: bool, si64: bool) -> Iterator[bytes | memoryview]:
    """Yield the bytes of one item record (pre-order); array data is yielded as memoryviews, not copied."""
    arrays, items, with_values = _visible(item, visible_only)
    vals = _values_block(item) if with_values else b""
    yield _item_def(item, len(arrays), len(items), len(vals))
    if vals:
        yield vals
    cnt = "<Q" if si64 else "<I"
    for a in arrays:
        count, size, payload = _array_payload(a)
        if not si64 and (count >= _U32_LIMIT or size >= _U32_LIMIT):
            raise WriteError(f"array {a.name!r}: {size} bytes need a 64-bit (si64) file")
        body = b"".join([_s(_CODE_ARRAY), _s(_enc(a.name)), struct.pack("<ii", int(bool(a.hide)), int(a.jtype)),
                         struct.pack(cnt, count), struct.pack(cnt, size)])
        yield struct.pack("<I", len(body)) + body
        if a.jtype is JType.TEXT:
            yield b"".join(_s(e) for e in payload)
        elif size:
            yield memoryview(payload).cast("B")
    for c in items:
        yield from _iter_record(c, visible_only, si64)


def _header(code: str, si64: bool) -> bytes:
    title = (_TITLE + _enc(code)[:49]).ljust(_TITLE_LEN, b" ")
    return title + bytes([0x0A, 0, 10 if si64 else 0, 1 if si64 else 0, 0, 0])


def _resolve_si64(root: Item, visible_only: bool, si64: bool | None) -> bool:
    if si64 is not None:
        return bool(si64)
    return tree_size(root, visible_only, False) >= SI64_THRESHOLD


def _iter_file(root: Item, code: str | None, visible_only: bool, si64: bool | None) -> Iterator[bytes | memoryview]:
    mode = _resolve_si64(root, visible_only, si64)
    yield _header(root.name if code is None else code, mode)
    yield from _iter_record(root, visible_only, mode)


def to_bytes(root: Item, code: str | None = None, visible_only: bool = False, si64: bool | None = None) -> bytes:
    """Serialize a file: header (code defaults to the root name) + the root item record.

    Args:
        root: the root item.
        code: file code of the header; DualSPHysics' ``SaveFile`` uses the root name.
        visible_only: leave out hidden arrays/children and hidden values blocks (A.9).
        si64: force 64-bit counts (True) or 32-bit (False); None applies DualSPHysics' size threshold.
    """
    return b"".join(bytes(c) if isinstance(c, memoryview) else c for c in _iter_file(root, code, visible_only, si64))


def write(path: str | os.PathLike, root: Item, code: str | None = None, visible_only: bool = False,
          si64: bool | None = None, overwrite: bool = True) -> None:
    """Write a JBinaryData file atomically (temp file + rename); arguments as :func:`to_bytes`.

    ``overwrite=False`` refuses to replace an existing file (WriteError).
    """
    p = Path(path)
    if not overwrite and p.exists():
        raise WriteError(f"{p}: file exists (not overwritten)")
    with atomic_write(p, "wb") as f:
        for chunk in _iter_file(root, code, visible_only, si64):
            f.write(chunk)


def append(path: str | os.PathLike, item: Item, code: str | None = None, visible_only: bool = True,
           si64: bool | None = None) -> None:
    """Append a top-level item to a list file (A.11), creating the file with a header when it does not exist.

    A new file gets the header ``code`` (default: the item name) and the si64 mode chosen as in
    :func:`to_bytes`; later items must fit the header's mode. An existing file must carry ``code`` when one is
    given. ``visible_only`` defaults to True, the mode DualSPHysics uses for PartInfo.ibi4 and PartOut files.
    A failed append truncates the file back to its previous size, so the file is never left half-written.
    """
    p = Path(path)
    if not p.exists():
        write(p, item, code=code, visible_only=visible_only, si64=si64)
        return
    hdr = read_header(p, code)
    mode = hdr.si64
    if si64 is not None and bool(si64) != mode:
        raise WriteError(f"{p}: 64-bit size mode of appended item does not match header (si64={mode})")
    if not mode and tree_size(item, visible_only, False) >= SI64_THRESHOLD:
        raise WriteError(f"{p}: appended item is too large for a file with 32-bit counts")
    try:
        f = open(p, "r+b")
    except OSError as e:
        raise WriteError(f"{p}: cannot open for appending: {e.strerror}") from e
    with f:
        end = f.seek(0, os.SEEK_END)
        try:
            f.writelines(_iter_record(item, visible_only, mode))
            f.flush()
        except BaseException:
            f.truncate(end)
            raise


# ------------------------------------------------------------------------------------------------- reader


@dataclass(frozen=True)
class FileHeader:
    """The parsed 64-byte header: file code and count mode."""

    code: str
    si64: bool


class _Reader:
    """Strict sequential parser over a bytes buffer; every error names the source, offset and expectation."""

    def __init__(self, buf: bytes | bytearray | memoryview, source: str) -> None:
        self.buf = memoryview(buf).cast("B") if not isinstance(buf, (bytes, mmap.mmap)) else buf
        self.n = len(buf)
        self.pos = 0
        self.source = source
        self.si64 = False

    def fail(self, msg: str, offset: int | None = None) -> CorruptFileError:
        return CorruptFileError(f"{self.source}: offset {self.pos if offset is None else offset}: {msg}")

    def need(self, k: int, what: str) -> None:
        if self.pos + k > self.n:
            raise self.fail(f"file truncated: expected {what} ({k} bytes), only {self.n - self.pos} left")

    def u32(self, what: str) -> int:
        self.need(4, what)
        v = struct.unpack_from("<I", self.buf, self.pos)[0]
        self.pos += 4
        return v

    def i32(self, what: str) -> int:
        self.need(4, what)
        v = struct.unpack_from("<i", self.buf, self.pos)[0]
        self.pos += 4
        return v

    def cnt(self, what: str) -> int:
        if self.si64:
            self.need(8, what)
            v = struct.unpack_from("<Q", self.buf, self.pos)[0]
            self.pos += 8
            return v
        return self.u32(what)

    def bool32(self, what: str) -> bool:
        at = self.pos
        v = self.i32(what)
        if v not in (0, 1):
            raise self.fail(f"{what}: boolean must be 0 or 1, found {v}", at)
        return bool(v)

    def raw(self, k: int, what: str) -> bytes:
        self.need(k, what)
        b = bytes(self.buf[self.pos:self.pos + k])
        self.pos += k
        return b

    def str_(self, what: str) -> bytes:
        at = self.pos
        n = self.u32(f"length of {what}")
        if n >= _U32_LIMIT or self.pos + n > self.n:
            raise self.fail(f"file truncated: {what}: string length {n} runs past the end of the file "
                            f"({self.n - self.pos} bytes left)", at)
        return self.raw(n, what)

    def code(self, expected: bytes, what: str) -> None:
        at = self.pos
        got = self.str_(f"{what} code")
        if got != expected:
            raise self.fail(f"expected {what} code {expected!r}, found {got[:32]!r}", at)

    def jtype(self, what: str) -> JType:
        at = self.pos
        c = self.i32(f"type of {what}")
        if c not in _VALID_CODES:
            raise self.fail(f"{what}: type code {c} is invalid (expected 1..12 or 20..23)", at)
        return JType(c)

    # ------------------------------------------------------------- structure
    def header(self, code: str | None) -> FileHeader:
        if self.n < HEADER_SIZE:
            raise self.fail(f"not a JBinaryData file: {self.n} bytes, shorter than the 64-byte header", 0)
        title = bytes(self.buf[:_TITLE_LEN])
        if not title.startswith(_TITLE):
            raise self.fail(f"not a JBinaryData file: title must start with {_TITLE!r}, found {title[:9]!r}", 0)
        found = _dec(title[len(_TITLE):].rstrip(b" "))
        if code is not None and title != (_TITLE + _enc(code)[:49]).ljust(_TITLE_LEN, b" "):
            raise self.fail(f"file code is invalid: expected {code!r}, found {found!r}", 9)
        if title != (_TITLE + _enc(found)).ljust(_TITLE_LEN, b" "):
            raise self.fail("title is not padded with spaces up to byte 57", 9)
        tail = bytes(self.buf[_TITLE_LEN:HEADER_SIZE])
        if tail[0] != 0x0A or tail[1] != 0:
            raise self.fail(f"header bytes 58-59 must be 0A 00, found {tail[:2].hex(' ')}", 58)
        if tail[2] in (1, 11):
            raise self.fail("big-endian JBinaryData files are not supported (byte order byte is "
                            f"{tail[2]}); DualSPHysics rejects them too", 60)
        if tail[2] not in (0, 10):
            raise self.fail(f"byte order byte must be 0 or 10, found {tail[2]}", 60)
        if tail[3] not in (0, 1) or (tail[3] == 1) != (tail[2] == 10):
            raise self.fail(f"si64 flag {tail[3]} does not match byte order byte {tail[2]} "
                            "(expected 0/0 or 10/1)", 61)
        if tail[4] or tail[5]:
            raise self.fail(f"unused header bytes 62-63 must be 0, found {tail[4:].hex(' ')}", 62)
        self.si64 = tail[3] == 1
        if not self.si64 and self.n >= 1 << 32:
            raise self.fail("file of 4 GiB or more without 64-bit counts", 61)
        self.pos = HEADER_SIZE
        return FileHeader(found, self.si64)

    def item(self, depth: int = 0) -> Item:
        start = self.pos
        if depth > _MAX_DEPTH:
            raise self.fail(f"items nested deeper than {_MAX_DEPTH} levels")
        sizedef = self.u32("item definition size")
        if sizedef > _MAX_DEF:
            raise self.fail(f"item definition size {sizedef} exceeds DualSPHysics' 1024-byte buffer", start)
        def_start = self.pos
        self.code(_CODE_ITEM, "item")
        at = self.pos
        rawname = self.str_("item name")
        if not rawname:
            raise self.fail("empty item name", at)
        name = _dec(rawname)
        hide = self.bool32(f"item {name!r} hide flag")
        hidevalues = self.bool32(f"item {name!r} hidevalues flag")
        fmtf = _dec(self.str_(f"item {name!r} fmtfloat"))
        fmtd = _dec(self.str_(f"item {name!r} fmtdouble"))
        narrays = self.u32(f"item {name!r} array count")
        nitems = self.u32(f"item {name!r} child item count")
        sizevalues = self.u32(f"item {name!r} values size")
        if self.pos - def_start != sizedef:
            raise self.fail(f"item {name!r}: definition size field says {sizedef} bytes, the fields take "
                            f"{self.pos - def_start}", start)
        it = Item(name, hide=hide, hidevalues=hidevalues, fmtfloat=fmtf, fmtdouble=fmtd, source=self.source)
        if sizevalues:
            self.values(it, sizevalues)
        for _ in range(narrays):
            self.array(it)
        for _ in range(nitems):
            at = self.pos
            child = self.item(depth + 1)
            if it.find_item(child.name) is not None:
                raise self.fail(f"item {name!r}: there is already a child item named {child.name!r}", at)
            it.items.append(child)
        return it

    def values(self, it: Item, sizevalues: int) -> None:
        start = self.pos
        if start + sizevalues > self.n:
            raise self.fail(f"item {it.name!r}: values block of {sizevalues} bytes runs past the end of the file "
                            f"({self.n - start} bytes left)")
        end = start + sizevalues
        self.code(_CODE_VALUES, "values")
        nvalues = self.u32(f"item {it.name!r} value count")
        for _ in range(nvalues):
            at = self.pos
            rawname = self.str_("value name")
            if not rawname or len(rawname) > _MAX_VALUE_NAME:
                raise self.fail(f"item {it.name!r}: value name must be 1..{_MAX_VALUE_NAME} bytes, "
                                f"found {len(rawname)}", at)
            name = _dec(rawname)
            if name in it.values:
                raise self.fail(f"item {it.name!r}: duplicate value name {name!r}", at)
            t = self.jtype(f"value {name!r}")
            if t is JType.TEXT:
                v: Any = _dec(self.str_(f"text of value {name!r}"))
            elif t is JType.BOOL:
                v = self.bool32(f"bool value {name!r}")
            else:
                self.need(t.size, f"payload of {t.label} value {name!r}")
                v = struct.unpack_from(_STRUCT[t], self.buf, self.pos)
                v = tuple(v) if t.is_triple else v[0]
                self.pos += t.size
            if self.pos > end:
                raise self.fail(f"item {it.name!r}: value {name!r} runs past the declared values size "
                                f"{sizevalues}", at)
            it.values[name] = Value(t, v)
        if self.pos != end:
            raise self.fail(f"item {it.name!r}: values block size field says {sizevalues} bytes, "
                            f"the {nvalues} values take {self.pos - start}", start)

    def array(self, it: Item) -> None:
        start = self.pos
        sizedef = self.u32("array definition size")
        def_start = self.pos
        self.code(_CODE_ARRAY, "array")
        at = self.pos
        rawname = self.str_("array name")
        if not rawname:
            raise self.fail(f"item {it.name!r}: empty array name", at)
        name = _dec(rawname)
        hide = self.bool32(f"array {name!r} hide flag")
        at = self.pos
        t = self.jtype(f"array {name!r}")
        if t is JType.BOOL:
            raise self.fail(f"array {name!r}: bool arrays are unusable in DualSPHysics 5.4 (A.13)", at)
        count = self.cnt(f"array {name!r} count")
        at_size = self.pos
        sizedata = self.cnt(f"array {name!r} data size")
        if self.pos - def_start != sizedef:
            raise self.fail(f"array {name!r}: definition size field says {sizedef} bytes, the fields take "
                            f"{self.pos - def_start}", start)
        if sizedef > _MAX_DEF:
            raise self.fail(f"array {name!r}: definition size {sizedef} exceeds the 1024-byte buffer", start)
        if it.find_array(name) is not None:
            raise self.fail(f"item {it.name!r}: duplicate array name {name!r}", start)
        if self.pos + sizedata > self.n:
            raise self.fail(f"array {name!r}: file truncated: {sizedata} data bytes declared, "
                            f"{self.n - self.pos} left")
        if t is JType.TEXT:
            data_start = self.pos
            end = data_start + sizedata
            strings = []
            for _ in range(count):
                if self.pos + 4 > end:
                    raise self.fail(f"text array {name!r}: {count} strings do not fit in {sizedata} data bytes")
                strings.append(_dec(self.str_(f"element of text array {name!r}")))
                if self.pos > end:
                    raise self.fail(f"text array {name!r}: strings run past the declared data size {sizedata}")
            if self.pos != end:
                raise self.fail(f"text array {name!r}: data size field says {sizedata} bytes, the {count} "
                                f"strings take {self.pos - data_start}", at_size)
            it.arrays.append(Array(name, t, strings, hide))
            return
        if sizedata != count * t.size:
            raise self.fail(f"array {name!r}: size of data is invalid: {sizedata} bytes for {count} {t.label} "
                            f"elements, expected {count * t.size}", at_size)
        data = np.frombuffer(self.buf, dtype=t.dtype, count=count * (3 if t.is_triple else 1),
                             offset=self.pos).copy()
        if t.is_triple:
            data = data.reshape(count, 3)
        self.pos += sizedata
        it.arrays.append(Array(name, t, data, hide))


@contextlib.contextmanager
def _load(path: str | os.PathLike) -> Iterator[bytes | mmap.mmap]:
    """The file's bytes, memory-mapped when large so that reading costs only the copied arrays in RAM."""
    p = Path(path)
    with reading(p, "a JBinaryData file"):
        f = open(p, "rb")
    with f:
        try:
            size = os.fstat(f.fileno()).st_size
            if size < _MMAP_MIN:
                yield f.read()
                return
            m = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as e:
            raise ReadError(f"{p}: cannot read: {e.strerror}") from e
        try:
            yield m
        finally:
            m.close()


def from_bytes(data: bytes | bytearray | memoryview, code: str | None = None, source: str = "<bytes>") -> Item:
    """Parse a whole single-root file held in memory; trailing bytes after the root are an error."""
    r = _Reader(data, source)
    r.header(code)
    root = r.item()
    if r.pos != r.n:
        raise r.fail(f"{r.n - r.pos} trailing bytes after the root item {root.name!r}")
    return root


def list_from_bytes(data: bytes | bytearray | memoryview, code: str | None = None,
                    source: str = "<bytes>") -> list[Item]:
    """Parse an appended list file held in memory: the top-level items in file order, until end of data."""
    r = _Reader(data, source)
    r.header(code)
    items = []
    while r.pos < r.n:
        items.append(r.item())
    if not items:
        raise r.fail("list file has a header but no item")
    return items


def read(path: str | os.PathLike, code: str | None = None) -> Item:
    """Read a JBinaryData file and return its root item; ``code`` (e.g. ``JPartDataBi4``) must match the header."""
    with _load(path) as data:
        return from_bytes(data, code, str(path))


def read_list(path: str | os.PathLike, code: str | None = None) -> list[Item]:
    """Read an appended list file (PartInfo.ibi4, PartOut_XXX.obi4): all top-level items in order."""
    with _load(path) as data:
        return list_from_bytes(data, code, str(path))


def read_header(path: str | os.PathLike, code: str | None = None) -> FileHeader:
    """Read and check only the 64-byte header of a file."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            head = f.read(HEADER_SIZE)
            size = f.seek(0, os.SEEK_END)
    except FileNotFoundError:
        raise ReadError(f"{p}: file not found") from None
    except OSError as e:
        raise ReadError(f"{p}: cannot read: {e.strerror}") from e
    r = _Reader(head, str(p))
    hdr = r.header(code)
    if not hdr.si64 and size >= 1 << 32:
        raise CorruptFileError(f"{p}: offset 61: file of 4 GiB or more without 64-bit counts")
    return hdr


def iter_arrays(item: Item) -> Iterable[Array]:  # small convenience for tools listing file content
    """Yield the arrays of an item and of all its descendants, pre-order."""
    yield from item.arrays
    for c in item.items:
        yield from iter_arrays(c)
