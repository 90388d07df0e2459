"""benchmarks/spheric_test2.py --memory-only: the warm-up steps run (so every array and the cell table exist), then
the result is the memory report alone, without a timed run (on the CPU the GPU peak is None)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "benchmarks"))
import spheric_test2


def test_memory_only_stops_after_warmup(tmp_path: Path, reference: Path) -> None:
    template = reference / "benchmarks" / "SPHERIC_Test2_DamBreak3D_Def_template.xml"
    case = spheric_test2.generate(0.08, tmp_path, template)
    res = spheric_test2.measure(case, "cpu", steps=None, warmup=2, memory_only=True)
    assert res["memory_only"] and res["warmup_steps"] == 2
    assert res["particles"] == res["fluid"] + res["bound"] > 0
    assert res["peak_gpu_mem_bytes"] is None and "ms_per_step" not in res
