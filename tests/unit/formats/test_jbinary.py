"""JBinaryData container: round trips of every type, the spec's byte layout, si64, list files, hidden flags, and
the strict reader's corruption errors (bi4-format.md Part A)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from formats import jbinary as jb
from formats.errors import CorruptFileError, ReadError, WriteError
from formats.jbinary import ContentError, Item, JType

ARRAY_CASES = {
    JType.CHAR: np.array([-128, 0, 127], dtype=np.int8),
    JType.UCHAR: np.array([0, 1, 255], dtype=np.uint8),
    JType.SHORT: np.array([-32768, 5, 32767], dtype=np.int16),
    JType.USHORT: np.array([0, 65535], dtype=np.uint16),
    JType.INT: np.array([-(2**31), 0, 2**31 - 1], dtype=np.int32),
    JType.UINT: np.arange(10, dtype=np.uint32),
    JType.LLONG: np.array([-(2**63), 2**63 - 1], dtype=np.int64),
    JType.ULLONG: np.array([0, 2**64 - 1], dtype=np.uint64),
    JType.FLOAT: np.array([1.5, -0.1, np.inf], dtype=np.float32),
    JType.DOUBLE: np.array([0.1, -1e300, np.pi]),
    JType.INT3: np.array([[1, -2, 3], [4, 5, -6]], dtype=np.int32),
    JType.UINT3: np.array([[1, 2, 3]], dtype=np.uint32),
    JType.FLOAT3: np.array([[0.1, 0.2, 0.3], [1, 2, 3]], dtype=np.float32),
    JType.DOUBLE3: np.array([[0.1, 0.2, 0.3]]),
}
VALUE_CASES = [
    (JType.TEXT, "GenCase v5.4 ñ"), (JType.BOOL, True), (JType.BOOL, False), (JType.CHAR, -5), (JType.UCHAR, 250),
    (JType.SHORT, -300), (JType.USHORT, 65535), (JType.INT, -7), (JType.UINT, 2**32 - 1), (JType.LLONG, -(2**63)),
    (JType.ULLONG, 2**64 - 1), (JType.FLOAT, 0.5), (JType.DOUBLE, 0.1), (JType.INT3, (1, -2, 3)),
    (JType.UINT3, (1, 2, 3)), (JType.FLOAT3, (0.0, 0.0, -9.8100004196167)), (JType.DOUBLE3, (0.1, 0.2, -0.3)),
]


def _tree() -> Item:
    root = Item("Root")
    for i, (t, v) in enumerate(VALUE_CASES):
        root.set_value(f"v{i}", t, v)
    child = root.add_item("Child")
    for t, a in ARRAY_CASES.items():
        child.add_array(f"a_{t.label}", t, a)
    child.add_array("names", JType.TEXT, ["a", "", "bcd"])
    child.add_array("empty", JType.FLOAT3, np.zeros((0, 3), np.float32))
    child.add_item("Grandchild").set_value("x", JType.INT, 1)
    return root


def test_round_trip_every_type_keeps_dtype_shape_values_and_input():
    root = _tree()
    before = {k: a.copy() for k, a in ARRAY_CASES.items()}
    back = jb.from_bytes(jb.to_bytes(root))
    assert back == root
    for i, (t, v) in enumerate(VALUE_CASES):
        assert back.value(f"v{i}", t) == v
        assert back.value_type(f"v{i}") is t
    child = back.item("Child")
    for t, a in ARRAY_CASES.items():
        got = child.array(f"a_{t.label}", t)
        assert got.dtype == np.dtype(t.dtype) and got.shape == a.shape
        np.testing.assert_array_equal(got, a)
        np.testing.assert_array_equal(a, before[t])  # input untouched
    assert child.array("names", JType.TEXT) == ["a", "", "bcd"]
    assert child.array("empty").shape == (0, 3)
    assert child.item("Grandchild").value("x") == 1
    assert [a.name for a in child.arrays][:2] == ["a_char", "a_uchar"]  # order kept


def test_file_round_trip(tmp_path):
    root = _tree()
    p = tmp_path / "t.bi4"
    jb.write(p, root)
    assert p.read_bytes() == jb.to_bytes(root)
    assert jb.read(p, code="Root") == root
    assert jb.read_header(p) == jb.FileHeader("Root", False)
    with pytest.raises(WriteError, match="exists"):
        jb.write(p, root, overwrite=False)
    assert [f.name for f in tmp_path.iterdir()] == ["t.bi4"]  # no temp file left


def test_smallest_file_matches_spec_byte_for_byte():
    expected = (b"#FileJBD E".ljust(58, b" ") + bytes([0x0A, 0, 0, 0, 0, 0])
                + bytes.fromhex("34000000 06000000 0A4954454D0A 01000000 45 00000000 00000000"
                                "04000000 252E3745 05000000 252E313545 00000000 00000000 0F000000"
                                "07000000 0A56414C554553 00000000"))
    assert len(expected) == 135
    assert jb.to_bytes(Item("E")) == expected
    assert jb.from_bytes(expected) == Item("E")


def test_definition_sizes_follow_spec():
    it = Item("PART_0000")
    it.add_array("Idp", JType.UINT, np.arange(3, dtype=np.uint32))
    b = jb.to_bytes(it)
    assert struct.unpack_from("<I", b, 64)[0] == 60  # 51 + len(name)
    off = 64 + 4 + 60 + 15
    assert struct.unpack_from("<I", b, off)[0] == 33  # 30 + len("Idp")
    b64 = jb.to_bytes(it, si64=True)
    assert struct.unpack_from("<I", b64, off)[0] == 41  # 38 + len("Idp")
    assert jb.tree_size(it) == len(b) - 64 and jb.tree_size(it, si64=True) == len(b64) - 64


def test_si64_mode_header_and_round_trip():
    root = _tree()
    b = jb.to_bytes(root, si64=True)
    assert b[60] == 10 and b[61] == 1
    assert jb.from_bytes(b) == root
    assert len(b) - len(jb.to_bytes(root)) == 8 * sum(len(c.arrays) for c in [root, *root.items])


def test_si64_threshold_rule(monkeypatch):
    it = Item("E")
    size = jb.tree_size(it)
    monkeypatch.setattr(jb, "SI64_THRESHOLD", size + 1)
    assert jb.to_bytes(it)[61] == 0
    monkeypatch.setattr(jb, "SI64_THRESHOLD", size)
    assert jb.to_bytes(it)[61] == 1


def test_hidden_flags_and_visible_only():
    root = Item("R")
    root.set_value("a", JType.INT, 1)
    root.add_array("shown", JType.UINT, [1, 2])
    root.add_array("hidden", JType.UINT, [3], hide=True)
    root.add_item("H", hide=True).set_value("x", JType.INT, 2)
    hv = root.add_item("HV")
    hv.hidevalues = True
    hv.set_value("y", JType.INT, 3)
    full = jb.from_bytes(jb.to_bytes(root))
    assert full == root and full.find_array("hidden").hide and full.item("H").hide and full.item("HV").hidevalues
    vis = jb.from_bytes(jb.to_bytes(root, visible_only=True))
    assert [a.name for a in vis.arrays] == ["shown"]
    assert [c.name for c in vis.items] == ["HV"]
    assert vis.item("HV").hidevalues and vis.item("HV").values == {}
    # the root itself is written even when hidden, with its flag
    root.hide = True
    assert jb.from_bytes(jb.to_bytes(root, visible_only=True)).hide


def test_list_file_append_and_read(tmp_path):
    p = tmp_path / "PartInfo.ibi4"
    head = Item("JPartDataBi4")
    head.set_value("Piece", JType.UINT, 0)
    head.add_item("PART", hide=True)
    jb.append(p, head, code="JPartDataBi4_Info")
    for k in range(3):
        part = Item(f"PART_{k:04d}", hide=True)
        part.set_value("Cpart", JType.UINT, k)
        part.add_array("Idp", JType.UINT, [k], hide=True)
        jb.append(p, part, code="JPartDataBi4_Info")
    items = jb.read_list(p, code="JPartDataBi4_Info")
    assert [i.name for i in items] == ["JPartDataBi4", "PART_0000", "PART_0001", "PART_0002"]
    assert items[0].items == [] and items[2].value("Cpart", JType.UINT) == 1
    assert all(i.hide and i.arrays == [] for i in items[1:])
    with pytest.raises(CorruptFileError, match="file code is invalid"):
        jb.read_list(p, code="JPartDataBi4")
    with pytest.raises(CorruptFileError, match="trailing bytes"):
        jb.read(p)
    with pytest.raises(WriteError, match="64-bit size mode"):
        jb.append(p, Item("X"), si64=True)
    size = p.stat().st_size
    bad = Item("Bad")
    bad.arrays.append(jb.Array("t", JType.TEXT, [1]))  # not a string: fails during serialisation
    with pytest.raises(ContentError, match="sequence of strings"):
        jb.append(p, bad)
    assert p.stat().st_size == size  # failed append truncated back


def test_directly_assigned_content_is_rechecked_on_write():
    it = Item("I")
    a = it.add_array("p", JType.FLOAT3, np.zeros((2, 3), np.float32))
    a.data = np.ones((2, 3))  # float64 assigned directly: converted, sizes stay right
    assert jb.from_bytes(jb.to_bytes(it)).array("p").dtype == np.float32
    a.data = np.ones(6)
    with pytest.raises(ContentError, match=r"needs shape \(N, 3\)"):
        jb.to_bytes(it)
    it.arrays.clear()
    it.values["v"] = jb.Value(JType.UINT, -1)
    with pytest.raises(ContentError, match="value 'v' cannot be stored as uint"):
        jb.to_bytes(it)


def test_content_checks():
    it = Item("I")
    with pytest.raises(ContentError, match="out of range"):
        it.set_value("u", JType.UINT, -1)
    with pytest.raises(ContentError, match="1..120"):
        it.set_value("x" * 121, JType.INT, 1)
    with pytest.raises(ContentError, match="bool arrays"):
        it.add_array("b", JType.BOOL, [1])
    with pytest.raises(ContentError, match=r"shape \(N, 3\)"):
        it.add_array("p", JType.FLOAT3, np.zeros(6, np.float32))
    with pytest.raises(ContentError, match="out of range"):
        it.add_array("i", JType.UINT, np.array([-1, 2]))
    with pytest.raises(ContentError, match="float data"):
        it.add_array("i", JType.UINT, np.array([1.5]))
    it.set_value("v", JType.INT, 1)
    with pytest.raises(ContentError, match="already exists as int"):
        it.set_value("v", JType.UINT, 1)
    it.set_value("v", JType.INT, 2)
    assert list(it.values) == ["v"] and it.value("v") == 2
    it.add_item("C")
    with pytest.raises(ContentError, match="already an item"):
        it.add_item("C")
    it.set_value("f", JType.FLOAT, 0.1)
    assert it.value("f") == float(np.float32(0.1))  # stored as the file will hold it
    with pytest.raises(CorruptFileError, match="has type int, expected uint"):
        it.value("v", JType.UINT)
    with pytest.raises(CorruptFileError, match="not found"):
        it.value("missing")
    assert it.value("missing", default=7) == 7


# --------------------------------------------------------------------------------------------- corruption cases

def _base() -> bytes:
    it = Item("R")
    it.set_value("ok", JType.BOOL, True)
    it.add_array("Idp", JType.UINT, [1, 2, 3])
    return jb.to_bytes(it)


def _patch(b: bytes, off: int, new: bytes) -> bytes:
    return b[:off] + new + b[off + len(new):]


# offsets in _base(): header 64, item def 4+52, values block at 120 (code 11, n 4, "ok" 6, type 4, bool 4 -> 29)
_VAL = 120
_ARR = 64 + 4 + 52 + 29


@pytest.mark.parametrize("mutate, message", [
    (lambda b: b[:40], "shorter than the 64-byte header"),
    (lambda b: b"#FileXXX" + b[8:], "title must start"),
    (lambda b: _patch(b, 60, b"\x01"), "big-endian"),
    (lambda b: _patch(b, 60, b"\x05"), "byte order byte"),
    (lambda b: _patch(b, 61, b"\x01"), "si64 flag"),
    (lambda b: _patch(b, 63, b"\x07"), "unused header bytes"),
    (lambda b: _patch(b, 64, struct.pack("<I", 53)), "definition size field says 53"),
    (lambda b: _patch(b, 72, b"\nITEX\n"), "expected item code"),
    (lambda b: _patch(b, 64 + 4 + 10 + 5, struct.pack("<i", 2)), "boolean must be 0 or 1, found 2"),
    (lambda b: _patch(b, 64 + 4 + 48, struct.pack("<I", 30)), "values block size field says 30"),
    (lambda b: _patch(b, _VAL + 4, b"\nVALUEX"), "expected values code"),
    (lambda b: _patch(b, _VAL + 11 + 4 + 6, struct.pack("<i", 13)), "type code 13 is invalid"),
    (lambda b: _patch(b, _VAL + 11 + 4 + 6 + 4, struct.pack("<i", 5)), "boolean must be 0 or 1, found 5"),
    (lambda b: _patch(b, _ARR + 8, b"\nARRAX"), "expected array code"),
    (lambda b: _patch(b, _ARR + 4 + 10 + 7 + 4, struct.pack("<i", 2)), "bool arrays"),
    (lambda b: _patch(b, _ARR + 4 + 10 + 7 + 4, struct.pack("<i", 99)), "type code 99"),
    (lambda b: _patch(b, _ARR + 4 + 10 + 7 + 8, struct.pack("<I", 4)), "size of data is invalid"),
    (lambda b: b[:-1], "truncated"),
    (lambda b: b[:_ARR + 20], "truncated"),
    (lambda b: b + b"\0", "1 trailing bytes"),
])
def test_corrupt_files_raise_clear_errors(mutate, message):
    bad = mutate(_base())
    with pytest.raises(CorruptFileError, match=message) as exc:
        jb.from_bytes(bad, source="bad.bi4")
    assert str(exc.value).startswith("bad.bi4: offset ")


def test_corrupt_duplicate_names():
    it = Item("R")
    it.add_item("C")
    it.items.append(Item("C"))  # bypass the builder check
    with pytest.raises(CorruptFileError, match="already a child item named 'C'"):
        jb.from_bytes(jb.to_bytes(it))
    it = Item("R")
    it.add_array("A", JType.INT, [1])
    it.arrays.append(it.arrays[0])
    with pytest.raises(CorruptFileError, match="duplicate array name 'A'"):
        jb.from_bytes(jb.to_bytes(it))
    b = jb.to_bytes(_with_two_values())
    b = b.replace(b"vB", b"vA")
    with pytest.raises(CorruptFileError, match="duplicate value name 'vA'"):
        jb.from_bytes(b)


def _with_two_values() -> Item:
    it = Item("R")
    it.set_value("vA", JType.INT, 1)
    it.set_value("vB", JType.INT, 2)
    return it


def test_expected_code_and_missing_file(tmp_path):
    b = _base()
    with pytest.raises(CorruptFileError, match="expected 'JPartDataBi4', found 'R'"):
        jb.from_bytes(b, code="JPartDataBi4")
    with pytest.raises(ReadError, match="not found"):
        jb.read(tmp_path / "nope.bi4")


def test_text_array_size_mismatch():
    it = Item("R")
    it.add_array("T", JType.TEXT, ["ab", "c"])
    b = jb.to_bytes(it)
    off = b.index(b"\nARRAY") + 6 + 4 + 1 + 4 + 4 + 4  # -> sizedata
    assert struct.unpack_from("<I", b, off)[0] == 11
    with pytest.raises(CorruptFileError, match="text array 'T'"):
        jb.from_bytes(_patch(b, off, struct.pack("<I", 12)) + b"\0")


# --------------------------------------------------------------------------------------------- real files

RUN_DATA = "CaseDambreakVal2D/dualsphysics_run/data"
SINGLE = ["CaseDambreak/CaseDambreak.bi4", "CaseDambreakVal2D/CaseDambreakVal2D.bi4", f"{RUN_DATA}/Part_0000.bi4",
          f"{RUN_DATA}/Part_0040.bi4", f"{RUN_DATA}/Part_Head.ibi4"]
LISTS = [f"{RUN_DATA}/PartInfo.ibi4", f"{RUN_DATA}/PartOut_000.obi4"]


@pytest.mark.parametrize("name", SINGLE)
def test_real_single_root_files_rewrite_byte_identical(vectors, name):
    raw = (vectors / name).read_bytes()
    root = jb.read(vectors / name)
    assert jb.to_bytes(root) == raw


@pytest.mark.parametrize("name", LISTS)
def test_real_list_files_rewrite_byte_identical(vectors, tmp_path, name):
    src = vectors / name
    items = jb.read_list(src)
    code = jb.read_header(src).code
    out = tmp_path / src.name
    for it in items:
        jb.append(out, it, code=code)
    assert out.read_bytes() == src.read_bytes()


def test_reading_large_case_is_fast(vectors):
    """CaseDambreak.bi4 (7.5 MB, 171 496 particles) must parse well under 1 s (vectorised arrays)."""
    import time

    t0 = time.perf_counter()
    root = jb.read(vectors / "CaseDambreak/CaseDambreak.bi4", code="JPartDataBi4")
    dt = time.perf_counter() - t0
    assert root.item("PART_0000").array("Posd", JType.DOUBLE3).shape == (171496, 3)
    assert dt < 0.5, f"read took {dt:.3f} s"


def test_large_truncated_file_is_reported_from_the_mapped_reader(vectors, tmp_path):
    raw = (vectors / "CaseDambreak/CaseDambreak.bi4").read_bytes()
    p = tmp_path / "cut.bi4"
    p.write_bytes(raw[: len(raw) - 10])
    with pytest.raises(CorruptFileError, match=r"cut\.bi4: offset \d+: array 'Rhop': file truncated"):
        jb.read(p)


def test_add_array_without_copy_keeps_a_ready_array_and_still_converts():
    """copy=False (items written at once: PARTs) keeps an array already in the stored dtype and layout, converts any
    other one, and serialises the same bytes as the default copy."""
    ready = np.arange(6, dtype=np.float32).reshape(2, 3)
    wide = ready.astype(np.float64)
    a, b = jb.Item("p"), jb.Item("p")
    kept = a.add_array("Vel", jb.JType.FLOAT3, ready, copy=False).data
    conv = a.add_array("Pos", jb.JType.FLOAT3, wide, copy=False).data
    b.add_array("Vel", jb.JType.FLOAT3, ready)
    b.add_array("Pos", jb.JType.FLOAT3, wide)
    assert kept is ready and conv.dtype == np.float32 and conv.flags.c_contiguous
    assert jb.to_bytes(a, code="x") == jb.to_bytes(b, code="x")
