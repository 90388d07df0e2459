#!/usr/bin/env bash
# GPU session on the lent device machine (see docs/PERFORMANCE.md): CUDA tests, GenCase's CaseDambreak to TimeMax,
# SPHERIC Test 2 timings, a pump-station run. Expects Warp on PYTHONPATH (../shared/tools/warp-device.sh) and the
# reference files copied to .devref/ (vectors/, benchmarks/, dualsphysics/). Usage: bash benchmarks/gpu_session.sh STAGE...
#   tests                 the cuda:0 variants of the solver and inout unit tests, and the gpu tests (cpu/cuda agreement)
#   tests_quick           the cuda:0 variants of the force-pass and dt tests and the gpu tests only (~50 s)
#   dambreak              vectors/CaseDambreak (GenCase 5.4 output) to TimeMax on the GPU, dam front per 0.1 s
#   spheric:DP:N[:MODE[:TUNE]]  SPHERIC Test 2 at dp DP, N timed steps (N = full: the whole 4 s); MODE full|half (cell
#                         mode), TUNE a ForceTuning (loop=rows,fast_math=1,min_blocks=4); the case is generated once per dp
#   base:DP:N             the same with the solver of an older commit unpacked in scratch_dev/base (A/B, same card);
#                         base@NAME:DP:N the one unpacked in scratch_dev/NAME (a second variant in the same call)
#   ncu:DP[:MODE[:TUNE]]       Nsight Compute on one force-pass launch of SPHERIC Test 2 at dp DP (speed of light,
#                         occupancy, launch stats, memory workload), after the spheric stage generated the case;
#                         NCU_LATE=1: the launch from the last PART of the sphericrun chain (a splashed state)
#   sphericrun:DP:TMAX:TOUT  SPHERIC Test 2 through the command line (warpsph -gpu) to TMAX s, PARTs every TOUT s,
#                         continuing (-partbegin) from the last PART of this machine's previous sphericrun call at
#                         the same dp: a whole 4 s that needs more than one 10-minute call, e.g. at dp 0.006
#                         sphericrun:0.006:1.5:0.25, then sphericrun:0.006:2.9:0.25, ... (Run.out, Run.csv and
#                         RunPARTs.csv (dt min/max per PART) of every piece in $RES); SPHERICRUN_CHAIN=DIR keeps a
#                         chain apart from the default /tmp/sphrun_DP (e.g. one per force tuning)
#   sphericlate:DP:N[:TUNE]  spheric:DP:N (TUNE a ForceTuning) from the last PART of this machine's sphericrun chain at dp DP (-partbegin): the
#                         step's pieces in a late, splashed state (the whole-run average is above the first steps')
#   sphericmem:DP         the peak GPU memory of SPHERIC Test 2 at dp DP after 3 warm-up steps, nothing timed (no PART
#                         copies: for the largest case, whose timed stage is a call of its own)
#   spheric_bg:DP         generate SPHERIC Test 2 at dp DP in the background (for a case whose gencase outlasts a call,
#                         e.g. dp 0.0015: 230 M particles in 2 min; the largest that fits, dp 0.0011: 565 M, ~7 min, ~69 GB of host memory);
#   spheric_wait:DP[:S]   then wait up to S s for it in a later call; spheric:DP:N uses it once it is there
#   sass                  SASS (cuobjdump) of the newest force-pass module in Warp's kernel cache: run it right after
#                         the spheric stage whose kernel it should show
#   pump:DP:TMAX          examples/pump_station_outlet at dp DP to TMAX s on the GPU, then flowtool/velplanes/analyse
#   pump_bg:DP:TMAX       the same detached from the call (setsid), for runs longer than one call; pump_wait:DP[:S]
#                         in later calls waits up to S s for it and collects its results
#   pumpprof:DP:TMAX[:base|:norelease]  the pump case's solver alone under cProfile (host time per call: launches,
#                         device reads); :base the solver and formats of scratch_dev/base (A/B), :norelease the case
#                         with InOutReleaseShift 0 (the release shifting's cost); PUMP_PROFILE=0 runs it plain
# SPHERIC_ARGS adds options to the spheric runs (e.g. "--warmup 5 --reps 3" for a very large case).
# Every stage's log and JSON go to $RES (default /tmp/res); `pack` tars $RES into $OUT/results_<N>.tgz.
set -u
export PYTHONPATH=$PWD:${PYTHONPATH:-} PYTHONUNBUFFERED=1 WARPSPH_REFERENCE=$PWD/.devref
OUT=${OUT:-/tmp/out}; RES=${RES:-/tmp/res}; mkdir -p "$OUT" "$RES"
ROOT=$PWD
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
# whether the case in $1 is complete: gencase writes Case.bi4 and then Case.xml, each atomically, so both must be
# there (the .bi4 alone is there for a few seconds at dp 0.0011 before the .xml)
case_ready() { [ -f "$1/out/SphericTest2.bi4" ] && [ -f "$1/out/SphericTest2.xml" ]; }
# generate SPHERIC Test 2 at dp $1 into $2 once (later stages at the same dp reuse it)
spheric_case() {
  case_ready "$2" && return 0
  python3 benchmarks/spheric_test2.py --dp "$1" --generate-only --workdir "$2" \
    --template .devref/benchmarks/SPHERIC_Test2_DamBreak3D_Def_template.xml > "$RES/log_gencase_$1.txt" 2>&1 && return 0
  echo "gencase at dp $1 failed"; tail -5 "$RES/log_gencase_$1.txt"; return 1
}
# "N DIR" of the last PART of this machine's sphericrun chain at dp $1 (nothing when there is none)
chain_part() {
  local last num
  last=$(ls ${SPHERICRUN_CHAIN:-/tmp/sphrun_$1}/run_*/data/Part_*.bi4 2>/dev/null | sort -V | tail -1)
  [ -z "$last" ] && return 0
  num=${last##*Part_}; echo "$((10#${num%.bi4})) $(dirname "$last")"
}
# copy what a pump run in $1 produced to $RES/$2 and print its summary
pump_collect() {
  cp "$1/run_sh.log" "$RES/log_$2.txt" 2>/dev/null; tail -5 "$RES/log_$2.txt"
  mkdir -p "$RES/$2"
  cp "$1"/out/Run.out "$1"/out/Run.csv "$1"/out/InOut_Flow.csv "$RES/$2/" 2>/dev/null
  cp -r "$1"/out/analysis "$1"/out/planes "$RES/$2/" 2>/dev/null
  cp "$1"/out/flow/_ResultFlow.csv "$RES/$2/" 2>/dev/null
  grep -E "Steps|Time per step|Simulation time|Particles" "$1/out/Run.out" 2>/dev/null | tail -4
  cat "$RES/$2/analysis/summary.json" 2>/dev/null | head -40
}
for stage in "$@"; do
  echo "=== $stage ($(date +%T))"
  tag=${stage//:/_}
  case "$stage" in
    tests)
      WARPSPH_CPU_REFERENCE=$PWD/.devref/cpu_agree timeout ${TESTS_TIMEOUT:-240} python3 -m pytest tests/unit/solver tests/unit/inout tests/gpu -q -m "gpu or not slow" \
        -k "cuda or gpu" -p no:cacheprovider > "$RES/log_tests.txt" 2>&1
      tail -8 "$RES/log_tests.txt" ;;
    tests_quick)
      WARPSPH_CPU_REFERENCE=$PWD/.devref/cpu_agree timeout ${TESTS_TIMEOUT:-150} python3 -m pytest tests/unit/solver/test_passes.py \
        tests/unit/solver/test_timestep.py tests/unit/solver/test_pass_choice.py tests/gpu -q -k "cuda or gpu" \
        -p no:cacheprovider > "$RES/log_tests_quick.txt" 2>&1
      tail -4 "$RES/log_tests_quick.txt" ;;
    dambreak)
      rm -rf /tmp/cdb && mkdir -p /tmp/cdb && cp .devref/vectors/CaseDambreak/CaseDambreak.{xml,bi4} /tmp/cdb/
      timeout ${DAMBREAK_TIMEOUT:-200} python3 -m solver.cli -gpu /tmp/cdb/CaseDambreak /tmp/cdb/out > "$RES/log_dambreak.txt" 2>&1
      tail -6 "$RES/log_dambreak.txt"
      cp /tmp/cdb/out/Run.out "$RES/CaseDambreak_Run.out" 2>/dev/null; cp /tmp/cdb/out/Run.csv "$RES/CaseDambreak_Run.csv" 2>/dev/null
      python3 - <<'PY' | tee "$RES/CaseDambreak_front.txt"
