"""SPHERIC Test 2 (3-D dam break on a box, Kleefsman et al.) on the GPU: ms per step, steps for 4 s, peak GPU memory,
bytes per particle and the step's pieces (interaction, dt, update, sort, output), as JSON for docs/PERFORMANCE.md.

The case is the public benchmark's ``SPHERIC_Test2_DamBreak3D_Def_template.xml`` (``shared/reference/benchmarks``)
with ``resolutionPlaceholder`` replaced by ``--dp``, generated with our gencase and run by our solver through its
normal entry point (the same code path as ``warpsph``), so the figure is what a user gets. DualSPHysics 5.4's published
figures on an H100 80GB HBM3 (0.97 / 3.78 / 14.52 ms per step at 0.26 / 1.37 / 4.99 M particles) are averages over
the whole 4 s; a run of ``--steps N`` covers only the first, compact instants, and the JSON says which was measured.

Usage (never in CI)::

    python3 benchmarks/spheric_test2.py --dp 0.02 --steps 2000 --json out.json
    python3 benchmarks/spheric_test2.py --dp 0.01 --full --json out.json     # the whole 4 s
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = "SPHERIC_Test2_DamBreak3D_Def_template.xml"
PUBLISHED = {0.02: (263_022, 0.97), 0.01: (1_371_858, 3.78), 0.006: (4_989_696, 14.52)}


def _find_template(explicit: str | None) -> Path:
    cands = [Path(explicit)] if explicit else []
    cands += [ROOT.parent / "shared" / "reference" / "benchmarks" / TEMPLATE, ROOT / "benchmarks" / TEMPLATE]
    for c in cands:
        if c.is_file():
            return c
    raise SystemExit(f"benchmark template {TEMPLATE} not found (tried {', '.join(map(str, cands))}); pass --template")


def generate(dp: float, work: Path, template: Path) -> Path:
    """Write the _Def.xml at ``dp`` and run our gencase on it; return the case path without extension."""
    from gencase.cli import main as gencase_main

    text = template.read_text(encoding="utf-8").replace("resolutionPlaceholder", repr(dp))
    # the case runs DBC (Boundary=1): the <normals> block only feeds mDBC, and our gencase does not read its
    # <distanceh>/<geometryfile> form yet, so it is left out (the particles are unchanged)
    text = re.sub(r"<normals>.*?</normals>", "", text, flags=re.DOTALL)
    definition = work / "SphericTest2_Def.xml"
    definition.write_text(text, encoding="utf-8")
    out = work / "out" / "SphericTest2"
    code = gencase_main([str(definition.with_suffix("")), str(out)])
    if code != 0:
        raise SystemExit(f"gencase failed with code {code}")
    return out


def _time_parts(sim, device: str, reps: int) -> dict[str, float]:
    """ms per call of the step's pieces, each timed alone over ``reps`` synchronised repetitions: the interaction,
    the dt reduction, (Verlet) the update and the cell sort (with the pre-interaction pass). Repeating them changes
    nothing that is measured after them (the interaction and dt are recomputed from the same state; the updates move
    the particles ``reps`` steps on with the same forces; the state is not used after the timing)."""
    import warp as wp

    from solver.state import CF_DT, CI_FROZEN

    ci, cf = sim._read_ctl()  # a run that reached its end leaves the launches frozen (no-ops)
    ci[CI_FROZEN] = 0
    sim._write_ctl(ci, cf)
    # in the step's order: the dt reduction and the update read the interaction's acerho, which the sort's gather
    # buffers overwrite (solver.state work block), so the sort comes last
    parts = {"interaction": sim.interact, "dt_reduction": lambda: sim.timestep.compute(sim.state, CF_DT)}
    if hasattr(sim.integrator, "update"):
        parts["update"] = sim.integrator.update
    parts["sort_and_cells"] = sim.sort
    out = {}
    for name, fn in parts.items():
        fn()
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        wp.synchronize_device(device)
        out[name] = 1000.0 * (time.perf_counter() - t0) / reps
    return out


def _op_name(op) -> str:
    """A recorded operation's name: the kernel's key (``wp.launch(record_cmd=True)``) or the function's name."""
    launch = getattr(op, "__self__", None)
    if launch is not None and hasattr(launch, "kernel"):
        return str(launch.kernel.key).replace("_make_gather__locals__", "")
    return getattr(getattr(op, "func", op), "__name__", "op")


