"""Reading data folders Part by Part: ours (synthetic, via formats.partdata) and DualSPHysics's reference run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from synth import uniform, write_case

from formats.errors import CaseError, CorruptFileError, ReadError
from postproc.reader import iter_partout, iter_parts, list_parts, read_case_meta, read_part


def test_iter_parts_filters_and_types(uni3d) -> None:
    """Types and mk follow the MkBlocks id ranges; -first/-last, type, mk and id filters select particles."""
    d, info = uni3d
    parts = list(iter_parts(d))
    assert [p.cpart for p in parts] == [0, 1, 2]
    p = parts[1]
    assert p.n == info["nbound"] + info["nfluid"] and p.time == pytest.approx(0.1)
    assert np.all(p.ptype[p.idp < info["nbound"]] == 0) and np.all(p.ptype[p.idp >= info["nbound"]] == 3)
    assert set(p.mk[p.ptype == 3]) == {1} and set(p.mk[p.ptype == 0]) == {10}
    fl = list(iter_parts(d, first=1, last=1, types=["fluid"]))
    assert len(fl) == 1 and fl[0].n == info["nfluid"] and np.allclose(fl[0].vel, [1.0, 0.5, -0.25])
    assert next(iter_parts(d, mks=[10])).n == info["nbound"]
    assert next(iter_parts(d, ids=[3, 5, 999999])).n == 2
    assert next(iter_parts(d, types=["bound"])).n == info["nbound"]


def test_reference_dualsphysics_run(vectors: Path) -> None:
    """DualSPHysics 5.4 output of CaseDambreakVal2D: 1001 fixed (mk 10) and 20000 fluid (mk 1) particles."""
    d = vectors / "CaseDambreakVal2D" / "dualsphysics_run" / "data"
    meta = read_case_meta(d)
    assert meta.data2d and meta.dim == 2 and meta.kernel == "wendland"
    assert meta.rhop0 == 1000.0 and meta.h == pytest.approx(0.0141421, rel=1e-5)
    p = read_part(d / "Part_0040.bi4", meta)
    assert p.cpart == 40 and p.time == pytest.approx(0.40002185)
    assert np.bincount(p.ptype, minlength=4).tolist() == [1001, 0, 0, 20000]
    assert set(np.unique(p.mk)) == {1, 10}
    outs = list(iter_partout(d))
    assert outs and outs[0].cpart == 111 and len(outs[0].idp) == 38 and set(outs[0].motive) == {1}


def test_mk_blocks_from_case_xml_without_head(tmp_path: Path) -> None:
    """Without Part_Head.ibi4 the blocks and the kernel come from the solver's Case.xml beside the data."""
    d = tmp_path / "out" / "data"
    info = write_case(d, uniform, dp=0.04, head=False, times=(0.0,))
    (tmp_path / "out" / "Synth.xml").write_text(f"""<?xml version="1.0"?>
<case><casedef><constantsdef/><particles np="{info['nbound'] + info['nfluid']}">
<fixed mkbound="0" mk="10" begin="0" count="{info['nbound']}"/>
<fluid mkfluid="0" mk="1" begin="{info['nbound']}" count="{info['nfluid']}"/></particles></casedef>
<execution><parameters><parameter key="Kernel" value="1"/></parameters></execution></case>""")
    meta = read_case_meta(d)
    assert meta.kernel == "cubic" and [b.mk for b in meta.mkblocks] == [10, 1]
    bad = tmp_path / "bad.xml"
    bad.write_text('<case><casedef><particles><fluid mk="1" begin="0" count="5"/></particles></casedef></case>')
    with pytest.raises(CaseError, match="does not belong to this data folder"):
        read_case_meta(d, filexml=str(bad))


def test_bad_and_truncated_files(uni3d, tmp_path: Path) -> None:
    """A truncated or garbage Part file gives a CorruptFileError naming the file, never a traceback."""
    d, _ = uni3d
    meta = read_case_meta(d)
    f = d / "Part_0001.bi4"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptFileError, match="Part_0001.bi4"):
        read_part(f, meta)
    f.write_bytes(b"not a bi4 file at all" * 10)
    with pytest.raises(ReadError, match="Part_0001.bi4"):
        list(iter_parts(d))
    with pytest.raises(ReadError, match="data folder not found"):
        list_parts(tmp_path / "nothing")
    with pytest.raises(ReadError, match=r"no Part file with number in \[5, 9\]"):
        list_parts(d, 5, 9)


def test_floating_masspart_from_case_xml(tmp_path: Path) -> None:
    """Floating particles take their body's <masspart> (case XML), others MassBound/MassFluid."""
    from postproc.reader import CaseMeta, _xml_info

    x = tmp_path / "c.xml"
    x.write_text('<case><casedef><particles><fixed mkbound="0" mk="10" begin="0" count="4"/>'
                 '<floating mkbound="1" mk="11" begin="4" count="2"><masspart value="0.25"/></floating>'
                 '<fluid mkfluid="0" mk="1" begin="6" count="3"/></particles></casedef></case>')
    blocks, kernel, consts = _xml_info(x)
    assert [b.type for b in blocks] == ["fixed", "floating", "fluid"] and kernel is None
    assert consts["masspart_11"] == 0.25
    meta = CaseMeta(dp=0.1, h=0.15, b=1e5, rhop0=1000, gamma=7, massbound=1.0, massfluid=2.0, data2d=False,
                    data2dposy=0.0, casenp=9, nfixed=4, nmoving=0, nfloat=2, nfluid=3, mkblocks=blocks,
                    float_masspart={11: 0.25})
    ids = np.arange(9)
    assert meta.mass_of(meta.type_of(ids), meta.mk_of(ids)).tolist() == [1, 1, 1, 1, 0.25, 0.25, 2, 2, 2]


def test_foreign_xml_found_automatically_is_ignored(uni3d) -> None:
    """An unrelated case XML beside the data (AUTO search) is ignored with a warning, not an error."""
    d, info = uni3d
    (d.parent / "Other.xml").write_text('<case><casedef><particles><fluid mk="1" begin="0" count="5"/></particles>'
                                        '</casedef><execution><parameters><parameter key="Kernel" value="1"/>'
                                        '</parameters></execution></case>')
    meta = read_case_meta(d)
    assert meta.kernel == "wendland" and sum(b.count for b in meta.mkblocks) == info["nbound"] + info["nfluid"]