import glob
from formats import partdata
files = sorted(glob.glob("/tmp/cdb/out/data/Part_*.bi4"))
for f in files[::10]:
    info, part = partdata.read_part(f)
    fluid = part.idp >= info.case_nfixed + info.case_nmoving + info.case_nfloat
    print(f"{f[-13:]}  front x={part.pos[fluid, 0].max():.4f} m  fluid={int(fluid.sum())}")
PY
      ;;
    spheric:*|base:*|base@*)
      IFS=: read -r kind dp n mode tune <<< "$stage"
      basedir=scratch_dev/base; [ "${kind#base@}" != "$kind" ] && { basedir=scratch_dev/${kind#base@}; kind=base; }
      work=/tmp/sph_$dp
      steps="--steps $n"; [ "$n" = full ] && steps="--full"
      extra=""
      case "${mode:-}" in half) extra="--cellmode half" ;; full) extra="--cellmode full" ;; esac
      [ -n "${tune:-}" ] && extra="$extra --tune $tune"
      spheric_case "$dp" "$work" || continue
      if [ "$kind" = base ]; then
        (cd "$basedir" && PYTHONPATH=$PWD:${PYTHONPATH#$ROOT:} timeout ${SPHERIC_TIMEOUT:-150} python3 benchmarks/spheric_test2.py \
          --dp "$dp" $steps ${SPHERIC_ARGS:-} --case "$work/out/SphericTest2" --json "$RES/$tag.json" > "$RES/log_$tag.txt" 2>&1)
      else
        timeout ${SPHERIC_TIMEOUT:-150} python3 benchmarks/spheric_test2.py --dp "$dp" $steps $extra ${SPHERIC_ARGS:-} --case "$work/out/SphericTest2" \
          --json "$RES/$tag.json" > "$RES/log_$tag.txt" 2>&1
      fi
      python3 - "$RES/$tag.json" <<'PY' || tail -4 "$RES/log_$tag.txt"
import json, sys
r = json.load(open(sys.argv[1]))
print(f"  n={r['particles']} steps={r['steps_measured']} ms/step={r['ms_per_step']:.3f} "
      f"(without PART 0: {r.get('ms_per_step_without_part0', float('nan')):.3f}, "
      f"without PARTs: {r.get('ms_per_step_without_parts', float('nan')):.3f}) steps4s={r['steps_for_4s']} "
      f"peak={r['peak_gpu_mem_bytes']} B/p={r['bytes_per_particle'] and round(r['bytes_per_particle'], 1)}")
print("  pieces " + ", ".join(f"{k}={v:.3f}" for k, v in r.get("pieces_ms", {}).items())
      + f"; one PART's host copy {r.get('output_ms_per_part', float('nan')):.1f} ms")
if r.get("sort_ops_ms"):
    print(f"  sort ops (rows held {r.get('sort_rows_held', 0)}) " + ", ".join(f"{k}={v:.3f}" for k, v in r["sort_ops_ms"].items()))
PY
      ;;
    sphericmem:*)
      IFS=: read -r _ dp <<< "$stage"
      work=/tmp/sph_$dp
      spheric_case "$dp" "$work" || continue
      timeout ${SPHERIC_TIMEOUT:-400} python3 benchmarks/spheric_test2.py --dp "$dp" --warmup 3 --memory-only \
        --case "$work/out/SphericTest2" --json "$RES/$tag.json" > "$RES/log_$tag.txt" 2>&1
      python3 - "$RES/$tag.json" <<'PY' || tail -4 "$RES/log_$tag.txt"
