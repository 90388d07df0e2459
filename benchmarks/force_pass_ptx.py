"""PTX of SPHERIC Test 2's force-pass variant for an H100 (sm_90), made by Warp's NVRTC on a machine without a GPU:
its loops' static sizes and its special-function ops, to compare code changes between GPU sessions.

The force pass is bound by the instructions it issues (Nsight Compute, docs/PERFORMANCE.md), so fewer instructions
on the per-candidate and per-neighbour paths is what a change must show before it is timed on a GPU. PTX is NVRTC's
optimised output before ptxas; the SASS the GPU runs (``benchmarks/gpu_session.sh sass``) follows it closely.

With ``--sass`` the PTX is also assembled for sm_90 by a ``ptxas`` at least as new as NVRTC (``--ptxas``, default
``$PTXAS`` or the one on PATH) and disassembled by ``cuobjdump`` (``--cuobjdump``, ``$CUOBJDUMP``): registers,
spilled bytes and, per SASS loop, its instructions, special-function ops (MUFU) and local-memory (spill) accesses:
the code the GPU runs, still without a GPU (ptxas and cuobjdump come in NVIDIA's nvidia-cuda-nvcc and
nvidia-cuda-cuobjdump wheels).

Usage::

    python3 benchmarks/force_pass_ptx.py [--tune loop=rows,cull=1] [--out DIR] [--dump] [--sass]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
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

    tuning = ForceTuning.parse(tune)
    if tuning.pairs == "once":
        from solver.passes_once import pairs_once_pass

        kernel = pairs_once_pass(Wendland, Artificial, Molteni, Dbc, 3, 2, tuning=tuning)
    else:
        kernel = force_pass(Wendland, Artificial, Molteni, NoShifting, Dbc, 3, 2, tuning=tuning)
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


def sass(ptx_path: Path, ptxas: str, cuobjdump: str) -> dict:
    """Assemble the PTX for sm_90 and analyse the SASS: ptxas's resource line and every backward-branch loop."""
    text = ptx_path.read_bytes().replace(b"\0", b"")  # NVRTC's PTX ends in a NUL that ptxas rejects
    clean = ptx_path.with_suffix(".clean.ptx")
    clean.write_bytes(text)
    cubin = ptx_path.with_suffix(".cubin")
    res = subprocess.run([ptxas, "-arch=sm_90", "-v", str(clean), "-o", str(cubin)], capture_output=True, text=True,
                         check=False)
    if res.returncode != 0:
        raise SystemExit(f"ptxas failed: {res.stderr.strip()[-400:]}")
    info = " ".join(line.split("info    : ")[-1].strip() for line in res.stderr.splitlines()
                    if "registers" in line or "spill" in line)
    dump = subprocess.run([cuobjdump, "-sass", str(cubin)], capture_output=True, text=True, check=True).stdout
    code = []  # (address, instruction)
    for line in dump.splitlines():
        m = re.match(r"\s*/\*([0-9a-f]{4,})\*/\s+(.*?)\s*;", line)
        if m:
            code.append((int(m.group(1), 16), m.group(2)))
    index = {addr: k for k, (addr, _) in enumerate(code)}
    loops = []
    for k, (addr, ins) in enumerate(code):
        m = re.search(r"\bBRA\b.*?(0x[0-9a-f]+)", ins)
        if m and int(m.group(1), 16) < addr and int(m.group(1), 16) in index:
            body = [i for _, i in code[index[int(m.group(1), 16)]:k + 1]]
            loops.append({"start": hex(int(m.group(1), 16)), "instructions": len(body),
                          "mufu": sum("MUFU" in i for i in body),
                          "local": sum(bool(re.search(r"\b(LDL|STL)\b", i)) for i in body)})
    return {"resources": info, "instructions": len(code), "loops": sorted(loops, key=lambda x: x["instructions"])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tune", default="", help="ForceTuning, e.g. loop=rows,cull=1 (default: the defaults)")
    ap.add_argument("--out", default=None, help="keep the .cu and .ptx here")
    ap.add_argument("--dump", action="store_true", help="print the PTX")
    ap.add_argument("--sass", action="store_true", help="also assemble it and analyse the SASS (see above)")
    ap.add_argument("--ptxas", default=os.environ.get("PTXAS") or shutil.which("ptxas") or "ptxas")
    ap.add_argument("--cuobjdump", default=os.environ.get("CUOBJDUMP") or shutil.which("cuobjdump") or "cuobjdump")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ptx_") as tmp:
        out = Path(a.out) if a.out else Path(tmp)
        ptx_path = compile_ptx(a.tune, out)
        ptx = ptx_path.read_text(encoding="utf-8")
        sass_report = sass(ptx_path, a.ptxas, a.cuobjdump) if a.sass else None
    if a.dump:
        print(ptx)
    r = analyse(ptx)
    print(f"PTX instructions: {r['instructions']}, special-function ops: {r['sfu']}")
    for loop in r["loops"]:
        print(f"  loop {loop['label']}: {loop['instructions']} instructions, {loop['sfu']} special-function ops")
    if sass_report:
        print(f"SASS (sm_90): {sass_report['instructions']} instructions; {sass_report['resources']}")
        for loop in sass_report["loops"]:
            print(f"  loop at {loop['start']}: {loop['instructions']} instructions, {loop['mufu']} MUFU, "
                  f"{loop['local']} local-memory accesses")
    return 0


if __name__ == "__main__":
    sys.exit(main())
