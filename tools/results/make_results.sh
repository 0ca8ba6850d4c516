#!/bin/bash
# make_results.sh [--sweep] [--budget] [--pictures] BUILD_DIR OUT.md — regenerate docs/results.md
# by running the repository's tools: the samples at scale 1 (vdb_particle_iso --stats, --report and
# /usr/bin/time -v), the comparison against the peers (vdb_iso_compare --json) and, with --sweep,
# the contract sweep (tools/contract_sweep: make_inputs.sh, sweep.sh, check.py) and, with
# --budget, the vertex-budget sweep (budget.sh); --pictures redraws samples/pictures/ from the
# comparison's meshes (vdb_mesh_report --preview). BUILD_DIR holds tools/vdb_particle_iso,
# tools/vdb_iso_compare, tools/vdb_particle_iso_samples and tools/contract_sweep/make_extra, as
# a Release build tree does (or a copy of its binaries in the same layout).
# Every command run is logged and printed in OUT.md beside its figures (results.py). The runs
# go to a temporary directory, removed at the end, or to $VPI_RESULTS_WORK, kept.
set -euo pipefail
usage() { echo "usage: $0 [--sweep] [--budget] [--pictures] BUILD_DIR OUT.md" >&2; exit 2; }
SWEEP=0; BUDGET=0; PICTURES=0; ARGS=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --sweep) SWEEP=1; shift ;;
    --budget) BUDGET=1; shift ;;
    --pictures) PICTURES=1; shift ;;
    -*) usage ;;
    *) break ;;
  esac
done
[ $# -eq 2 ] || usage
BUILD=$(readlink -f "$1"); OUT=$2
HERE=$(cd "$(dirname "$0")" && pwd); REPO=$(cd "$HERE/../.." && pwd)
for b in vdb_particle_iso vdb_iso_compare vdb_particle_iso_samples vdb_mesh_report; do
  [ -x "$BUILD/tools/$b" ] || { echo "$0: $BUILD/tools/$b: not found (build it first)" >&2; exit 3; }
done
if [ -n "${VPI_RESULTS_WORK:-}" ]; then   # keep the runs' outputs there (for a look at them)
  mkdir -p "$VPI_RESULTS_WORK"; WORK=$(readlink -f "$VPI_RESULTS_WORK"); : >"$WORK/commands.log"
else
  WORK=$(mktemp -d "${TMPDIR:-/tmp}/vpi_results.XXXXXX"); trap 'rm -rf "$WORK"' EXIT
fi
LOG=$WORK/commands.log   # one line per command: TAG<TAB>command as run
T0=$(date +%s); STARTED=$(date -u "+%Y-%m-%d %H:%M UTC")

# run TAG CMD... — run CMD under /usr/bin/time -v (WORK/TAG.time) with its stderr in WORK/TAG.err.
run() {
  local tag=$1; shift
  printf '%s\t%s\n' "$tag" "$*" >>"$LOG"
  /usr/bin/time -v -o "$WORK/$tag.time" "$@" 2>"$WORK/$tag.err" >"$WORK/$tag.out" || {
    echo "$0: '$*' failed (exit $?): $(tail -n 1 "$WORK/$tag.err")" >&2; exit 1; }
}

echo "generating the samples" >&2
mkdir -p "$WORK/gen"
run gen "$BUILD/tools/vdb_particle_iso_samples" "$WORK/gen"

sample_path() {   # the committed samples, and the bunny generated (it is not committed)
  case "$1" in
    model) echo "$WORK/gen/model.vdb" ;;
    *) echo "$REPO/samples/$1.vdb" ;;
  esac
}

echo "(a) samples at scale 1" >&2
for s in sphere torus hyperboloid hydrogen model; do
  in=$(sample_path "$s")
  run "sample_$s" "$BUILD/tools/vdb_particle_iso" "$in" -o "$WORK/$s.ply" --stats "$WORK/$s.stats.json"
  run "report_$s" "$BUILD/tools/vdb_particle_iso" "$in" -o "$WORK/${s}_r.ply" --report "$WORK/$s.rep.json"