import json, sys
r = json.load(open(sys.argv[1]))
print(f"  n={r['particles']} peak={r['peak_gpu_mem_bytes']} B/p={r['bytes_per_particle'] and round(r['bytes_per_particle'], 2)}")
PY
      ;;
    sphericlate:*)
      IFS=: read -r _ dp n tune <<< "$stage"
      from=$(chain_part "$dp")
      [ -z "$from" ] && { echo "no sphericrun PART at dp $dp"; continue; }
      extra=""; [ -n "${tune:-}" ] && extra="--tune $tune"
      timeout ${SPHERIC_TIMEOUT:-150} python3 benchmarks/spheric_test2.py --dp "$dp" --steps "$n" $extra ${SPHERIC_ARGS:-} \
        --case "/tmp/sph_$dp/out/SphericTest2" --partbegin $from --json "$RES/$tag.json" > "$RES/log_$tag.txt" 2>&1
      python3 - "$RES/$tag.json" <<'PY' || tail -4 "$RES/log_$tag.txt"
import json, sys
r = json.load(open(sys.argv[1]))
print(f"  from t={r['start_time_s']:.3f} s: steps={r['steps_measured']} ms/step={r['ms_per_step']:.3f} "
      f"(without PARTs: {r['ms_per_step_without_parts']:.3f}) dt={1000 * r['simulated_time_s'] / max(r['steps_measured'], 1):.4f} ms")
