"""The gencase CLI: GenCase 5.4 syntax, and bad input giving one clear line, exit code != 0 and no partial output."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from gencase.cli import main

FLUID_AND_TANK = """<setmkfluid mk="0" />
    <drawbox><boxfill>solid</boxfill><point x="0" y="-1" z="0" /><size x="0.5" y="2" z="0.5" /></drawbox>
    <setmkbound mk="0" />
    <drawbox><boxfill>bottom | left | right</boxfill><point x="0" y="-1" z="0" /><size x="1" y="2" z="1" /></drawbox>"""


def _files(folder: Path) -> set[str]:
    return {p.name for p in folder.rglob("*")} if folder.exists() else set()


def test_dambreak_command_line(vectors: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``gencase CaseDambreakVal2D_Def out/CaseDambreakVal2D -save:all`` as in the DualSPHysics scripts."""
    src = tmp_path / "CaseDambreakVal2D_Def.xml"
    shutil.copy(vectors / "CaseDambreakVal2D" / src.name, src)
    out = tmp_path / "CaseDambreakVal2D_out"
    assert main([str(tmp_path / "CaseDambreakVal2D_Def"), f"{out}/CaseDambreakVal2D", "-SAVE:ALL"]) == 0
    assert _files(out) == {f"CaseDambreakVal2D{s}" for s in (".xml", ".bi4", ".out", "_All.vtk", "_Bound.vtk",
                                                             "_Fluid.vtk")}
    stdout = capsys.readouterr().out
    assert "Total particles: 21,001 (bound=1001 (fx=1001 mv=0 ft=0) fluid=20000)" in stdout
    assert stdout.rstrip().endswith("Finished execution (code=0).")


def test_option_forms(tmp_path: Path, gc_make_def) -> None:
    """``.xml`` optional, ``*`` in the output name, -save:none, -dp:, case-insensitive options."""
    d = gc_make_def(tmp_path, body=FLUID_AND_TANK, name="Box_Def.xml")
    assert main([str(d), str(tmp_path / "o1" / "*_x"), "-save:none", "-Dp:0.1"]) == 0
    assert _files(tmp_path / "o1") == {"Box_Def_x.xml", "Box_Def_x.bi4", "Box_Def_x.out"}
    assert main([str(tmp_path / "Box_Def"), str(tmp_path / "o2" / "B"), "-save:-all,+vtkfluid"]) == 0
    assert "B_Fluid.vtk" in _files(tmp_path / "o2") and "B_All.vtk" not in _files(tmp_path / "o2")


def _fails(argv: list[str], capsys: pytest.CaptureFixture, pattern: str, code: int = 1) -> None:
    assert main(argv) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert pattern in err, err


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"definition": '<definition><pointmin x="0" y="0" z="0" /><pointmax x="1" y="0" z="1" /></definition>'},
         "missing required attribute 'dp'"),
        ({"body": '<setmkfluid mk="0" /><drawbox><boxfill>solid</boxfill><point x="#Nope" y="0" z="0" />'
                  '<size x="1" y="1" z="1" /></drawbox>'}, "undefined variable 'Nope'"),
        ({"body": '<setmkfluid mk="0" /><drawbx />'}, "drawbx"),
        ({"body": '<setmkbound mk="0" /><drawfilestl file="missing.stl" />'}, "missing.stl"),
        ({"body": '<setmkfluid mk="0" /><drawbox><boxfill>solid</boxfill><point x="5" y="-1" z="5" />'
                  '<size x="1" y="2" z="1" /></drawbox>'}, "created no particles inside the domain"),
    ],
)
def test_bad_input_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture, kwargs: dict, pattern: str, gc_make_def) -> None:
    d = gc_make_def(tmp_path, **kwargs)
    out = tmp_path / "out"
    _fails([str(d), str(out / "Case")], capsys, pattern)
    assert not out.exists()


