#!/bin/bash
# Cold starts against --coherent on the sequences of make_sequences.py: iterations and seconds per
# frame (from --log), vertex swim (swim.py) and the self-checks, one table row per run.
#
#   measure.sh BIN SEQ_DIR OUT_DIR [SEQUENCE...]
#
# Each sequence SEQ_DIR/NAME (with NAME.####.vdb and motion.json) runs cold, with --coherent and,
# when motion.json names a velocity grid, with --coherent --advect GRID; --threads 1. Meshes, stats
# and logs go to OUT_DIR/NAME/MODE/, the command's messages to OUT_DIR/NAME/MODE/stderr. A run the
# binary refuses (an option it does not know) is a row saying so, and the others go on; the exit
# status is then 1.
set -u
if [ $# -lt 3 ]; then
    sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0" >&2
    exit 2
fi
bin=$1 seq_dir=$2 out_dir=$3
shift 3
here=$(cd "$(dirname "$0")" && pwd)
python=${PYTHON:-/usr/bin/python3}
sequences=("$@")
if [ ${#sequences[@]} -eq 0 ]; then
    for m in "$seq_dir"/*/motion.json; do
        [ -e "$m" ] && sequences+=("$(basename "$(dirname "$m")")")
    done
fi
if [ ${#sequences[@]} -eq 0 ]; then
    echo "measure.sh: no sequence (NAME/motion.json) in $seq_dir" >&2
    exit 2
fi

rows=() refused=0
for name in "${sequences[@]}"; do
    motion=$seq_dir/$name/motion.json
    vel=$("$python" -c 'import json, sys; print(json.load(open(sys.argv[1])).get("velocity_grid") or "")' "$motion")
    modes=("cold" "coherent")
    [ -n "$vel" ] && modes+=("coherent+advect")
    for mode in "${modes[@]}"; do
        case $mode in
            cold) extra=() ;;
            coherent) extra=(--coherent) ;;
            coherent+advect) extra=(--coherent --advect "$vel") ;;
        esac
        run=$out_dir/$name/$mode
        rm -rf "$run"
        mkdir -p "$run"
        echo "measure.sh: $name $mode" >&2
        "$bin" "$seq_dir/$name/$name.\$F4.vdb" --grid surface -o "$run/" --format ply \
            --log "$run/log.jsonl" --stats "$run/" --threads 1 "${extra[@]}" 2>"$run/stderr"
        status=$?
        if [ ! -s "$run/log.jsonl" ]; then
            why=$(grep -m1 . "$run/stderr")
            rows+=("$("$python" "$here/row.py" --failed "$name" "$mode" "not run (exit $status): ${why:-no message}")")
            refused=1
        else
            rows+=("$("$python" "$here/row.py" "$name" "$mode" "$run/log.jsonl" "$run" "$motion")")
        fi
    done
done
echo "$bin: $("$bin" --version 2>&1 | head -1)"
"$python" "$here/row.py" --header
printf '%s\n' "${rows[@]}"
exit $refused
