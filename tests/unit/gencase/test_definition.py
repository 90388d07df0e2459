"""gencase.definition: reading _Def.xml files, GenCase's variables, and one clear error per kind of bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gc_def_parts import GC_CONSTANTS

from formats.errors import CaseError
from gencase.definition import describe_variables, load_definition


def test_reads_both_reference_cases(vectors: Path) -> None:
    d = load_definition(vectors / "CaseDambreak" / "CaseDambreak_Def", case_name="CaseDambreak")
    assert d.dp == 0.0085 and not d.data2d and d.pointref is None
    np.testing.assert_array_equal(d.pointmin, [-0.05, -0.05, -0.05])
    assert d.constantsdef.coefh == 1.0 and d.constantsdef.hdp is None and d.constantsdef.rhopgradient == 2
    assert (d.mkconfig.boundcount, d.mkconfig.fluidcount, d.mkconfig.mkboundfirst) == (240, 9, 10)
    # exactly the variable list GenCase 5.4 printed for this case (CaseDambreak.out)
    gencase_out = (vectors / "CaseDambreak" / "CaseDambreak.out").read_text()
    line = next(x for x in gencase_out.splitlines() if x.startswith("List of available variables"))
    assert describe_variables(d.evaluator) == line.strip()
    d2 = load_definition(vectors / "CaseDambreakVal2D" / "CaseDambreakVal2D_Def.xml")
    assert d2.case_name == "CaseDambreakVal2D" and d2.data2d and d2.data2dposy == 0.0
    assert d2.special is not None and d2.pointref.tolist() == [0.0, 0.0, 0.0]


def test_variables_dp_override_and_evars(tmp_path: Path, gc_make_def) -> None:
    p = gc_make_def(tmp_path, pre='<predefinition><newvar Dp="0.05" Size="2" /></predefinition>')
    d = load_definition(p)
    assert d.dp == 0.05 and d.evaluator.get("Dp") == 0.05 and d.case_name == "Case"
    assert load_definition(p, dp=0.02).dp == 0.02
    d = load_definition(p, evars={"Dp": 0.025})
    assert d.dp == 0.025 and d.evaluator.get("Size") == 2.0
    assert d.evaluator.exported() == {"VResId": 0.0, "Size": 2.0}


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"definition": '<definition><pointmin x="0" y="0" z="0" /><pointmax x="1" y="0" z="1" /></definition>'},
         r"Case_Def.xml:\d+ <definition>: missing required attribute 'dp'"),
        ({"definition": '<definition dp="#DpX"><pointmin x="0" y="0" z="0" /><pointmax x="1" y="0" z="1" />'
                        "</definition>"},
         r"Case_Def.xml:\d+ <definition>: attribute 'dp'.*undefined variable 'DpX' \(did you mean Dp"),
        ({"definition": '<definition dp="0.1"><pointmin x="0" y="0" z="0" /></definition>'},
         r"missing <pointmax"),
        ({"definition": '<definition dp="0.1"><pointmin x="0" y="0" z="0" /><pointmax x="-1" y="0" z="1" />'
                        "</definition>"},
         r"pointmax is below pointmin on x"),
        ({"constants": GC_CONSTANTS.replace("<cflnumber value=\"0.2\" />", "<cflnumber value=\"1.5\" />")},
         r"<cflnumber>: value 1.5 is invalid"),
        ({"constants": GC_CONSTANTS.replace("<_hdp", "<hdp")}, r"<hdp>: <coefh> and <hdp> both define h"),
        ({"constants": GC_CONSTANTS.replace("<gamma value=\"7\" />", "")}, r"missing required <gamma>"),
        ({"constants": GC_CONSTANTS.replace("auto=\"true\" />\n            <gamma", "/>\n            <gamma")},
         r"<hswl>: missing required attribute 'auto'"),
        ({"constants": GC_CONSTANTS.replace("<gamma", "<gama")},
         r"<gama>: unknown element <gama> in <constantsdef>; expected one of: lattice, gravity"),
        ({"constants": GC_CONSTANTS + "<patterns />"}, r"<patterns>: lattice patterns \(<patterns>\) is not supported yet"),
        ({"constants": GC_CONSTANTS + '<floatings><floating mkbound="1" rhopbody="500"><linearvel /></floating>'
                       "</floatings>"}, r"<linearvel>: <linearvel> \(imposed floating velocity/force time series\) is not"),
        ({"constants": GC_CONSTANTS + '<floatings><floating mkbound="1" /></floatings>'},
         r"a floating body needs rhopbody or <massbody value>"),
        ({"constants": GC_CONSTANTS + "<initials><velwave mkfluid=\"0\" /></initials>"},
         r"<velwave>: <initials><velwave> is not supported yet"),
        ({"execution": "<particles />"}, r"belongs to a Case.xml written by GenCase"),
        ({"pre": "<predefinition><drawbox /></predefinition>"}, r"<drawbox> is not allowed in <predefinition>"),
        ({"constants": GC_CONSTANTS.replace('<rhop0 value="1000" />', '<rhop0 value="1000" unit="kg" />')},
         r"Case_Def.xml:\d+: does not match the case schema: <rhop0> attribute 'unit': The attribute 'unit' is not"),
    ],
)
def test_bad_definitions(tmp_path: Path, kwargs: dict, pattern: str, gc_make_def) -> None:
    with pytest.raises(CaseError, match=pattern):
        load_definition(gc_make_def(tmp_path, **kwargs))


def test_malformed_and_missing_files(tmp_path: Path) -> None:
    p = tmp_path / "Bad_Def.xml"
    p.write_text("<case>\n<casedef>\n</case>\n")
    with pytest.raises(CaseError, match=r"Bad_Def.xml:3: malformed XML"):
        load_definition(p)
    with pytest.raises(CaseError, match="not found"):
        load_definition(tmp_path / "Missing_Def")
    p.write_text('<!DOCTYPE case [<!ENTITY x "boom">]><case>&x;</case>')
    with pytest.raises(CaseError, match="entit"):
        load_definition(p)


def test_disabled_elements_ignored_and_initials_read(tmp_path: Path, gc_make_def) -> None:
    extra = """<_floatings />
        <initials>
            <velocity mkfluid="0" x="1" y="0" z="0.5" />
            <velocity mkfluid="0-2" active="false" x="9" />
            <velocity mkfluid="1"><direction x="0" y="0" z="2" /><velocity v="3" /></velocity>
            <densityuniform mkfluid="0" rhop="1001"><onlypos><posmax z="0.2" /></onlypos></densityuniform>
            <velocity mkfluid="0"><direction x="2" y="0" z="0" /><velocity2 v="1" v2="3" z="1" z2="1.8" /></velocity>
        </initials>
        <motion><objreal ref="3"><begin mov="1" start="0" /></objreal></motion>"""
    d = load_definition(gc_make_def(tmp_path, constants=GC_CONSTANTS + extra))
    assert [(o.kind, o.mks) for o in d.initials] == [("velocity", (0,)), ("velocity", (1,)), ("densityuniform", (0,)),
                                                     ("velocity", (0,))]
    assert d.initials[3].profile == ((1.0, 1.0), (1.8, 3.0)) and d.initials[3].value.tolist() == [1.0, 0.0, 0.0]
    np.testing.assert_allclose(d.initials[1].value, [0, 0, 3])
    assert d.initials[2].posmax.tolist() == [np.inf, np.inf, 0.2]
    assert d.moving_mkbounds == (3,)
