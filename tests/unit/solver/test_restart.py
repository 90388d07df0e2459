"""-partbegin restart: the continued run equals the uninterrupted one, bit for bit on the CPU.

Why bit-identical is possible: every Part file stores the float64 positions, the Verlet n-1 state and step counter
(and the SPS stress), the map limits stay those of the original run, and the arrays keep the engine's cell order, so
the restarted engine repeats exactly the same floating-point operations in the same order. On the GPU the same holds
for one device and one Warp build with a force pass without atomics (``WARPSPH_FORCE_TUNING=pairs=all``, which the
test sets there: CUDA's default pair-once pass adds in the order the threads come); across devices only to float32
rounding.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from formats.errors import ConfigError
from formats.partdata import read_part, read_part_head
from solver import restart
from solver.api import run_case

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "physics"))
import cases


def _by_id(path: Path):
    _, p = read_part(path)
    o = np.argsort(p.idp)
    return p, p.pos[o], p.vel[o], p.rhop[o]


@pytest.mark.parametrize("algorithm", [1, 2])
def test_restart_equals_uninterrupted(tmp_path: Path, device: str, algorithm: int,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """Restart from PART 2 of 4 (Verlet across an Euler step, and Symplectic): PART 4 is identical."""
    if device != "cpu":
        monkeypatch.setenv("WARPSPH_FORCE_TUNING", "pairs=all")
    cf = cases.dam_break_2d(tmp_path / "case", dp=0.1, tmax=0.04, tout=0.01, params={"VerletSteps": "10"})
    full = run_case(cf.base, tmp_path / "full", device=device, StepAlgorithm=algorithm)
    assert full.parts == 5
    rs = run_case(cf.base, tmp_path / "rst", device=device, StepAlgorithm=algorithm,
                  partbegin=(2, None, str(tmp_path / "full" / "data")))
    assert rs.parts == 3  # PART 2 (the start) again, then 3 and 4
    assert read_part_head(tmp_path / "rst" / "data" / "Part_Head.ibi4").first_part == 2
    for k in (2, 3, 4):
        a, *xa = _by_id(tmp_path / "full" / "data" / f"Part_{k:04d}.bi4")
        b, *xb = _by_id(tmp_path / "rst" / "data" / f"Part_{k:04d}.bi4")
        assert a.time_step == b.time_step and a.step == b.step
        if device == "cpu":
            for u, v in zip(xa, xb, strict=True):
                assert np.array_equal(u, v), f"PART {k} differs after restart (max {np.abs(u - v).max()})"
        else:  # one GPU, one build: still deterministic; allow float32 rounding if a driver reorders
            for u, v in zip(xa, xb, strict=True):
                np.testing.assert_allclose(u, v, rtol=1e-5, atol=1e-6)


def test_restart_without_extras_is_dualsphysics_like(tmp_path: Path) -> None:
    """With -svextraparts:0 a restart only has Pos (float32), Vel, Rhop: it continues but is not exact."""
    cf = cases.dam_break_2d(tmp_path / "case", dp=0.1, tmax=0.03, tout=0.01)
    run_case(cf.base, tmp_path / "full", device="cpu", SaveExtraParts="0")
    st = restart.load_restart(tmp_path / "full" / "data", 1, _cfg(cf), read_part(tmp_path / "full" / "data" /
                                                                                "Part_0001.bi4")[0])
    assert not st.exact
    rs = run_case(cf.base, tmp_path / "rst", device="cpu", partbegin=(1, None, str(tmp_path / "full" / "data")))
    _, pa, *_ = _by_id(tmp_path / "full" / "data" / "Part_0003.bi4")
    _, pb, *_ = _by_id(tmp_path / "rst" / "data" / "Part_0003.bi4")
    assert rs.parts == 3
    assert np.abs(pa - pb).max() < 0.1 * cf.dp  # close: same physics from a slightly different state


def test_restart_into_its_own_folder_refused(tmp_path: Path) -> None:
    cf = cases.dam_break_2d(tmp_path / "case", dp=0.1, tmax=0.01, tout=0.01)
    run_case(cf.base, tmp_path / "full", device="cpu")
    with pytest.raises(ConfigError, match="another output folder"):
        run_case(cf.base, tmp_path / "full", device="cpu", partbegin=(1, None, str(tmp_path / "full" / "data")))


def test_extra_parts_rule() -> None:
    assert restart.extra_parts_rule("")(7) and not restart.extra_parts_rule("0")(0)
    r = restart.extra_parts_rule("5")
    assert r(10) and not r(11)
    assert restart.extra_parts_rule("1,4")(4) and not restart.extra_parts_rule("1,4")(2)


def _cfg(cf):
    from solver.config import load_case, load_config

    case, _, _ = load_case(cf.base)
    return load_config(case, {})


def test_restart_continues_partout(tmp_path: Path) -> None:
    """Excluded particles up to the restart PART are carried over, later ones follow: the restarted run's
    PartOut_000.obi4 lists the same PARTs, ids and reasons as the uninterrupted run's (RhopOutMax just above the
    initial densities excludes a few particles by density in every PART)."""
    from formats.partdata import read_partout

    cf = cases.dam_break_2d(tmp_path / "case", dp=0.1, tmax=0.1, tout=0.02, params={"RhopOutMax": "1002.6"})
    full = run_case(cf.base, tmp_path / "full", device="cpu")
    run_case(cf.base, tmp_path / "rst", device="cpu", partbegin=(3, None, str(tmp_path / "full" / "data")))
    _, a = read_partout(tmp_path / "full" / "data" / "PartOut_000.obi4")
    _, b = read_partout(tmp_path / "rst" / "data" / "PartOut_000.obi4")
    assert full.nout > 0 and {d.cpart for d in a} > {1, 2, 3} and max(d.cpart for d in a) > 3
    assert [(d.cpart, sorted(d.idp.tolist()), sorted(d.motive.tolist())) for d in a] == \
        [(d.cpart, sorted(d.idp.tolist()), sorted(d.motive.tolist())) for d in b]
    _, pa, *_ = _by_id(tmp_path / "full" / "data" / "Part_0005.bi4")
    _, pb, *_ = _by_id(tmp_path / "rst" / "data" / "Part_0005.bi4")
    assert np.array_equal(pa, pb)
