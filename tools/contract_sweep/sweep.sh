#!/bin/bash
# sweep.sh BIN IN_DIR OUT_DIR "SCALES" ["THREADS"] — BIN (vdb_particle_iso) on every IN_DIR/*.vdb
# at every scale and thread count (default "1 2"), one run at a time. Per run, in OUT_DIR:
# NAME_sS_tT.{ply,stats.json,rep.json,err,rc,time}. Then `check.py OUT_DIR`.
# The contract sweep: make_inputs.sh, then
#   sweep.sh build/tools/vdb_particle_iso IN OUT "0.5 1 2 3 5 8" && check.py OUT
# (tools/results/make_results.sh --sweep runs it and reports check.py's summary). Real meshes:
#   make_real.sh build REAL && sweep.sh build/tools/vdb_particle_iso REAL OUT "1 2 4" && check.py OUT
set -uo pipefail
if [ $# -lt 4 ]; then echo "usage: $0 BIN IN_DIR OUT_DIR \"SCALES\" [\"THREADS\"]" >&2; exit 2; fi
BIN=$(readlink -f "$1"); IN=$(readlink -f "$2"); OUT=$3; SCALES=$4; THREADS=${5:-"1 2"}
mkdir -p "$OUT"; OUT=$(readlink -f "$OUT")

iso_for() {
  case "$1" in
    hydrogen) echo "--iso 0.02" ;;
    hyperboloid) echo "--iso 0.0005" ;;
  esac
}

T0=$(date +%s)
{ echo "bin $BIN"; echo "in $IN"; echo "scales $SCALES"; echo "threads $THREADS"; } >"$OUT/sweep.info"
for f in "$IN"/*.vdb; do
  name=$(basename "$f" .vdb)
  for s in $SCALES; do
    for t in $THREADS; do
      base="$OUT/${name}_s${s}_t${t}"
      rm -f "$base".ply "$base".stats.json "$base".rep.json
      t0=$(date +%s.%N)
      # shellcheck disable=SC2046  # the isovalue option is two words on purpose
      "$BIN" "$f" $(iso_for "$name") --scale "$s" --threads "$t" -o "$base.ply" \
          --stats "$base.stats.json" --report "$base.rep.json" 2>"$base.err"
      echo $? >"$base.rc"
      python3 -c "print(f'{$(date +%s.%N) - $t0:.2f}')" >"$base.time"
    done
  done
done
echo "wall_seconds $(($(date +%s) - T0))" >>"$OUT/sweep.info"
