#!/bin/bash
# budget.sh BIN IN_DIR OUT_DIR — BIN (vdb_particle_iso) at 26 vertex budgets (--threads 1) on
# inputs of make_inputs.sh, then a table with the contract per run (budget.py).
set -uo pipefail
if [ $# -ne 3 ]; then echo "usage: $0 BIN IN_DIR OUT_DIR" >&2; exit 2; fi
BIN=$(readlink -f "$1"); IN=$(readlink -f "$2"); OUT=$3
mkdir -p "$OUT"; OUT=$(readlink -f "$OUT")
run() {   # run NAME FILE TARGET [options]
  local name=$1 file=$2 target=$3; shift 3
  local base="$OUT/${name}_$target"
  /usr/bin/time -f "%e" -o "$base.time" "$BIN" "$file" "$@" --target-verts "$target" --threads 1 \
      -o "$base.ply" --report "$base.rep.json" --stats "$base.stats.json" 2>"$base.err"
  echo $? >"$base.rc"
}
for t in 145 160 175 200 250; do run neck15 "$IN/neck15.vdb" $t; done
for t in 200 300 425 600 1000; do run hydrogen "$IN/hydrogen.vdb" $t --iso 0.02; done
for t in 125 300; do run hyperboloid "$IN/hyperboloid.vdb" $t --iso 0.0005; done
for t in 200 450 1000; do run torus "$IN/torus.vdb" $t; done
for t in 50 200; do run sphere "$IN/sphere.vdb" $t; done
for t in 200 500; do run genus2 "$IN/genus2.vdb" $t; done
for t in 300 500 1000 1500 3000 3500 7000; do run model "$IN/samples/model.vdb" $t; done
python3 "$(dirname "$0")/budget.py" "$OUT"
