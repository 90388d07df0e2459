"""benchmarks/loop_model.py replays the force pass's neighbour loop on a PART: it must find exactly the pairs within 2h
(the solver's culled rows of cells of h lose none, nor do cells trimmed to the x reach), and its counts must be
consistent (a warp runs the pair terms at least neighbours / 32 times, and marking or queueing hits first only
merges runs); its replay of the pair-once pass's reductions must add each fluid pair once, rotated or not, and
rotation must spread the lanes over more partners. A 2-D dam break at dp 0.05 on the CPU, 0.06 s (the column has
started to move)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "tests" / "physics"))
sys.path.insert(0, str(ROOT / "benchmarks"))
import loop_model
import validation as v

from formats.partdata import list_part_files, read_part


def test_loop_model_finds_every_pair(tmp_path: Path, reference: Path) -> None:
    r = v.dam_break(tmp_path, 0.05, 0.06, reference, tout=0.06)
    part_file = list_part_files(r.dirdata)[-1][1]
    info, part = read_part(part_file)
    pos = next(a.data for a in part.extra_arrays if a.name == "RstPosd")
    fluid = part.idp >= info.case_nfixed + info.case_nmoving + info.case_nfloat
    d2 = ((pos[fluid][:, None, :] - pos[None, :, :]) ** 2).sum(-1)
    pairs = int((d2 <= (2.0 * info.h) ** 2).sum())  # every fluid particle's neighbours, itself included
    for slab in (False, True):  # the x-trimmed cells must lose no pair either
        res = loop_model.model(part_file, nwarps=10**6, seed=0, slab=slab)  # every fluid warp
        assert round(res["neighbours"] * res["warps"]) == pairs
        assert res["runs"] * 32 >= res["neighbours"] and 0.0 < res["simt_efficiency"] <= 1.0
        assert res["iterations"] >= res["runs"]
        # marking hits first can only merge runs: whole stencil <= stencil rows <= rows <= cells <= the solver's loop
        assert (res["neighbours"] / 32 <= res["runs_whole"] <= res["runs_unitmask"] <= res["runs_rowmask"]
                <= res["runs_cellmask"] <= res["runs"])
        # a queue of depth 1 is the solver's loop; a run takes one hit per lane at most, so no queue beats the list
        queue = res["runs_queue"]
        assert queue[1] == res["runs"] and all(res["runs_whole"] <= q <= res["runs"] for q in queue.values())
    # the pair-once replay: each fluid pair added once (to the partner), rotated or not
    ff = d2[:, fluid] <= (2.0 * info.h) ** 2
    once_pairs = (int(ff.sum()) - int(fluid.sum())) // 2
    plain = loop_model.reductions(part_file, nwarps=10**6, seed=0)
    rotated = loop_model.reductions(part_file, nwarps=10**6, seed=0, rotate=True)
    for r in (plain, rotated):
        assert r["lanes"] == once_pairs
        assert r["lanes"] >= r["partners"] >= r["sectors"] >= r["lines"] > 0
    assert rotated["lanes"] / rotated["partners"] < plain["lanes"] / plain["partners"]
