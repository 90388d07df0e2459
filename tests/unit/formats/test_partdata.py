"""DualSPHysics particle files (bi4-format.md Part B): golden tests against GenCase/DualSPHysics output (read, check
values, write back byte-identical) and the writers' rules (value order, PartOut blocks, hidden PART items)."""

from __future__ import annotations

import numpy as np
import pytest

from formats import jbinary as jb
from formats import partdata as pd
from formats.errors import CorruptFileError, WriteError
from formats.jbinary import JType

RUN = "CaseDambreakVal2D/dualsphysics_run/data"


def test_case_dambreak_3d_values_and_rewrite(vectors, tmp_path):
    src = vectors / "CaseDambreak/CaseDambreak.bi4"
    info, part = pd.read_case_bi4(src)
    assert (info.case_np, info.case_nfixed, info.case_nfluid) == (171496, 43186, 128310)
    assert info.app_name == "GenCase v5.4.354.01 (07-04-2025)" and info.run_code == "00000000" and info.date == "???"
    assert (info.peri_mode, info.axis_div, info.data2d, info.symmetry) == (96, 99, False, None)
    assert info.h == 0.014722431864335458 and info.b == 162005.14285714287 and info.massbound == 1000 * 0.0085**3
    assert part.cpart == 0 and part.npok == 171496 and part.pos_double
    assert part.idp.dtype == np.uint32 and np.array_equal(part.idp, np.arange(171496))
    assert part.pos.dtype == np.float64 and part.pos.shape == (171496, 3)
    assert part.vel.dtype == np.float32 and not part.vel.any() and part.rhop.dtype == np.float32
    assert np.all(part.rhop[: info.nbound] == 1000)
    out = tmp_path / "CaseDambreak.bi4"
    pd.write_case_bi4(out, info, part)
    assert out.read_bytes() == src.read_bytes()


def test_case_dambreak_2d_values_and_rewrite(vectors, tmp_path):
    src = vectors / "CaseDambreakVal2D/CaseDambreakVal2D.bi4"
    info, part = pd.read_case_bi4(src)
    assert info.data2d and info.data2d_posy == 0.0 and info.counts == (1001, 0, 0, 20000)
    assert info.case_pos_max == (4.0, 0.0, 3.0) and info.massfluid == 0.1
    assert np.all(part.pos[:, 1] == 0)
    out = tmp_path / "c.bi4"
    pd.write_case_bi4(out, info, part)
    assert out.read_bytes() == src.read_bytes()


@pytest.mark.parametrize("name", ["Part_0000.bi4", "Part_0040.bi4"])
def test_solver_part_files_rewrite(vectors, tmp_path, name):
    src = vectors / RUN / name
    info, part = pd.read_part(src)
    assert info.app_name.startswith("DualSPHysics5") and info.symmetry is False and info.axis_div == 0
    assert info.b == 1115537.125 and not part.pos_double
    assert part.np_total == 21001 and part.extra("dtmean") >= 0 and part.extra_values["cpualloc"].jtype is JType.LLONG
    assert list(part.extra_values)[:3] == ["dtmean", "dtmin", "dtmax"]
    out = tmp_path / name
    pd.write_part(out, info, part)
    assert out.read_bytes() == src.read_bytes()
    assert pd.part_file_name(tmp_path, part.cpart) == out


def test_part_head_rewrite(vectors, tmp_path):
    src = vectors / RUN / "Part_Head.ibi4"
    head = pd.read_part_head(src)
    assert head.fmt_version == 180324 and head.visco_type == 1 and head.gravity[2] == pytest.approx(-9.81)
    assert [(b.type_name, b.mk, b.mktype, b.count, b.begin) for b in head.mk_blocks] == [
        ("fixed", 10, 0, 1001, 0), ("fluid", 1, 0, 20000, 1001)]
    out = tmp_path / "Part_Head.ibi4"
    pd.write_part_head(out, head)
    assert out.read_bytes() == src.read_bytes()


def test_part_info_rewrite(vectors, tmp_path):
    src = vectors / RUN / "PartInfo.ibi4"
    info, parts = pd.read_part_info(src)
    assert info.run_code != "00000000" and [p.cpart for p in parts] == list(range(201))
    assert parts[1].run_time > 0 and parts[1].npok == 21001 and len(parts[1].idp) == 0
    out = tmp_path / "PartInfo.ibi4"
    w = pd.PartInfoWriter(out, info)
    for p in parts:
        w.append(p)
    assert out.read_bytes() == src.read_bytes()
    with pytest.raises(WriteError, match="exists"):
        pd.PartInfoWriter(out, info)


