"""A model of the force pass's neighbour loop on a PART, on the CPU: why a splashed state costs more per step.

The force pass gives each particle one thread and visits its neighbour units (stencil rows of cells of h, culled by
the reach, as ``ForceTuning``'s defaults) cell by cell; in each cell the thread loops over the cell's particles and
runs the pair terms for those in support (``solver.passes``). A warp's 32 threads run in lockstep: at cell step c of a
row, the warp takes as many inner iterations as its busiest lane, and runs the pair terms at inner index k whenever
any lane has a neighbour there. This script replays that for sampled fluid warps of a PART (the file's particle order
is the solver's cell-sorted order) and prints, per warp: neighbours (all lanes), pair-term runs and their SIMT
efficiency (neighbours / (32 x runs)), loop iterations and a weighted issue estimate, for fluid warps (fluid and
boundary neighbours) and boundary warps (fluid neighbours), and the whole launch's estimate.

On SPHERIC Test 2 at dp 0.02 (PART at 0.4 s against the still column) the pair terms run 66 % more often for the
same neighbours, their SIMT efficiency falling from 0.59 to 0.37, and the launch's estimate grows by 44 %: in the
still lattice the lanes' neighbours fall at the same inner indices, after the impact they do not
(docs/PERFORMANCE.md). No GPU needed.

``--reductions`` replays the pair-once pass instead (``solver.passes_once``: the fluid rows ahead, the own row after
the particle) and counts, per warp reduction instruction (a lockstep step where some lane adds to a partner), the
lanes that add, the distinct partners, 32-byte sectors and 128-byte lines of ``acerho``, without and with
``ForceTuning.rotate``: how many lanes add to one address at once.

Usage::

    python3 benchmarks/loop_model.py PART.bi4 [PART.bi4 ...] [--warps 200] [--seed 0] [--reductions]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: SASS instructions per candidate iteration and per pair-term run of SPHERIC's variant (benchmarks/force_pass_ptx.py
#: --sass: ~12 for a candidate, ~47 more for a fluid particle's terms, ~15 for a boundary particle's continuity
#: term, ~30 per stencil row and key space for its reach and begin[] loads), for the issue estimate only
CANDIDATE_COST, TERMS_COST, WALL_TERMS_COST, ROW_COST = 12, 47, 15, 30


def _gap(p: np.ndarray, o: int, size: float) -> np.ndarray:
    """Distance from cell-local coordinates ``p`` to the slab of cells at offset ``o`` (solver.neighbours)."""
    return np.maximum(0.0, np.maximum(o * size - p, p - (o + 1) * size))


def _row_cells(pl: np.ndarray, ca: np.ndarray, dy: int, dz: int, h: float, ks2: float, dims: np.ndarray, space: int,
               begin: np.ndarray, from_own: bool = False) -> tuple:
    """The lanes' culled cells of stencil row (dy, dz) in key space ``space`` (up to 5 per lane, as the solver's row
    window; ``from_own``: from the lane's own cell on, as the pair-once pass's own row): (ok, x0, x1, row, valid, kc,
    b0, b1, rx): whether the row is in reach, its first and last x cell, its first key, which of the 5 cells are the
    lane's, their keys and particle ranges, and the x reach rx."""
    g2 = _gap(pl[:, 1], dy, h) ** 2 + _gap(pl[:, 2], dz, h) ** 2
    rx = np.sqrt(np.maximum(ks2 - g2, 0.0))
    x0 = np.maximum(np.floor((pl[:, 0] - rx) / h).astype(np.int64), -2)
    if from_own:
        x0 = np.zeros_like(x0)
    x0 = x0 + ca[:, 0]
    x1 = np.minimum(np.floor((pl[:, 0] + rx) / h).astype(np.int64), 2) + ca[:, 0]
    y, z = ca[:, 1] + dy, ca[:, 2] + dz
    ok = (g2 <= ks2) & (y >= 0) & (y < dims[1]) & (z >= 0) & (z < dims[2])
    x0, x1 = np.maximum(x0, 0), np.minimum(x1, dims[0] - 1)
    ok &= x0 <= x1
    row = space + dims[0] * (np.where(ok, y, 0) + dims[1] * np.where(ok, z, 0))
    cells = np.arange(5)
    valid = ok[:, None] & (cells[None, :] <= (x1 - x0)[:, None])
    kc = np.where(valid, (row + x0)[:, None] + cells[None, :], 0)  # the lane's c-th cell of the row
    nkeys = len(begin) - 1
    return ok, x0, x1, row, valid, kc, begin[kc], begin[np.minimum(kc + 1, nkeys)], rx


