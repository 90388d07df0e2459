"""Case.xml reading and GenCase-style writing (bi4-format.md C, case-xml.md 2 and 5), checked against the real
GenCase output in the vectors."""

from __future__ import annotations

import re

import pytest

from formats import casexml as cx
from formats import partdata as pd
from formats.errors import CaseError, ReadError

CASES = ["CaseDambreak/CaseDambreak", "CaseDambreakVal2D/CaseDambreakVal2D"]


def _write(tmp_path, body: str, name: str = "Case.xml"):
    p = tmp_path / name
    p.write_text(body)
    return p


def _case(particles: str = "", constants: str = "", parameters: str = "") -> str:
    particles = particles or """<particles np="30" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1">
        <_summary><fixed count="10" /></_summary>
        <fixed mkbound="0" mk="10" begin="0" count="10" />
        <fluid mkfluid="0" mk="1" begin="10" count="20" /></particles>"""
    constants = constants or """<constants><data2d value="false" /><gravity x="0" y="0" z="-9.81" />
        <cflnumber value="0.2" /><gamma value="7" /><rhop0 value="1000" /><dp value="0.01" />
        <h value="0.01" /><b value="1e5" /><massbound value="0.001" /><massfluid value="0.001" /></constants>"""
    parameters = parameters or """<parameters><parameter key="TimeMax" value="1" /></parameters>"""
    return f"<case><execution>{parameters}{particles}{constants}</execution></case>"


@pytest.mark.parametrize("name", CASES)
def test_real_case_xml_matches_case_bi4(vectors, name):
    x = cx.read_case_xml(vectors / f"{name}.xml")
    info, _ = pd.read_case_bi4(vectors / f"{name}.bi4")
    assert x.app == "GenCase v5.4.354.01 (07-04-2025)"
    assert x.particles.counts == info.counts and x.particles.np == info.case_np
    assert x.constants.data2d == info.data2d
    if info.data2d:
        assert x.constants.data2dposy == info.data2d_posy  # the solver compares exactly (B.3 rule 7)
    assert x.constants.dp == info.dp and x.constants.gamma == info.gamma and x.constants.rhop0 == info.rhop0
    # the XML carries the rounded text of the full-precision bi4 values (C.3)
    assert cx.fmt_natural(info.h, 11) == (vectors / f"{name}.xml").read_text().split('<h value="')[1].split('"')[0]
    assert x.constants.h == pytest.approx(info.h, rel=1e-10) and x.constants.b == pytest.approx(info.b, rel=1e-10)
    assert x.parameters.get_float("TimeMax") > 0 and x.parameters.get_int("StepAlgorithm") == 1
    assert x.parameters.domain.posmax[2] == cx.DomainValue("percent", 0.5)
    assert [(b.kind, b.mk, b.begin) for b in x.particles.blocks][0] == ("fixed", 10, 0)


def test_dambreak_3d_blocks(vectors):
    x = cx.read_case_xml(vectors / "CaseDambreak/CaseDambreak.xml")
    assert [(b.kind, b.mktype, b.mk, b.begin, b.count) for b in x.particles.blocks] == [
        ("fixed", 0, 10, 0, 39993), ("fixed", 1, 11, 39993, 2383), ("fixed", 10, 20, 42376, 810),
        ("fluid", 0, 1, 43186, 128310)]
    assert x.special is None and x.motion is not None
    infos = x.particles.mk_block_infos()
    assert [(i.ptype, i.mk, i.begin) for i in infos] == [(0, 10, 0), (0, 11, 39993), (0, 20, 42376), (3, 1, 43186)]
    assert pd.mk_from_id([0, 39993, 43185, 43186], infos).tolist() == [10, 11, 20, 1]
    x2 = cx.read_case_xml(vectors / "CaseDambreakVal2D/CaseDambreakVal2D.xml")
    assert x2.special is not None and x2.special.find("gauges") is not None


@pytest.mark.parametrize("name", CASES)
def test_number_formats_against_gencase_strings(vectors, name):
    text = (vectors / f"{name}.xml").read_text()
    info, _ = pd.read_case_bi4(vectors / f"{name}.bi4")
    consts = re.search(r"<constants>.*</constants>", text, re.DOTALL).group(0)
    for tag, v in (("h", info.h), ("b", info.b), ("massbound", info.massbound), ("massfluid", info.massfluid)):
        assert f'<{tag} value="{cx.fmt_natural(v, 11)}"' in consts
    for tag, v in (("dp", info.dp), ("gamma", info.gamma), ("rhop0", info.rhop0), ("cflnumber", 0.2)):
        assert f'<{tag} value="{cx.fmt_g(v)}"' in consts
    assert f'z="{cx.fmt_g(-9.81)}"' in consts


