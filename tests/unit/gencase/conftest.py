"""Fixtures of the gencase tests: the GenCase 5.4 reference cases as (definition, drawn particles) pairs.

``gc_vector`` replays the particles GenCase itself wrote for a vector case (shuffled, so the ordering is ours) as
the output of the drawing stage. That tests everything after drawing (ordering, blocks, constants, densities,
Case.xml, Case.bi4, the log) independently of the Drawer.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from gc_def_parts import GC_CONSTANTS

from formats import partdata


@dataclass
class VectorCase:
    """One reference case: paths, GenCase's particles and a draw function replaying them shuffled."""

    name: str
    folder: Path
    info: partdata.CaseInfo
    part: partdata.PartData
    is_fluid: np.ndarray
    mktype: np.ndarray

    @property
    def def_path(self) -> Path:
        return self.folder / f"{self.name}_Def.xml"

    def draw(self, defn, lattice):
        from gencase import DrawnParticles

        perm = np.random.default_rng(7).permutation(self.part.npok)
        return DrawnParticles(pos=self.part.pos[perm], is_fluid=self.is_fluid[perm], mktype=self.mktype[perm])


def _load(folder: Path) -> VectorCase:
    name = folder.name
    info, part = partdata.read_case_bi4(folder / f"{name}.bi4")
    xml = (folder / f"{name}.xml").read_text()
    is_fluid = np.zeros(part.npok, dtype=bool)
    mktype = np.zeros(part.npok, dtype=np.int64)
    for kind, mk, begin, count in re.findall(
        r'<(fixed|moving|floating|fluid) mk(?:bound|fluid)="(\d+)" mk="\d+" begin="(\d+)" count="(\d+)"', xml
    ):
        b, c = int(begin), int(count)
        is_fluid[b : b + c] = kind == "fluid"
        mktype[b : b + c] = int(mk)
    return VectorCase(name, folder, info, part, is_fluid, mktype)


@pytest.fixture(scope="session", params=["CaseDambreakVal2D", "CaseDambreak"])
def gc_vector(request: pytest.FixtureRequest, vectors: Path) -> VectorCase:
    """Each GenCase reference case in turn."""
    folder = vectors / request.param
    if not folder.is_dir():
        pytest.skip(f"vector folder missing: {folder}")
    return _load(folder)


@pytest.fixture(scope="session")
def gc_vector_2d(vectors: Path) -> VectorCase:
    """The 2-D reference case only (small: 21 001 particles)."""
    folder = vectors / "CaseDambreakVal2D"
    if not folder.is_dir():
        pytest.skip(f"vector folder missing: {folder}")
    return _load(folder)


def _make_def(tmp_path: Path, body: str = "", constants: str = GC_CONSTANTS, definition: str | None = None,
             execution: str = "", name: str = "Case_Def.xml", pre: str = "") -> Path:
    """Write a small _Def.xml (a 2-D box case unless parts are replaced)."""
    if definition is None:
        definition = """<definition dp="#Dp">
                <pointmin x="-0.1" y="0" z="-0.1" />
                <pointmax x="1.1" y="0" z="1.1" />
            </definition>"""
    if not pre:
        pre = '<predefinition><newvarcte Dp="0.05" /></predefinition>'
    if not body:
        body = """<setmkfluid mk="0" />
                    <drawbox><boxfill>solid</boxfill><point x="0" y="-1" z="0" /><size x="0.5" y="2" z="0.5" /></drawbox>"""
    text = f"""<?xml version="1.0" encoding="UTF-8" ?>
<case>
    <casedef>{constants}
        <mkconfig boundcount="240" fluidcount="9" />
        <geometry>
            {pre}
            {definition}
            <commands>
                <mainlist>
                    {body}
                </mainlist>
            </commands>
        </geometry>
    </casedef>
    <execution>{execution}
        <parameters>
            <parameter key="Visco" value="0.01" />
            <parameter key="TimeMax" value="1" />
            <parameter key="TimeOut" value="0.1" />
        </parameters>
    </execution>
</case>
"""
    p = tmp_path / name
    p.write_text(text)
    return p



@pytest.fixture
def gc_make_def():
    """``make(tmp_path, body=..., constants=..., definition=..., execution=..., name=..., pre=...) -> Path``."""
    return _make_def


@pytest.fixture
def gc_constants() -> str:
    """The ``<constantsdef>`` text gc_make_def writes by default (append further casedef sections to it)."""
    return GC_CONSTANTS