#: queue depths counted by :func:`model` (1 is the solver's loop)
QUEUE_DEPTHS = (1, 2, 3, 4)


def queue_runs(hits: np.ndarray, depth: int) -> int:
    """Pair-term runs of a warp whose lanes queue their hits (``hits``: lanes x lockstep steps, in loop order): at
    each step a lane adds its hit to its queue; when some lane then holds ``depth`` (a warp vote), the warp runs the
    terms once and every lane with a queued hit takes its oldest; the queues are emptied at the end. Depth 1 is the
    solver's loop (a run wherever any lane hits); a run takes at most one hit per lane, so the runs are never fewer
    than the busiest lane's hits."""
    queue = np.zeros(hits.shape[0], np.int64)
    runs = 0
    for step in hits.T:
        queue += step
        if queue.max() >= depth:
            runs += 1
            queue -= queue > 0
    return runs + int(queue.max(initial=0))


def model(part_file: Path, nwarps: int, seed: int, kind: str = "fluid", slab: bool = False) -> dict:
    """Replay the loop for ``nwarps`` random warps of the PART's fluid (``kind`` "fluid": fluid and boundary
    neighbours) or boundary particles ("bound": fluid neighbours only); totals per warp, and ``warps_total``, the
    launch's warps of that kind.

    Besides the solver's loop (``runs``, ``iterations``) it counts the pair-term runs of loops that would first mark
    each lane's hits and then run the terms over the marks: per cell (``runs_cellmask``: the warp's busiest lane per
    cell), per row of one key space (``runs_rowmask``), per stencil row of both key spaces (``runs_unitmask``) and
    over the whole stencil (``runs_whole``: a per-lane list of every neighbour), and for a loop that queues hits
    (``runs_queue`` K = 1..4, :func:`queue_runs`: a warp vote runs the terms once some lane holds K hits, every lane
    with one joining). ``slab``: the particles of each cell in x order and each lane's cells trimmed to the
    candidates whose x lies within the row's reach (the loop it would take if the sort ordered each cell by x; the
    pairs found are the same).
    """
    h, pos, fluid, cell, dims, nct, loc, begin, time = _sorted_part(part_file)
    ks2 = (2.0 * h) ** 2 * 1.0002  # the reach as solver.neighbours.row_window widens it
    if slab:  # each cell's particles in x order (a stable re-sort: the cells keep their rows)
        key = np.searchsorted(begin, np.arange(len(pos)), side="right") - 1
        order = np.lexsort((pos[:, 0], key))
        pos, fluid, cell, loc = pos[order], fluid[order], cell[order], loc[order]
    first_fluid = int(np.argmax(fluid))
    mine = np.arange(first_fluid, len(pos)) if kind == "fluid" else np.arange(first_fluid)
    warps = np.unique(mine // 32)
    warps_total = len(warps)
    warps = np.random.default_rng(seed).choice(warps, size=min(nwarps, len(warps)), replace=False)
    names = ("neighbours", "runs", "iterations", "runs_cellmask", "runs_rowmask", "runs_unitmask", "runs_whole")
    tot = dict.fromkeys(names, 0)
    queued = np.zeros(len(QUEUE_DEPTHS), np.int64)
    for w in warps:
        lanes = np.arange(w * 32, min(w * 32 + 32, len(pos)))
        lanes = lanes[fluid[lanes] == (kind == "fluid")]
        pl, ca = loc[lanes], cell[lanes]
        whole = np.zeros(len(lanes), np.int64)
        series = []  # the warp's hits, lanes x lockstep steps with any hit, in loop order
        for dz in range(-2, 3):
            for dy in range(-2, 3):
                unit = np.zeros(len(lanes), np.int64)
                for space in ((nct, 0) if kind == "fluid" else (nct,)):  # each unit's fluid, then its boundary
                    ok, x0, x1, row, valid, kc, b0, b1, rx = _row_cells(pl, ca, dy, dz, h, ks2, dims, space, begin)
                    if not ok.any():
                        continue
                    n = np.where(valid, b1 - b0, 0)
                    end = np.where(ok, begin[np.minimum(row + x1 + 1, 2 * nct)], 0)
                    # cell steps the while loop takes: up to the last cell that starts before the unit's end
                    steps = np.where(valid & (b0 < end[:, None]), 1, 0)
                    if slab and n.max() > 0:  # trim each cell to the candidates with |x_b - x_a| <= rx
                        k = np.arange(int(n.max()))
                        inside = k[None, None, :] < n[:, :, None]
                        xb = pos[np.where(inside, b0[:, :, None] + k, 0), 0]
                        xa = pos[lanes, 0][:, None, None]
                        lo = (inside & (xb < xa - rx[:, None, None])).sum(2)
                        hi = (inside & (xb <= xa + rx[:, None, None])).sum(2)
                        b0, n = b0 + lo, np.maximum(hi - lo, 0)
                    kmax = int(n.max())
                    if kmax == 0:
                        continue
                    idx = b0[:, :, None] + np.arange(kmax)[None, None, :]
                    inside = np.arange(kmax)[None, None, :] < n[:, :, None]
                    d = pos[np.where(inside, idx, 0)] - pos[lanes][:, None, None, :]
                    hit = inside & (np.einsum("lckx,lckx->lck", d, d) <= (2.0 * h) ** 2)
                    per_cell = hit.sum(2)  # lane x cell step
                    tot["neighbours"] += int(hit.sum())
                    steps_hit = hit.reshape(len(lanes), -1)  # lanes x lockstep steps (cell step, inner index)
                    busy = steps_hit.any(0)  # the steps where the solver's loop runs the terms
                    tot["runs"] += int(busy.sum())
                    series.append(steps_hit[:, busy])
                    tot["iterations"] += int(n.max(0).sum() + steps.max(0).sum())
                    tot["runs_cellmask"] += int(per_cell.max(0).sum())
                    tot["runs_rowmask"] += int(per_cell.sum(1).max())
                    unit += per_cell.sum(1)
                tot["runs_unitmask"] += int(unit.max(initial=0))
                whole += unit
        tot["runs_whole"] += int(whole.max(initial=0))
        if series:
            hits = np.concatenate(series, 1)
            queued += [queue_runs(hits, depth) for depth in QUEUE_DEPTHS]
    k = max(len(warps), 1)
    res = {name: v / k for name, v in tot.items()}
    res["runs_queue"] = {depth: float(q) / k for depth, q in zip(QUEUE_DEPTHS, queued, strict=True)}
    res["simt_efficiency"] = tot["neighbours"] / max(32 * tot["runs"], 1)
    rows = 25 if dims[1] > 1 else 5
    res["issue_estimate"] = res["iterations"] * CANDIDATE_COST + res["runs"] * (
        TERMS_COST if kind == "fluid" else WALL_TERMS_COST) + rows * (2 if kind == "fluid" else 1) * ROW_COST
    res["time"] = time
    res["warps"] = len(warps)
    res["warps_total"] = warps_total
    return res


def _sorted_part(part_file: Path) -> tuple:
    """The PART's solver-order arrays for the replays: (h, positions, fluid mask, cell, cell dims, nct, cell-local
    positions, begin of every key)."""
    from formats import partdata

    info, part = partdata.read_part(part_file)
    h = float(info.h)
    pos = np.asarray(next((a.data for a in part.extra_arrays if a.name == "RstPosd"), part.pos), np.float64)
    fluid = part.idp >= info.case_nfixed + info.case_nmoving + info.case_nfloat
    org = np.asarray(info.map_pos_min, np.float64)
    cell = np.floor((pos - org) / h).astype(np.int64)
    dims = cell.max(0) + 1
    nct = int(np.prod(dims))
    key = cell[:, 0] + dims[0] * (cell[:, 1] + dims[1] * cell[:, 2]) + np.where(fluid, nct, 0)
    if np.any(np.diff(key) < 0):
        raise SystemExit(f"{part_file}: particles not in cell order (not a PART written by this solver)")
    begin = np.searchsorted(key, np.arange(2 * nct + 1))
    return h, pos, fluid, cell, dims, nct, pos - org - cell * h, begin, float(part.time_step)


def reductions(part_file: Path, nwarps: int, seed: int, rotate: bool = False) -> dict:
    """Replay the pair-once pass's fluid loop (culled rows ahead of the particle, its own row after it) for
    ``nwarps`` random fluid warps and count, summed over its reduction instructions (the lockstep steps where some
    lane adds to a partner): ``lanes`` (the partners' shares added: each fluid pair once), ``partners``, ``sectors``
    (32 bytes: two ``acerho`` entries) and ``lines`` (128 bytes), and ``instructions``. ``rotate``: each lane starts
    every cell at its index mod 8 (``ForceTuning.rotate``)."""
    h, pos, fluid, cell, dims, nct, loc, begin, time = _sorted_part(part_file)
    ks2 = (2.0 * h) ** 2 * 1.0002
    first_fluid = int(np.argmax(fluid))
    warps = np.unique(np.arange(first_fluid, len(pos)) // 32)
    warps = np.random.default_rng(seed).choice(warps, size=min(nwarps, len(warps)), replace=False)
    tot = dict.fromkeys(("lanes", "partners", "sectors", "lines", "instructions"), 0)
    for w in warps:
        lanes = np.arange(w * 32, min(w * 32 + 32, len(pos)))
        lanes = lanes[fluid[lanes]]
        pl, ca = loc[lanes], cell[lanes]
        for dz in range(-2, 3):
            for dy in range(-2, 3):
                if dz < 0 or (dz == 0 and dy < 0):
                    continue  # the rows behind: their particles take the pair
                own = dz == 0 and dy == 0
                ok, _, _, _, valid, _, b0, b1, _ = _row_cells(pl, ca, dy, dz, h, ks2, dims, nct, begin, from_own=own)
                if not ok.any():
                    continue
                if own:  # the own cell from the particle on
                    b0[:, 0] = np.where(valid[:, 0], np.maximum(b0[:, 0], lanes + 1), b0[:, 0])
                n = np.where(valid, np.maximum(b1 - b0, 0), 0)
                kmax = int(n.max())
                if kmax == 0:
                    continue
                k = np.broadcast_to(np.arange(kmax)[None, None, :], (len(lanes), 5, kmax))
                if rotate:  # as the kernel: s = i & 7, reduced below the cell's count
                    s = np.broadcast_to((lanes & 7)[:, None], n.shape)
                    s = np.where(s >= n, s - n, s)
                    s = np.where(s >= n, 0, s)[:, :, None]
                    k = np.where(k + s >= n[:, :, None], k + s - n[:, :, None], k + s)
                idx = b0[:, :, None] + k
                inside = np.arange(kmax)[None, None, :] < n[:, :, None]
                d = pos[np.where(inside, idx, 0)] - pos[lanes][:, None, None, :]
                hit = inside & (np.einsum("lckx,lckx->lck", d, d) <= (2.0 * h) ** 2)
                for c in range(5):
                    for kk in np.flatnonzero(hit[:, c, :].any(0)):
                        j = idx[hit[:, c, kk], c, kk]
                        tot["instructions"] += 1
                        tot["lanes"] += len(j)
                        tot["partners"] += len(np.unique(j))
                        tot["sectors"] += len(np.unique(j // 2))
                        tot["lines"] += len(np.unique(j // 8))
    res = {name: float(v) for name, v in tot.items()}
    res["time"], res["warps"] = time, len(warps)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("parts", nargs="+", type=Path, help="Part_XXXX.bi4 files of one run")
    ap.add_argument("--warps", type=int, default=200, help="fluid warps sampled per PART")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--slab", action="store_true", help="cells in x order, lanes' cells trimmed to the row's x reach")
    ap.add_argument("--reductions", action="store_true",
                    help="the pair-once pass's reductions per warp instruction, without and with rotation")
    a = ap.parse_args(argv)
    if a.reductions:
        for f in a.parts:
            for rotate in (False, True):
                r = reductions(f, a.warps, a.seed, rotate)
                n = max(r["instructions"], 1.0)
                per = r["lanes"] / max(r["partners"], 1.0)
                print(f"{f.name} t={r['time']:.3f} s{', rotated' if rotate else ''}: per reduction instruction "
                      f"{r['lanes'] / n:.1f} lanes, {r['partners'] / n:.1f} partners, {r['sectors'] / n:.1f} "
                      f"sectors, {r['lines'] / n:.1f} lines; lanes per partner {per:.2f}")
        return 0
    for f in a.parts:
        total = {}
        for kind in ("fluid", "bound"):
            r = model(f, a.warps, a.seed, kind, slab=a.slab)
            total[kind] = r["issue_estimate"] * r["warps_total"]
            print(f"{f.name} t={r['time']:.3f} s, {kind} warps ({r['warps_total']}): per warp {r['neighbours']:.0f} "
                  f"neighbours, pair terms run {r['runs']:.0f} times (SIMT efficiency {r['simt_efficiency']:.3f}), "
                  f"{r['iterations']:.0f} loop iterations, issue estimate {r['issue_estimate']:.0f} instructions; "
                  f"pair-term runs over marked hits per cell / row / stencil row / whole stencil "
                  f"{r['runs_cellmask']:.0f} / {r['runs_rowmask']:.0f} / {r['runs_unitmask']:.0f} / {r['runs_whole']:.0f}; "
                  "with queues of depth " + " / ".join(f"{d}: {q:.0f}" for d, q in r["runs_queue"].items()))
        print(f"  whole launch: {total['fluid'] + total['bound']:.3e} instructions, "
              f"boundary warps {100 * total['bound'] / (total['fluid'] + total['bound']):.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
