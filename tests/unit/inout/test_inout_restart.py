"""-partbegin with inout zones: the continued run equals the uninterrupted one, particles and flow accounting.

The PART stores the particle codes (zone membership of the buffer particles, ``RstCode``) and the zones write their
host state beside it (``InOut_Rst_XXXX.json``: counters, flow-correction history, next id, the imposed coefficients
the last step left); with the solver's own exact-restart extras the CPU repeats the same operations bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from formats.errors import CaseError, ReadError
from formats.partdata import read_part
from solver.api import run_case

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "open_channel_2d" / "OpenChannel2D_Def.xml"


@pytest.fixture(scope="module")
def channel(tmp_path_factory) -> Path:
    """The open-channel example (velocity inlet + outlet zones, 2-D), generated once."""
    import gencase

    base = tmp_path_factory.mktemp("channel") / "case" / "OpenChannel2D"
    gencase.run(EXAMPLE, base, overwrite=True)
    return base


@pytest.mark.parametrize("algorithm", ["1", "2"])
def test_restart_with_zones_equals_uninterrupted(tmp_path: Path, channel: Path, algorithm: str) -> None:
    opts = {"TimeMax": "0.02", "TimeOut": "0.005", "StepAlgorithm": algorithm}
    full = run_case(channel, tmp_path / "full", device="cpu", **opts)
    assert full.parts == 5 and (tmp_path / "full" / "data" / "InOut_Rst_0002.json").is_file()
    rs = run_case(channel, tmp_path / "rst", device="cpu", partbegin=(2, None, str(tmp_path / "full" / "data")),
                  **opts)
    assert rs.parts == 3
    _, a = read_part(tmp_path / "full" / "data" / "Part_0004.bi4")
    _, b = read_part(tmp_path / "rst" / "data" / "Part_0004.bi4")
    assert int(a.idp.max()) >= 7000  # the inlet created particles beyond the case's own
    for name in ("idp", "pos", "vel", "rhop"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    flows_a = (tmp_path / "full" / "InOut_Flow.csv").read_text().splitlines()
    flows_b = (tmp_path / "rst" / "InOut_Flow.csv").read_text().splitlines()
    assert flows_a == flows_b  # the rows before the restart are carried over, the later ones equal


def test_restart_with_zones_needs_their_state(tmp_path: Path, channel: Path) -> None:
    """Without the zones' state file, or from a PART without particle codes, the restart is refused by name."""
    opts = {"TimeMax": "0.01", "TimeOut": "0.005"}
    run_case(channel, tmp_path / "full", device="cpu", **opts)
    data = tmp_path / "full" / "data"
    (data / "InOut_Rst_0001.json").unlink()
    with pytest.raises(ReadError, match="InOut_Rst_0001.json: not found"):
        run_case(channel, tmp_path / "r1", device="cpu", partbegin=(1, None, str(data)), **opts)
    run_case(channel, tmp_path / "plain", device="cpu", SaveExtraParts="0", **opts)
    with pytest.raises(CaseError, match="RstCode"):
        run_case(channel, tmp_path / "r2", device="cpu", partbegin=(1, None, str(tmp_path / "plain" / "data")),
                 **opts)
    assert not (tmp_path / "r1").exists() and not (tmp_path / "r2").exists()  # nothing written
