"""Time and peak memory of gencase on a box case of about N particles (default 5 million).

Usage: ``python benchmarks/gencase_speed.py [--particles 5e6] [--save bi] [--keep DIR]``. The case is a 3-D tank
(bottom and four walls) holding a water column, like CaseDambreak, with dp chosen for the requested count. The
generation runs in a child process so that its peak resident memory (ru_maxrss) is measured alone. Prints one JSON
line: particles, dp, seconds (whole run including writing Case.xml + Case.bi4), peak MiB.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEF = """<?xml version="1.0" encoding="UTF-8" ?>
<case>
    <casedef>
        <constantsdef>
            <gravity x="0" y="0" z="-9.81" />
            <rhop0 value="1000" />
            <hswl value="0" auto="true" />
            <gamma value="7" />
            <speedsystem value="0" auto="true" />
            <coefsound value="20" />
            <speedsound value="0" auto="true" />
            <coefh value="1.0" />
            <cflnumber value="0.2" />
        </constantsdef>
        <mkconfig boundcount="240" fluidcount="9" />
        <geometry>
            <definition dp="{dp!r}">
                <pointmin x="-0.05" y="-0.05" z="-0.05" />
                <pointmax x="2.05" y="1.05" z="1.05" />
            </definition>
            <commands>
                <mainlist>
                    <setshapemode>dp | bound</setshapemode>
                    <setmkfluid mk="0" />
                    <drawbox><boxfill>solid</boxfill><point x="0" y="0" z="0" /><size x="1" y="1" z="0.6" /></drawbox>
                    <setmkbound mk="0" />
                    <drawbox><boxfill>bottom | left | right | front | back</boxfill>
                        <point x="0" y="0" z="0" /><size x="2" y="1" z="1" /></drawbox>
                    <shapeout file="Tank" />
                </mainlist>
            </commands>
        </geometry>
    </casedef>
    <execution>
        <parameters>
            <parameter key="Visco" value="0.01" />
            <parameter key="TimeMax" value="1" />
            <parameter key="TimeOut" value="0.1" />
        </parameters>
    </execution>
</case>
"""


def _child(def_path: str, out: str, save: str) -> None:
    import gencase

    t0 = time.perf_counter()
    res = gencase.run(def_path, out, save=set(save.split(",")))
    dt = time.perf_counter() - t0
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"particles": res.particles.np, "dp": res.constants.dp, "seconds": round(dt, 2),
                      "peak_mib": round(peak_mib, 1)}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=float, default=5e6)
    ap.add_argument("--save", default="bi", help="comma-separated -save formats (bi, vtkall, vtkbound, vtkfluid)")
    ap.add_argument("--keep", type=Path, default=None, help="write the case here instead of a temporary folder")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(*a.child)
        return 0
    # fluid 1 x 1 x 0.6 plus walls: N ~ 0.6/dp^3 + 5 faces ~ (2+1+2*0.5... ) / dp^2
    dp = (0.6 / a.particles) ** (1.0 / 3.0)
    with tempfile.TemporaryDirectory() as tmp:
        folder = a.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        d = folder / "Box_Def.xml"
        d.write_text(DEF.format(dp=round(dp, 6)))
        out = folder / "out" / "Box"
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, __file__, "--child", str(d), str(out), a.save], capture_output=True,
                           text=True, check=False)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            print(r.stderr, file=sys.stderr)
            return r.returncode
        result = json.loads(r.stdout.strip().splitlines()[-1])
        result["process_seconds"] = round(wall, 2)
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