def _time_sort_ops(sim, device: str, reps: int) -> dict[str, float]:
    """ms per operation of one cell sort (keys, radix sort, begin[], each field's gather and copy back, the
    pre-interaction pass), in order: the sort's record timed as growing prefixes, each op's cost the difference of
    two prefixes (an op repeated alone would see input it never sees in a run, e.g. already sorted keys). The
    gathers take the fields in ``state.sorted_fields()`` order. Leaves the state scrambled: call it last."""
    import warp as wp

    ops = sim.launcher.record(lambda: sim._sort_launches(True))
    out: dict[str, float] = {}
    prev = 0.0
    for m in range(1, len(ops) + 1):
        for op in ops[:m]:
            op()
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        for _ in range(reps):
            for op in ops[:m]:
                op()
        wp.synchronize_device(device)
        t = 1000.0 * (time.perf_counter() - t0) / reps
        out[f"{m - 1:02d}_{_op_name(ops[m - 1])}"] = t - prev
        prev = t
    return out


def measure(case: Path, device: str, steps: int | None, warmup: int, overrides: dict[str, str] | None = None,
            tuning=None, reps: int = 20, partbegin: tuple[int, Path] | None = None, sort_reps: int = 50,
            memory_only: bool = False) -> dict:
    """Run the case and time it; ``steps`` None runs the whole TimeMax; ``overrides`` are solver options
    (e.g. ``{"CellMode": "half"}``) as the command line would give them; ``tuning`` a ForceTuning; ``partbegin``
    (N, data folder) starts from that run's Part_N instead of the case (``-partbegin``): the pieces of a late,
    splashed state rather than the still column of the first steps; ``sort_reps`` repetitions of each prefix of the
    cell sort's operations (0: not timed). ``memory_only``: stop after the warm-up steps and report the memory: the
    pool's high-water mark is reached there (every timed run so far had the same peak before and after its timed
    window), and a very large case is spared the timed run's PART host copies (~51 s each at 565 M particles)."""
    import numpy as np
    import warp as wp

    from solver import restart
    from solver.config import load_case, load_config
    from solver.run import Simulation

    wp.init()
    xml, info, part = load_case(case)
    cfg = load_config(xml, dict(overrides or {}))
    rst = None
    if partbegin is not None:
        rst = restart.load_restart(Path(partbegin[1]), int(partbegin[0]), cfg, info)
        cfg = restart.restart_config(cfg, rst)
    sim = Simulation(cfg, restart.initial_state(cfg, info, part, rst), device, tuning=tuning)
    n = int(info.case_np)
    for _ in range(warmup):  # compile and load every kernel, first cell sort
        sim.step()
    wp.synchronize_device(device)
    mem0 = wp.get_mempool_used_mem_high(device) if device.startswith("cuda") else 0
    case_keys = {"device": str(wp.get_device(device).name) if device.startswith("cuda") else "cpu",
                 "particles": n, "fluid": int(info.case_nfluid), "bound": int(info.nbound),
                 "tuning": str(getattr(sim, "tuning", ""))}
    if memory_only:  # the step counter only: a snapshot would copy the whole state to the host
        return case_keys | {"memory_only": True, "warmup_steps": sim.nstep - (rst.step if rst else 0),
                            "peak_gpu_mem_bytes": mem0 or None, "bytes_per_particle": (mem0 / n) if mem0 else None}
    snap0 = sim.snapshot()
    t0_sim, step0 = float(snap0.time), int(snap0.step)
    t_start = rst.time if rst else 0.0
    dt_est = (t0_sim - t_start) / max(warmup, 1)  # the warm-up steps' mean dt
    t_end = cfg.time_max if steps is None else t0_sim + steps * dt_est
    nparts = [0]
    marks: list[float] = []

    def on_part(_snap: object) -> None:  # PARTs are copied to the host as in a real run, not written
        nparts[0] += 1
        marks.append(time.perf_counter())

    t0 = time.perf_counter()
    sim.run(on_part=on_part, tmax=t_end)  # the production loop: batched launches, one host read per batch
    wp.synchronize_device(device)
    t_end_wall = time.perf_counter()
    wall = t_end_wall - t0
    # the run starts with PART 0's host copy (once per run; over a few hundred steps of a 5 M-particle case it is a
    # visible share of "ms/step"), so the window without it is reported beside the plain figure
    wall_no_part0 = t_end_wall - marks[0] if marks else wall
    # output: one PART's device -> host copy (the snapshot a PART file is written from), once per TimeOut
    t_snap = time.perf_counter()
    snap = sim.snapshot()
    output_ms = 1000.0 * (time.perf_counter() - t_snap)
    t_sim = float(snap.time) - t0_sim
    done = int(snap.step) - step0
    peak = wp.get_mempool_used_mem_high(device) if device.startswith("cuda") else None
    resumable = getattr(sim, "stop_reason", None) in (None, "TimeMax")
    ms = 1000.0 * wall / max(done, 1)
    pieces = _time_parts(sim, device, reps) if resumable and reps > 0 else {}
    if pieces:
        pieces["rest_of_step"] = ms - sum(pieces.values())
    sort_ops = _time_sort_ops(sim, device, sort_reps) if pieces and sort_reps > 0 else {}
    dt_mean = t_sim / max(done, 1)
    return case_keys | {
        "overrides": dict(overrides or {}), "cell_div": int(getattr(cfg, "cell_div", 1)),
        "steps_measured": done, "simulated_time_s": t_sim, "wall_s": wall, "ms_per_step": ms,
        "ms_per_step_without_part0": 1000.0 * wall_no_part0 / max(done, 1),
        # the steady step: the wall time less every PART's host copy, each taken as long as the one timed after the
        # run (a short run holds two, PART 0 and the last, ~0.35 s each at 5 M particles on an H100)
        "ms_per_step_without_parts": (1000.0 * wall - nparts[0] * output_ms) / max(done, 1),
        "start_time_s": t_start,
        "whole_run": steps is None, "parts_copied": nparts[0], "timeout_s": cfg.time_out,
        "steps_for_4s": done if steps is None else (int(np.ceil(4.0 / dt_mean)) if dt_mean > 0 else None),
        "steps_for_4s_is_estimate": steps is not None,
        "peak_gpu_mem_bytes": peak, "gpu_mem_before_timing_bytes": mem0,
        "bytes_per_particle": (peak / n) if peak else None,
        "pieces_ms": pieces,
        "sort_ops_ms": sort_ops, "sorted_fields": [f.name for f in sim.state.sorted_fields()],
        "sort_rows_held": int(getattr(sim.neighbours, "held", 0)),
        "output_ms_per_part": output_ms,
        "output_ms_per_step": output_ms * nparts[0] / max(done, 1),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dp", type=float, default=0.02, help="particle spacing [m] (0.02, 0.01, 0.006 published)")
    ap.add_argument("--steps", type=int, default=2000, help="time steps to time (after warm-up)")
    ap.add_argument("--full", action="store_true", help="run the whole 4 s instead of --steps")
    ap.add_argument("--warmup", type=int, default=20, help="untimed steps first (kernel compilation)")
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--template", default=None, help="path of the _Def template")
    ap.add_argument("--case", default=None, help="an existing generated case (path without extension): skip gencase")
    ap.add_argument("--cellmode", default=None, choices=("full", "half"), help="solver -cellmode (default: the case's)")
    ap.add_argument("--tune", default="", help="force-pass tuning, e.g. loop=rows,fast_math=1,min_blocks=4")
    ap.add_argument("--workdir", default=None, help="generate the case here and keep it (reuse with --case)")
    ap.add_argument("--json", default=None, help="write the result here (default: stdout)")
    ap.add_argument("--generate-only", action="store_true", help="only generate the case (with --workdir)")
    ap.add_argument("--reps", type=int, default=20, help="repetitions of each piece timed alone (0: none)")
    ap.add_argument("--sort-reps", type=int, default=50,
                    help="repetitions of each prefix of the cell sort's operations, timed op by op (0: none)")
    ap.add_argument("--partbegin", nargs=2, metavar=("N", "DIR"), default=None,
                    help="start from Part_N in DIR (a run of this case) instead of the case's initial state")
    ap.add_argument("--memory-only", action="store_true",
                    help="only the warm-up steps, then the peak GPU memory (no timed run, no PART copies)")
    a = ap.parse_args(argv)
    if a.generate_only:
        if not a.workdir:
            ap.error("--generate-only needs --workdir")
        Path(a.workdir).mkdir(parents=True, exist_ok=True)
        print(generate(a.dp, Path(a.workdir), _find_template(a.template)))
        return 0
    overrides = {"CellMode": a.cellmode} if a.cellmode else {}
    from solver.passes import ForceTuning

    tuning = ForceTuning.parse(a.tune)
    with tempfile.TemporaryDirectory(prefix="spheric2_") as tmp:
        work = Path(a.workdir) if a.workdir else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        case = Path(a.case) if a.case else generate(a.dp, work, _find_template(a.template))
        res = measure(case, a.device, None if a.full else a.steps, a.warmup, overrides=overrides, tuning=tuning,
                      reps=a.reps, partbegin=(int(a.partbegin[0]), Path(a.partbegin[1])) if a.partbegin else None,
                      sort_reps=a.sort_reps, memory_only=a.memory_only)
    res["dp"] = a.dp
    res["tune"] = a.tune
    pub = PUBLISHED.get(a.dp)
    if pub:
        res["dualsphysics_5_4_h100"] = {"particles": pub[0], "ms_per_step": pub[1], "note": "whole 4 s average"}
    text = json.dumps(res, indent=2)
    if a.json:
        Path(a.json).write_text(text + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