def test_fmt_natural_and_g_rules():
    assert cx.fmt_natural(0.014722431864335458) == "0.014722431864"
    assert cx.fmt_natural(162005.14285714287) == "162005.14286"
    assert cx.fmt_natural(1000 * 0.0085**3) == "0.000614125"
    assert cx.fmt_natural(1115537.142857143) == "1115537.1429"
    assert cx.fmt_natural(0.01414213562373095) == "0.014142135624"
    assert cx.fmt_natural(1000.0) == "1000" and cx.fmt_natural(0.0) == "0" and cx.fmt_natural(-2.5) == "-2.5"
    assert cx.fmt_natural(123456789012345.0) == "123456789012345"
    assert cx.fmt_g(0.0085) == "0.0085" and cx.fmt_g(1e-5) == "1e-05" and cx.fmt_g(1234567.0) == "1.23457e+06"
    assert cx.fmt_range_list([20, 10, 11]) == "10-11,20"
    assert cx.fmt_range_list([20, 10, 11, 12, 30]) == "10-12,20,30" and cx.fmt_range_list([]) == ""


@pytest.mark.parametrize("name", CASES)
def test_element_builders_reproduce_gencase_text(vectors, name):
    """<constants> and <particles> built from the parsed content equal GenCase's text byte for byte."""
    raw = (vectors / f"{name}.xml").read_text()
    x = cx.read_case_xml(vectors / f"{name}.xml")
    info, _ = pd.read_case_bi4(vectors / f"{name}.bi4")
    c = cx.Constants(data2d=info.data2d, gravity=x.constants.gravity, cflnumber=x.constants.cflnumber,
                     gamma=info.gamma, rhop0=info.rhop0, dp=info.dp, h=info.h, b=info.b, massbound=info.massbound,
                     massfluid=info.massfluid, data2dposy=info.data2d_posy)

    def indented(el) -> str:
        body = cx.tinyxml_string(el).split("\n", 1)[1].rstrip("\n")
        return "\n".join("        " + line for line in body.split("\n"))

    assert indented(cx.constants_element(c)) in raw
    assert indented(cx.particles_element(x.particles, info.case_pos_min, info.case_pos_max)) in raw


@pytest.mark.parametrize("name", CASES)
def test_tinyxml_serialisation_is_byte_identical(vectors, name):
    src = vectors / f"{name}.xml"
    tree = cx.parse_xml(src, keep_comments=True)
    assert cx.tinyxml_string(tree.getroot()) == src.read_text()


def test_parse_xml_errors_and_hardening(tmp_path):
    bad = _write(tmp_path, "<case>\n<execution>\n</case>\n")
    with pytest.raises(CaseError, match=r"Case\.xml:3: malformed XML: .*mismatch"):
        cx.parse_xml(bad)
    with pytest.raises(ReadError, match="not found"):
        cx.parse_xml(tmp_path / "nope.xml")
    bomb = _write(tmp_path, '<?xml version="1.0"?>\n<!DOCTYPE case [<!ENTITY a "aaaa">]>\n<case>&a;</case>\n')
    with pytest.raises(CaseError, match="entity"):
        cx.parse_xml(bomb)
    ext = _write(tmp_path, '<?xml version="1.0"?>\n<!DOCTYPE case SYSTEM "http://example.invalid/x.dtd">\n<case/>\n')
    assert cx.parse_xml(ext).getroot().tag == "case"  # no DTD fetched
    tree = cx.parse_xml(_write(tmp_path, "<a>\n  <!-- c -->\n  <b/>\n</a>"))
    assert [c.tag for c in tree.getroot()] == ["b"] and tree.getroot()[0].sourceline == 3


@pytest.mark.parametrize("particles, message", [
    ('<particles np="31" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1"><fixed mkbound="0" begin="0" count="10"/>'
     '<fluid mkfluid="0" begin="10" count="20"/></particles>', "does not match the header"),
    ('<particles np="30" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1"><fluid mkfluid="0" begin="0" count="20"/>'
     '<fixed mkbound="0" begin="20" count="10"/></particles>', "ordered fixed, moving"),
    ('<particles np="30" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1"><fixed mkbound="0" begin="0" count="5"/>'
     '<fixed mkbound="0" begin="5" count="5"/><fluid mkfluid="0" begin="10" count="20"/></particles>',
     "mkbound=0 is used by more than one"),
    ('<particles np="30" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1"><fixed mkbound="0" begin="1" count="10"/>'
     '<fluid mkfluid="0" begin="10" count="20"/></particles>', "begin=1, expected 0"),
    ('<particles np="30" nb="10" nbf="10" mkboundfirst="10"><fixed mkbound="0" begin="0" count="10"/>'
     '<fluid mkfluid="0" begin="10" count="20"/></particles>', "'mkfluidfirst' is missing"),
    ('<particles np="30" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1"><fixd mkbound="0" begin="0" count="10"/>'
     '</particles>', "unknown element"),
    ('<particles np="30" nb="10" nbf="10" mkboundfirst="10" mkfluidfirst="1"><fixed mkbound="0" begin="0" '
     'count="1.5"/></particles>', "not a valid integer"),
    ('<particles np="10" nb="10" nbf="0" mkboundfirst="10" mkfluidfirst="1"><moving mkbound="0" begin="0" '
     'count="10"/></particles>', "'refmotion' is missing"),
])
def test_particles_reader_checks(tmp_path, particles, message):
    p = _write(tmp_path, _case(particles=particles))
    with pytest.raises(CaseError, match=message) as exc:
        cx.read_case_xml(p)
    assert str(exc.value).startswith(f"{p}:1 <")