print("  pieces " + ", ".join(f"{k}={v:.3f}" for k, v in r.get("pieces_ms", {}).items()))
PY
      ;;
    spheric_bg:*)
      # generate a large case in the background (setsid: it outlives this call and runs while the machine is held)
      IFS=: read -r _ dp <<< "$stage"
      work=/tmp/sph_$dp; mkdir -p "$work"
      if case_ready "$work"; then echo "case at dp $dp already generated"; continue; fi
      setsid nohup python3 benchmarks/spheric_test2.py --dp "$dp" --generate-only --workdir "$work" \
        --template .devref/benchmarks/SPHERIC_Test2_DamBreak3D_Def_template.xml > "$work/gencase.log" 2>&1 < /dev/null &
      echo "gencase at dp $dp started in the background (pid $!), log $work/gencase.log" ;;
    spheric_wait:*)
      # wait (at most SECONDS, default 500) for spheric_bg's case (case_ready: its .bi4 and its .xml)
      IFS=: read -r _ dp secs <<< "$stage"
      work=/tmp/sph_$dp; waited=0
      while ! case_ready "$work" && [ "$waited" -lt "${secs:-500}" ]; do sleep 5; waited=$((waited + 5)); done
      cp "$work/gencase.log" "$RES/log_gencase_$dp.txt" 2>/dev/null
      if case_ready "$work"; then ls -l "$work/out/SphericTest2.bi4"; else echo "not ready after ${waited} s"; tail -3 "$work/gencase.log"; fi
      free -g | head -2 ;;
    sphericrun:*)
      IFS=: read -r _ dp tmax tout <<< "$stage"
      work=/tmp/sph_$dp
      spheric_case "$dp" "$work" || continue
      chain=${SPHERICRUN_CHAIN:-/tmp/sphrun_$dp}; mkdir -p "$chain"
      k=$(find "$chain" -maxdepth 1 -name 'run_*' | wc -l)
      restart=()
      if [ "$k" -gt 0 ]; then
        last=$(ls "$chain/run_$((k - 1))"/data/Part_*.bi4 2>/dev/null | tail -1)
        [ -z "$last" ] && { echo "no PART in $chain/run_$((k - 1)) to continue from"; continue; }
        num=${last##*Part_}; num=$((10#${num%.bi4}))
        restart=("-partbegin:$num" "$chain/run_$((k - 1))/data")
      fi
      timeout ${SPHERICRUN_TIMEOUT:-540} python3 -m solver.cli ${SPHERICRUN_DEVICE:--gpu} "$work/out/SphericTest2" "$chain/run_$k" \
        "-tmax:$tmax" "-tout:$tout" "${restart[@]}" > "$RES/log_sphericrun_${dp}_$k.txt" 2>&1
      cp "$chain/run_$k/Run.out" "$RES/sphericrun_${dp}_Run_$k.out" 2>/dev/null
      cp "$chain/run_$k/Run.csv" "$RES/sphericrun_${dp}_Run_$k.csv" 2>/dev/null
      cp "$chain/run_$k/RunPARTs.csv" "$RES/sphericrun_${dp}_RunPARTs_$k.csv" 2>/dev/null
      grep -E "Steps:|Simulation Runtime|Physical time" "$chain/run_$k/Run.out" 2>/dev/null || tail -4 "$RES/log_sphericrun_${dp}_$k.txt" ;;
    ncu:*)
      IFS=: read -r _ dp mode tune <<< "$stage"
      extra=""; [ "${mode:-}" = half ] && extra="--cellmode half"; [ -n "${tune:-}" ] && extra="$extra --tune $tune"
      if [ "${NCU_LATE:-0}" = 1 ]; then  # the launch from the last PART of the sphericrun chain (a splashed state)
        from=$(chain_part "$dp"); [ -n "$from" ] && extra="$extra --partbegin $from"
      fi
      NCU=$(command -v ncu || ls /usr/local/cuda*/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
      [ -z "$NCU" ] && { echo "ncu not found"; continue; }
      timeout ${NCU_TIMEOUT:-120} "$NCU" --target-processes all --kernel-name regex:compute_forces --launch-skip 10 --launch-count 1 \
        --section SpeedOfLight --section Occupancy --section LaunchStats --section MemoryWorkloadAnalysis \
        --section ComputeWorkloadAnalysis --section WarpStateStats --section InstructionStats \
        python3 benchmarks/spheric_test2.py --dp "$dp" --steps 2 --warmup 12 --reps 0 $extra --case /tmp/sph_$dp/out/SphericTest2 \
        --json /dev/null > "$RES/log_$tag.txt" 2>&1
      grep -E "Registers Per|Achieved Occupancy|Theoretical Occupancy|Duration|Memory Throughput|Compute \(SM\) Throughput|L1/TEX Hit|L2 Hit|Block Limit Registers|Issue Slots Busy|Warp Cycles Per Issued|Executed Instructions|Stall|Active Threads|Predicated" "$RES/log_$tag.txt" | head -34 ;;
    sass)
      CUOBJ=$(command -v cuobjdump || ls /usr/local/cuda*/bin/cuobjdump 2>/dev/null | head -1)
      d=$(ls -td "$HOME"/.cache/warp/*/wp_force_pass__locals__compute_forces_* 2>/dev/null | head -1)
      ls -l "$d" > "$RES/sass_files.txt" 2>&1
      [ -z "$CUOBJ" ] && { echo "cuobjdump not found"; continue; }
      for f in "$d"/*.cubin; do [ -f "$f" ] && "$CUOBJ" -sass "$f" > "$RES/sass_$(basename "$d").txt" 2>&1; done
      cp "$d"/*.cu "$RES/" 2>/dev/null
      wc -l "$RES"/sass_*.txt 2>/dev/null | tail -2 ;;
    pump:*|pump_bg:*)
      # pump: run.sh in this call (PUMP_TIMEOUT); pump_bg: run.sh detached (setsid), for a run longer than one call
      # (it goes on while the machine is held: a 20-s run at dp 0.005 needs ~45-50 min); pump_wait collects it
      IFS=: read -r kind dp tmax <<< "$stage"
      d=/tmp/pump_$dp; rm -rf "$d"; cp -r examples/pump_station_outlet "$d"; rm -rf "$d/geometry"
      run_env=(DP=$dp TMAX=$tmax TOUT=${PUMP_TOUT:-0.1} TAVG=${PUMP_TAVG:-$(python3 -c "print(min(10, $tmax/2))")}
               DEVICE=${PUMP_DEVICE:--gpu} DIROUT=$d/out OPTION=1 GENCASE="python3 -m gencase.cli"
               SOLVER="python3 -m solver.cli" PARTVTK=true PARTVTKOUT=true FLOWTOOL="python3 -m postproc.tools.flowtool"
               VELPLANES="python3 -m postproc.tools.velplanes")
      if [ "$kind" = pump_bg ]; then
        (cd "$d" && env "${run_env[@]}" setsid nohup bash run.sh > "$d/run_sh.log" 2>&1 < /dev/null &)
        echo "run.sh at dp $dp to $tmax s started in the background, log $d/run_sh.log"; continue
      fi
      (cd "$d" && env "${run_env[@]}" timeout ${PUMP_TIMEOUT:-400} bash run.sh > "$d/run_sh.log" 2>&1)
      pump_collect "$d" "$tag" ;;
    pump_wait:*)
      # wait up to S s (default 540) for pump_bg's run.sh to finish, then collect; else show its progress
      IFS=: read -r _ dp secs <<< "$stage"
      d=/tmp/pump_$dp; waited=0
      while ! grep -q -E "All done|Execution aborted" "$d/run_sh.log" 2>/dev/null && [ "$waited" -lt "${secs:-540}" ]; do
        sleep 10; waited=$((waited + 10)); done
      if grep -q -E "All done|Execution aborted" "$d/run_sh.log" 2>/dev/null; then pump_collect "$d" "pump_${dp}"
      else echo "still running after ${waited} s:"; tail -c 400 "$d/run_sh.log"; echo; fi ;;
    pumpprof:*)
      IFS=: read -r _ dp tmax which <<< "$stage"
      d=/tmp/pumpprof_$dp
      if [ ! -f "$d/out/PumpStation.bi4" ]; then
        rm -rf "$d"; cp -r examples/pump_station_outlet "$d"; rm -rf "$d/geometry"
        (cd "$d" && python3 make_geometry.py --dp "$dp" --out geometry > /dev/null \
          && python3 -m gencase.cli PumpStation_Def out/PumpStation -dp:"$dp" > "$RES/log_${tag}_gencase.txt" 2>&1)
      fi
      solver_path=$PYTHONPATH; [ "${which:-}" = base ] && solver_path=$ROOT/scratch_dev/base:$PYTHONPATH
      case_name=out/PumpStation
      if [ "${which:-}" = norelease ]; then  # the same case without the deliver-mode release shifting
        mkdir -p "$d/norelease" && cp "$d/out/PumpStation.bi4" "$d/norelease/" && sed 's#<parameters>#<parameters><parameter key="InOutReleaseShift" value="0" />#' \
          "$d/out/PumpStation.xml" > "$d/norelease/PumpStation.xml"; case_name=norelease/PumpStation
      fi
      prof=(-m cProfile -o "$RES/$tag.prof"); [ "${PUMP_PROFILE:-1}" = 0 ] && prof=()
      rm -rf "$d/run"
      (cd "$d" && PYTHONPATH=$solver_path timeout ${PUMP_TIMEOUT:-400} python3 "${prof[@]}" -m solver.cli -gpu \
        "$case_name" run -tmax:"$tmax" -tout:"$tmax" > "$RES/log_$tag.txt" 2>&1)
      grep -E "release shifting" "$d/run/Run.out" 2>/dev/null
      grep -E "Steps|Time per step|Particles" "$d/run/Run.out" 2>/dev/null | tail -3
      [ -f "$RES/$tag.prof" ] && python3 -c "import pstats,sys; p=pstats.Stats(sys.argv[1]); p.sort_stats('tottime').print_stats(12); p.sort_stats('cumulative').print_stats(25)" \
        "$RES/$tag.prof" 2>&1 | grep -v "^$" | cut -c1-150 | head -50 ;;
    pack)
      k=$(ls "$OUT"/results_*.tgz 2>/dev/null | wc -l)
      tar czf "$OUT/results_$k.tgz" -C "$RES" . && ls -l "$OUT" ;;
    *) echo "unknown stage $stage" ;;
  esac
done