def test_partout_rewrite(vectors, tmp_path):
    src = vectors / RUN / "PartOut_000.obi4"
    info, outs = pd.read_partout(src)
    assert info.fmt_version == 180320 and info.rhop_min == 700 and info.rhop_max == 1300 and info.block == 0
    assert outs[0].cpart == 111 and outs[0].nout == 38 and outs[0].motive.dtype == np.uint8
    assert set(np.unique(np.concatenate([o.motive for o in outs]))) <= {1, 2, 3}
    w = pd.PartOutWriter(tmp_path, info)
    w.append(5, 0.1, np.zeros(0, np.uint32), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))  # no-op
    for o in outs:
        w.append_data(o)
    assert (tmp_path / "PartOut_000.obi4").read_bytes() == src.read_bytes()
    assert [len(x[1]) for x in pd.read_partouts(tmp_path)] == [81]


def _part(n: int, cpart: int = 3) -> pd.PartData:
    rng = np.random.default_rng(1)
    return pd.PartData(cpart=cpart, time_step=0.25, nout=1, step=100, idp=np.arange(n, dtype=np.uint32)[::-1].copy(),
                       pos=rng.random((n, 3)), vel=rng.random((n, 3)).astype(np.float32),
                       rhop=np.full(n, 1000, np.float32), np_total=n)


def test_write_part_from_scratch_keeps_solver_value_order(tmp_path):
    info = pd.CaseInfo(app_name="warpsph", case_name="C", case_np=5, case_nfluid=5, symmetry=False, splitting=False,
                       axis_div=0, peri_mode=0)
    part = _part(5)
    for name, v in (("SymplecticDtPre", 1e-4), ("dtmean", 1e-4), ("nct", 7), ("cpualloc", 123)):
        part.set_extra(name, v)
    p = tmp_path / "Part_0003.bi4"
    pd.write_part(p, info, part, pos_double=False)
    root = jb.read(p)
    assert list(root.values)[-2:] == ["Symmetry", "Splitting"]
    assert list(root.item("PART_0003").values)[8:] == ["NpTotal", "SymplecticDtPre", "dtmean", "nct", "cpualloc"]
    info2, part2 = pd.read_part(p)
    assert info2 == info
    np.testing.assert_array_equal(part2.pos, part.pos.astype(np.float32))  # Pos is float3 in the file
    np.testing.assert_array_equal(part2.idp, part.idp)
    pd.write_part(p, info, part, pos_double=True)
    assert pd.read_part(p)[1].pos_double and np.array_equal(pd.read_part(p)[1].pos, part.pos)
    with pytest.raises(WriteError, match="unknown type"):
        part.set_extra("mystery", 1)
    bad = _part(5)
    bad.rhop = bad.rhop[:4]
    with pytest.raises(WriteError, match=r"rhop has shape \(4,\), expected \(5,\)"):
        pd.write_part(p, info, bad)


def test_read_part_rejects_inconsistent_files(tmp_path):
    info = pd.CaseInfo(app_name="x")
    root = jb.Item("JPartDataBi4")
    from formats.partdata import _CASEINFO_FIELDS, _write_fields  # the writer's own table
    _write_fields(root, info, _CASEINFO_FIELDS, {})
    it = root.add_item("PART_0001")
    for n, t, v in (("Cpart", JType.UINT, 1), ("TimeStep", JType.DOUBLE, 0), ("Npok", JType.UINT, 3),
                    ("Nout", JType.UINT, 0), ("Step", JType.UINT, 0), ("RunTime", JType.DOUBLE, 0),
                    ("DomainMin", JType.DOUBLE3, (0, 0, 0)), ("DomainMax", JType.DOUBLE3, (0, 0, 0))):
        it.set_value(n, t, v)
    it.add_array("Idp", JType.UINT, [0, 1])
    p = tmp_path / "Part_0001.bi4"
    jb.write(p, root)
    with pytest.raises(CorruptFileError, match="'Idp' has 2 elements, expected Npok=3"):
        pd.read_part(p)
    with pytest.raises(CorruptFileError, match="expected 'PART_0000'"):
        pd.read_case_bi4(p)
    root.values["Piece"] = jb.Value(JType.INT, 0)
    jb.write(p, root)
    with pytest.raises(CorruptFileError, match="'Piece' has type int, expected uint"):
        pd.read_part(p)