def test_floating_block(tmp_path):
    particles = """<particles np="10" nb="10" nbf="0" mkboundfirst="10" mkfluidfirst="1">
        <floating mkbound="1" mk="11" begin="0" count="10">
            <massbody value="2" /><masspart value="0.2" /><center x="1" y="2" z="3" />
            <inertia x="1" y="2" z="3" /><rotationDOF x="0" y="1" z="0" />
        </floating></particles>"""
    x = cx.read_case_xml(_write(tmp_path, _case(particles=particles)))
    f = x.particles.blocks[0].floating
    assert f.massbody == 2 and f.center == (1, 2, 3) and f.inertia[1] == (0, 2, 0) and f.rotation_dof == (0, 1, 0)
    el = cx.particles_element(x.particles, (0, 0, 0), (1, 1, 1))
    back = cx.read_particles(el)
    assert back.blocks[0].floating == f


def test_parameters_getters_active_and_errors(tmp_path):
    params = """<parameters>
        <parameter key="TimeMax" value="1.5" />
        <parameter key="Kernel" value="2" />
        <parameter key="XPeriodicIncY" value="0" active="false" />
        <parameter key="Flag" value="true" />
        <parameter key="DomainFixed" value="0:0:0:1:1:1" />
        <parameter key="Bad" value="1.0" />
        <_parameter key="Off" value="1" />
        <simulationdomain><posmin x="default - 10%" y="0.5" z="default-2" />
            <posmax z="default + 1" /></simulationdomain>
        </parameters>"""
    p = _write(tmp_path, _case(parameters=params))
    prm = cx.read_case_xml(p).parameters
    assert prm.get_float("TimeMax") == 1.5 and prm.get_int("Kernel") == 2 and prm.get_bool("Flag") is True
    assert not prm.has("XPeriodicIncY") and "Off" not in prm and prm.get_float("Missing", 3.0) == 3.0
    assert prm.get_floats("DomainFixed") == [0, 0, 0, 1, 1, 1]
    assert prm.get_choice("Kernel", {1: "cubic", 2: "wendland"}) == "wendland"
    with pytest.raises(CaseError, match=rf"{re.escape(str(p))}:7 <parameter>: .*'1.0' is not a valid integer"):
        prm.get_int("Bad")
    with pytest.raises(CaseError, match="'TimeOut' is missing"):
        prm.get_float("TimeOut")
    d = prm.domain
    assert d.posmin == (cx.DomainValue("percent", 0.1), cx.DomainValue("fixed", 0.5), cx.DomainValue("delta", 2))
    assert d.posmax[2].text(True) == "default + 1" and d.posmin[0].text(False) == "default - 10%"
    lo, hi = d.apply((0, 0, 0), (10, 10, 10))
    assert lo == [-1.0, 0.5, -2.0] and hi == [10, 10, 11]


@pytest.mark.parametrize("value, message", [
    ('x="default + 1"', "can only grow"), ('x="10%"', "needs 'default'"), ('x="abc"', "not a valid real"),
])
def test_simulation_domain_errors(tmp_path, value, message):
    params = f'<parameters><simulationdomain><posmin {value} /></simulationdomain></parameters>'
    with pytest.raises(CaseError, match=message):
        cx.read_case_xml(_write(tmp_path, _case(parameters=params)))


def test_constants_errors(tmp_path):
    consts = '<constants><data2d value="true" /><gravity x="0" y="0" z="-9.81" /></constants>'
    with pytest.raises(CaseError, match="<data2dposy> is missing"):
        cx.read_case_xml(_write(tmp_path, _case(constants=consts)))
    consts = '<constants><data2d value="maybe" /></constants>'
    with pytest.raises(CaseError, match="not a valid boolean"):
        cx.read_case_xml(_write(tmp_path, _case(constants=consts)))