def test_malformed_xml(tmp_path: Path, capsys: pytest.CaptureFixture, gc_make_def) -> None:
    d = tmp_path / "M_Def.xml"
    d.write_text("<case><casedef></case>")
    _fails([str(d), str(tmp_path / "out" / "M")], capsys, "M_Def.xml:1: malformed XML")
    assert not (tmp_path / "out").exists()


def test_bad_option_is_a_usage_error(tmp_path: Path, capsys: pytest.CaptureFixture, gc_make_def) -> None:
    d = gc_make_def(tmp_path, body=FLUID_AND_TANK)
    _fails([str(d), str(tmp_path / "o" / "C"), "-sav:all"], capsys, "-save", code=2)
    _fails([str(d), str(tmp_path / "o" / "C"), "-save:vtkal"], capsys, "vtkall", code=2)
    _fails([str(d), str(tmp_path / "o" / "C"), "-clean"], capsys, "not supported yet", code=2)
    assert not (tmp_path / "o").exists()


def test_unwritable_output_and_existing_files(tmp_path: Path, capsys: pytest.CaptureFixture, gc_make_def) -> None:
    """A file in the way of the output folder fails cleanly; existing outputs are kept unless -overwrite."""
    d = gc_make_def(tmp_path, body=FLUID_AND_TANK)
    blocker = tmp_path / "blocker"
    blocker.write_text("mine")
    _fails([str(d), str(blocker / "sub" / "Case")], capsys, "blocker")
    assert blocker.read_text() == "mine"

    out = tmp_path / "out"
    out.mkdir()
    (out / "Case.xml").write_text("mine")
    _fails([str(d), str(out / "Case"), "-save:all"], capsys, "refusing to overwrite")
    assert _files(out) == {"Case.xml"} and (out / "Case.xml").read_text() == "mine"
    assert main([str(d), str(out / "Case"), "-overwrite"]) == 0
    assert (out / "Case.xml").read_text().startswith("<?xml")


def test_output_may_not_replace_the_definition(tmp_path: Path, capsys: pytest.CaptureFixture, gc_make_def) -> None:
    """``gencase Case`` (config_inout) would write Case.xml over its own input: refused even with -overwrite."""
    d = gc_make_def(tmp_path, body=FLUID_AND_TANK, name="Case.xml")
    before = d.read_text()
    _fails([str(tmp_path / "Case"), "-overwrite"], capsys, "would replace the input definition")
    assert d.read_text() == before and _files(tmp_path) == {"Case.xml"}


def test_help_and_version(capsys: pytest.CaptureFixture) -> None:
    assert main(["-h"]) == 0 and "-save" in capsys.readouterr().out
    assert main(["-ver"]) == 0 and "GenCase" in capsys.readouterr().out


def test_printf_goes_to_the_log(tmp_path: Path, capsys: pytest.CaptureFixture, gc_make_def) -> None:
    """<printf> text appears on stdout and in <out>.out, as GenCase prints it."""
    body = '<printf text="Hello [Dp*100] cm" />\n' + FLUID_AND_TANK
    d = gc_make_def(tmp_path, body=body)
    assert main([str(d), str(tmp_path / "o" / "C"), "-save:none"]) == 0
    assert "Hello 5 cm" in capsys.readouterr().out
    assert "Hello 5 cm" in (tmp_path / "o" / "C.out").read_text()


def test_relative_paths_as_in_the_scripts(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, gc_make_def) -> None:
    """``gencase Case_Def Case_out/Case`` run from the case folder (relative names, as the .sh scripts do)."""
    gc_make_def(tmp_path, body=FLUID_AND_TANK)
    monkeypatch.chdir(tmp_path)
    assert main(["Case_Def", "Case_out/Case", "-save:all"]) == 0
    assert _files(tmp_path / "Case_out") == {f"Case{s}" for s in (".xml", ".bi4", ".out", "_All.vtk", "_Bound.vtk",
                                                                  "_Fluid.vtk")}