def test_partout_block_rule(tmp_path):
    w = pd.PartOutWriter(tmp_path, pd.PartOutInfo(app_name="t"), block_min=5, block_max=12)

    def add(cpart: int, n: int) -> None:
        w.append(cpart, cpart * 0.1, np.arange(n, dtype=np.uint32), np.zeros((n, 3)), np.zeros((n, 3)),
                 np.zeros(n), np.full(n, 1, np.uint8))

    add(1, 4)  # 4 < block_min: stays
    add(2, 9)  # 4 < 5 -> stays even though 13 > 12
    add(3, 1)  # 13 >= 5 and 14 > 12 -> new block
    assert [p.name for p in w.files] == ["PartOut_000.obi4", "PartOut_001.obi4"]
    blocks = list(pd.read_partouts(tmp_path))
    assert [b[0].block for b in blocks] == [0, 1]
    assert [[d.cpart for d in b[1]] for b in blocks] == [[1, 2], [3]]
    item = jb.read_list(tmp_path / "PartOut_000.obi4")[1]
    assert item.hide and [a.name for a in item.arrays] == ["Idp", "Pos", "Vel", "Rhop", "Motive"]


def test_particle_type_and_mk_from_id():
    idp = np.array([0, 9, 10, 14, 15, 19, 20, 40, 99])
    types = pd.particle_type_from_id(idp, (10, 5, 5, 20))
    assert types.dtype == np.uint8 and types.tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 3]
    blocks = [pd.MkBlockInfo(0, 11, 1, 10, 0), pd.MkBlockInfo(1, 12, 2, 5, 10), pd.MkBlockInfo(2, 13, 3, 5, 15),
              pd.MkBlockInfo(3, 1, 0, 20, 20)]
    assert pd.mk_from_id(idp, blocks).tolist() == [11, 11, 12, 12, 13, 13, 1, -1, -1]
    with pytest.raises(CorruptFileError, match="id 40"):
        pd.mk_from_id(idp, blocks, unknown=None)
    head = pd.PartHead(case_nfixed=10, case_nmoving=5, case_nfloat=5, case_nfluid=20)
    assert pd.particle_type_from_id(idp, head).tolist() == types.tolist()


def test_part_head_checks_blocks(tmp_path):
    head = pd.PartHead(case_np=30, case_nfixed=10, case_nfluid=20,
                       mk_blocks=[pd.MkBlockInfo(3, 1, 0, 20), pd.MkBlockInfo(0, 10, 0, 10)])
    with pytest.raises(CorruptFileError, match="type order"):
        pd.write_part_head(tmp_path / "h.ibi4", head)
    head.mk_blocks = [pd.MkBlockInfo(0, 10, 0, 10), pd.MkBlockInfo(3, 10, 0, 20)]
    with pytest.raises(CorruptFileError, match="mk 10 is repeated"):
        pd.write_part_head(tmp_path / "h.ibi4", head)
    head.mk_blocks = [pd.MkBlockInfo(0, 10, 0, 10), pd.MkBlockInfo(3, 1, 0, 19)]
    with pytest.raises(CorruptFileError, match="do not match"):
        pd.write_part_head(tmp_path / "h.ibi4", head)
    head.mk_blocks[1].count = 20
    pd.write_part_head(tmp_path / "h.ibi4", head)
    assert [b.begin for b in pd.read_part_head(tmp_path / "h.ibi4").mk_blocks] == [0, 10]


def test_missing_optional_root_values_get_dualsphysics_defaults(tmp_path):
    info = pd.CaseInfo(app_name="x", data2d=True, data2d_posy=None)
    part = _part(3, cpart=0)
    part.pos[:, 1] = 0.25
    p = tmp_path / "Case.bi4"
    pd.write_case_bi4(p, info, part)
    assert not jb.read(p).has_value("Data2dPosY")
    back, _ = pd.read_case_bi4(p)
    assert back.data2d_posy == 0.25  # "take the Y of the first particle" (B.2)