done

echo "(b) comparison against the peers" >&2
compare() {   # compare NAME TARGETS [options]
  local s=$1 targets=$2; shift 2
  run "compare_$s" "$BUILD/tools/vdb_iso_compare" "$(sample_path "$s")" "$@" --scale 1 \
      --target-verts "$targets" --json "$WORK/$s.cmp.json" --table "$WORK/$s.cmp.md" \
      --meshes "$WORK/meshes"
}
compare hyperboloid 250,125 --iso 0.0005
compare hydrogen 850,425 --iso 0.02
compare torus 900,450
compare model 7000,3500

if [ "$PICTURES" = 1 ]; then
  echo "pictures" >&2
  # picture NAME BUDGET_LABEL [options]: the three meshes of one row group, drawn (a) outlined and
  # (b) smooth; ours red, the peers in the paper's marching-cubes pink.
  picture() {
    local s=$1 label=$2; shift 2
    local n
    n=$(python3 -c "import json, sys; j = json.load(open(sys.argv[1]))
print(next(g['vertex_budget'] for g in j['groups'] if g['budget']['label'] == sys.argv[2]))" \
        "$WORK/$s.cmp.json" "$label")
    for m in ours mcdecimation volumetomesh; do
      local pink=(); [ "$m" = ours ] || pink=(--pink)
      run "picture_${s}_$m" "$BUILD/tools/vdb_mesh_report" "$WORK/meshes/${s}_${m}_$n.ply" \
          "$(sample_path "$s")" "$@" --no-coverage --no-intersections -o "$WORK/${s}_$m.pic.json" \
          --preview "$REPO/samples/pictures/${s}_$m.png" --size 400 200 "${pink[@]}"
    done
  }
  picture hyperboloid "scale 1" --iso 0.0005
  picture hydrogen "scale 1" --iso 0.02
  picture model "target 7000 vertices" --up y
fi

if [ "$SWEEP" = 1 ] || [ "$BUDGET" = 1 ]; then
  echo "contract sweep inputs" >&2
  run sweep_inputs "$REPO/tools/contract_sweep/make_inputs.sh" "$BUILD" "$WORK/sweep_in"
fi
if [ "$SWEEP" = 1 ]; then
  echo "(c) contract sweep" >&2
  run sweep "$REPO/tools/contract_sweep/sweep.sh" "$BUILD/tools/vdb_particle_iso" "$WORK/sweep_in" \
      "$WORK/sweep_out" "0.5 1 2 3 5 8"
  # check.py exits 1 when a run fails the contract; its summary is what is reported.
  printf '%s\t%s\n' sweep_check "python3 $REPO/tools/contract_sweep/check.py $WORK/sweep_out" >>"$LOG"
  python3 "$REPO/tools/contract_sweep/check.py" "$WORK/sweep_out" >"$WORK/sweep_check.out" || true
fi
if [ "$BUDGET" = 1 ]; then
  echo "(d) budget sweep" >&2
  printf '%s\t%s\n' budget "$REPO/tools/contract_sweep/budget.sh $BUILD/tools/vdb_particle_iso $WORK/sweep_in $WORK/budget_out" >>"$LOG"
  "$REPO/tools/contract_sweep/budget.sh" "$BUILD/tools/vdb_particle_iso" "$WORK/sweep_in" \
      "$WORK/budget_out" >"$WORK/budget.out" 2>"$WORK/budget.err" || true
fi

SECONDS_TOTAL=$(($(date +%s) - T0))
python3 "$HERE/results.py" --work "$WORK" --repo "$REPO" --build "$BUILD" --out "$OUT" \
    --seconds "$SECONDS_TOTAL" --date "$STARTED" --command "tools/results/make_results.sh ${ARGS[*]}"
echo "wrote $OUT (${SECONDS_TOTAL} s)" >&2
