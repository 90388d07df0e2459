"""PTX of SPHERIC Test 2's force-pass variant for an H100 (sm_90), made by Warp's NVRTC on a machine without a GPU:
its loops' static sizes and its special-function ops, to compare code changes between GPU sessions.

The force pass is bound by the instructions it issues (Nsight Compute, docs/PERFORMANCE.md), so fewer instructions
on the per-candidate and per-neighbour paths is what a change must show before it is timed on a GPU. PTX is NVRTC's
optimised output before ptxas; the SASS the GPU runs (``benchmarks/gpu_session.sh sass``) follows it closely.

Usage::

    python3 benchmarks/force_pass_ptx.py [--tune loop=rows,cull=1] [--out DIR] [--dump]
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: PTX opcodes executed by the special-function unit (a quarter of the FP32 rate on an H100)
SFU_OPS = ("div.approx", "sqrt.approx", "rcp.approx", "rsqrt.approx", "ex2.approx", "lg2.approx")


def compile_ptx(tune: str, out: Path) -> Path:
    """Build the variant (Wendland, artificial, Molteni, no shifting, DBC, 3-D, cells of h) and return its PTX."""
    import warp as wp

    wp.config.quiet = True
    wp.init()
    from solver.passes import ForceTuning, force_pass
    from solver.physics.boundary import Dbc
    from solver.physics.ddt import Molteni
    from solver.physics.shifting import NoShifting
    from solver.physics.smoothing import Wendland
    from solver.physics.viscosity import Artificial

    kernel = force_pass(Wendland, Artificial, Molteni, NoShifting, Dbc, 3, 2, tuning=ForceTuning.parse(tune))
    return Path(wp.compile_aot_module(kernel.module, arch=90, module_dir=out, use_ptx=True)[0])


def analyse(ptx: str) -> dict:
    """Instruction count, the static size of every loop (label to its backward branch) and SFU ops per loop."""
    instr: list[str] = []
    labels: dict[str, int] = {}
    for line in (raw.strip() for raw in ptx.splitlines()):
        m = re.match(r"^(\$L__\w+):", line)
        if m:
            labels[m.group(1)] = len(instr)
        elif line.endswith(";") and not line.startswith(("//", ".")):
            instr.append(line)
    loops = []
    for n, line in enumerate(instr):
        m = re.search(r"bra(?:\.uni)?\s+(\$L__\w+);", line)
        if m and labels.get(m.group(1), n + 1) <= n:
            body = instr[labels[m.group(1)]:n + 1]
            loops.append({"label": m.group(1), "instructions": len(body),
                          "sfu": sum(any(op in b for op in SFU_OPS) for b in body)})
    return {"instructions": len(instr), "sfu": sum(any(op in b for op in SFU_OPS) for b in instr),
            "loops": sorted(loops, key=lambda x: x["instructions"])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tune", default="", help="ForceTuning, e.g. loop=rows,cull=1 (default: the defaults)")
    ap.add_argument("--out", default=None, help="keep the .cu and .ptx here")
    ap.add_argument("--dump", action="store_true", help="print the PTX")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ptx_") as tmp:
        out = Path(a.out) if a.out else Path(tmp)
        ptx = compile_ptx(a.tune, out).read_text(encoding="utf-8")
    if a.dump:
        print(ptx)
    r = analyse(ptx)
    print(f"PTX instructions: {r['instructions']}, special-function ops: {r['sfu']}")
    for loop in r["loops"]:
        print(f"  loop {loop['label']}: {loop['instructions']} instructions, {loop['sfu']} special-function ops")
    return 0


if __name__ == "__main__":
    sys.exit(main())
