"""gencase.run on small cases exercising motion, mDBC normals, <special> expressions, initials and rhopgradient."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gencase
from formats import partdata
from formats.casexml import read_case_xml
from formats.errors import CaseError

TANK_AND_GATE = """<setmkfluid mk="0" />
    <drawbox><boxfill>solid</boxfill><point x="0" y="-1" z="0" /><size x="0.5" y="2" z="0.5" /></drawbox>
    <setmkbound mk="0" />
    <drawbox><boxfill>bottom | left | right</boxfill><point x="0" y="-1" z="0" /><size x="1" y="2" z="1" /></drawbox>
    <setmkbound mk="3" />
    <drawbox><boxfill>solid</boxfill><point x="0.6" y="-1" z="0.2" /><size x="0.1" y="2" z="0.3" /></drawbox>"""


def test_moving_body_blocks_and_motion_refs(tmp_path: Path, gc_make_def, gc_constants: str) -> None:
    """mkbound 3 in <motion> becomes a moving block (after the fixed ones) with refmotion 0; the execution copy of
    <motion> refers to it by that index, the casedef copy keeps the mkbound."""
    motion = """<motion><objreal ref="3"><begin mov="1" start="#Dp*0" /><mvrect id="1" duration="1">
        <vel x="1" y="0" z="0" /></mvrect></objreal></motion>"""
    d = gc_make_def(tmp_path, body=TANK_AND_GATE, constants=gc_constants + motion)
    res = gencase.run(d, tmp_path / "out" / "Case", save={"bi"})
    kinds = [(b.type_name, b.mktype, b.refmotion) for b in res.particles.blocks]
    assert kinds == [("fixed", 0, -1), ("moving", 3, 0), ("fluid", 0, -1)]
    cx = read_case_xml(tmp_path / "out" / "Case.xml")
    moving = cx.particles.blocks_of("moving")[0]
    assert (moving.mk, moving.refmotion) == (13, 0)
    assert cx.motion.find("objreal").get("ref") == "0" and cx.motion.find("objreal/begin").get("start") == "0"
    assert cx.tree.getroot().find("casedef/motion/objreal").get("ref") == "3"
    info, _ = partdata.read_case_bi4(tmp_path / "out" / "Case.bi4")
    assert (info.case_nfixed, info.case_nmoving) == (cx.particles.counts[0], moving.count)


def test_motion_of_an_undrawn_mk_is_an_error(tmp_path: Path, gc_make_def, gc_constants: str) -> None:
    motion = '<motion><objreal ref="7"><begin mov="1" start="0" /></objreal></motion>'
    d = gc_make_def(tmp_path, body=TANK_AND_GATE, constants=gc_constants + motion)
    with pytest.raises(CaseError, match="no boundary particles with mkbound 7"):
        gencase.run(d, tmp_path / "out" / "Case", save={"bi"})
    assert not (tmp_path / "out").exists()


def test_normals_special_expressions_and_initials(tmp_path: Path, gc_make_def, gc_constants: str) -> None:
    """<norplane> normals go to Case.bi4 BoundNor; #expr in <special> are evaluated; initial velocity is stored."""
    extra = """<initials><velocity mkfluid="0" x="0.5" y="0" z="#-Dp" /></initials>
        <normals><norplane mkbound="0"><point x="0" y="0" z="#Dp/2" /><normal x="0" y="0" z="1" />
        <maxdisth v="2" /></norplane></normals>"""
    special = """<special><gauges><swl name="g1"><point0 x="#Dp*2" y="0" z="0" /><point2 x="0.2" y="0" z="[Dp]" />
        </swl></gauges></special>"""
    d = gc_make_def(tmp_path, body=TANK_AND_GATE, constants=gc_constants + extra, execution=special)
    res = gencase.run(d, tmp_path / "out" / "Case", save={"bi"})
    ps = res.particles
    assert ps.normals is not None and ps.normals.shape == (ps.nbound, 3)
    bottom = (ps.ptype == 0) & (np.abs(ps.pos[:, 2]) < 1e-9)
    np.testing.assert_allclose(ps.normals[bottom[: ps.nbound]], [[0, 0, 0.025]] * int(bottom.sum()), atol=1e-7)
    _, part = partdata.read_case_bi4(tmp_path / "out" / "Case.bi4")
    bn = next(a for a in part.extra_arrays if a.name == "BoundNor")
    np.testing.assert_array_equal(np.asarray(bn.data).reshape(-1, 3), ps.normals)
    np.testing.assert_array_equal(part.vel[ps.is_fluid], np.tile(np.float32([0.5, 0, -0.05]), (ps.count(3), 1)))
    sp = read_case_xml(tmp_path / "out" / "Case.xml").special
    p0, p2 = sp.find("gauges/swl/point0"), sp.find("gauges/swl/point2")
    assert p0.get("x") == "0.1" and p2.get("z") == "[Dp]"  # only '#' values are evaluated


def test_rhopgradient_1_and_hswl_fixed(tmp_path: Path, gc_make_def, gc_constants: str) -> None:
    consts = gc_constants.replace('<hswl value="0" auto="true" />', '<hswl value="2" auto="false" />')
    consts = consts.replace("<gamma", '<rhopgradient value="1" />\n            <gamma')
    res = gencase.run(gc_make_def(tmp_path, body=TANK_AND_GATE, constants=consts))
    assert res.constants.hswl == 2.0 and not res.constants.hswl_auto
    assert np.all(res.particles.rhop == 1000.0)


def test_floating_body_data(tmp_path: Path, gc_make_def, gc_constants: str) -> None:
    """A floating square (2-D, 11 x 11 particles, rhopbody 500): massbody = rhopbody*n*dp^2, masspart = massbody/n,
    centre = mean position, point-mass inertia about it; written as GenCase does and read back by formats.casexml."""
    body = TANK_AND_GATE.replace('<setmkbound mk="3" />', '<setmkbound mk="3" />').replace(
        '<point x="0.6" y="-1" z="0.2" /><size x="0.1" y="2" z="0.3" />',
        '<point x="0.2" y="-1" z="0.5" /><size x="0.5" y="2" z="0.5" />')
    floats = '<floatings><floating mkbound="3" rhopbody="500"><linearvelini x="0.1" y="0" z="0" /></floating></floatings>'
    d = gc_make_def(tmp_path, body=body, constants=gc_constants + floats)
    res = gencase.run(d, tmp_path / "out" / "Case", save={"bi"})
    blk = next(b for b in res.particles.blocks if b.type_name == "floating")
    assert blk.count == 121 and blk.mktype == 3
    cx = read_case_xml(tmp_path / "out" / "Case.xml")
    f = cx.particles.blocks_of("floating")[0].floating
    dp = 0.05
    assert f.massbody == pytest.approx(500 * 121 * dp * dp, rel=1e-5)
    assert f.masspart == pytest.approx(f.massbody / 121, rel=1e-5)
    assert f.center == pytest.approx((0.45, 0.0, 0.75))
    # point masses on an 11 x 11 grid of spacing dp: Iyy = m sum(x^2 + z^2)
    k = (np.arange(11) - 5) * dp
    iyy = f.masspart * 2 * 11 * float(np.sum(k**2))
    assert f.inertia[1][1] == pytest.approx(iyy, rel=1e-5)
    assert f.linearvelini == pytest.approx((0.1, 0.0, 0.0))
    text = (tmp_path / "out" / "Case.xml").read_text()
    assert 'units_comment="kg*m^2"' in text  # diagonal form only when the off-diagonal terms are exactly 0
    assert abs(f.inertia[0][2]) < 1e-12 * iyy
