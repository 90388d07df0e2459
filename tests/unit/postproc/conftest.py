"""Fixtures of the postproc tests: synthetic data folders with analytic velocity fields."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from synth import rotating, uniform, write_case


@pytest.fixture
def rot3d(tmp_path: Path) -> tuple[Path, dict]:
    """3-D box 0.4 m of fluid (dp 0.02) in solid-body rotation, 3 PARTs, with Part_Head.ibi4."""
    d = tmp_path / "rot" / "data"
    return d, write_case(d, rotating, dp=0.02)


@pytest.fixture
def uni3d(tmp_path: Path) -> tuple[Path, dict]:
    """3-D box of fluid (dp 0.04) with a uniform velocity."""
    d = tmp_path / "uni" / "data"
    return d, write_case(d, uniform, dp=0.04)
