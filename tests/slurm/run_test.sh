#!/usr/bin/env bash
# The farm against a real Slurm: starts a private single-node cluster (munged, slurmctld, slurmd
# from Debian's munge and slurm-wlm, with their configuration, state, sockets, logs and ports in
# a temporary folder), submits 12 frames in 4 chunks with tools/slurm/submit.sh, waits, checks
# that every mesh is byte-identical to single-machine runs (the whole batch, and each chunk run
# with --chunk K), runs tools/slurm/gather (and sees it fail: a chunk's log taken away, a corrupt
# frame, a frame without a line among logs the tasks named), and stops every daemon it started.
#
#   tests/slurm/run_test.sh PATH/TO/vdb_particle_iso SOURCE_DIR
#
# When the cluster cannot start, it says why (the daemons' logs) and fails.
set -euo pipefail

cli=$1 src=$2
frames=12 chunks=4 size=3
wait_seconds=600   # a bound on the wait for the jobs, not a timing assertion

fail() {
    echo "slurm test: FAILED: $*" >&2
    exit 1
}

for tool in munged munge slurmctld slurmd sbatch squeue sinfo scontrol python3; do
    command -v "$tool" >/dev/null ||
        fail "'$tool' not found: install Debian's slurm-wlm and munge (tools/install-deps.sh)"
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/vpi_slurm.XXXXXX")
chmod 700 "$tmp"
pids=()

show_logs() {
    for f in "$tmp"/munge/munged.log "$tmp"/slurmctld.log "$tmp"/slurmd.log "$tmp"/*.err; do
        [ -s "$f" ] || continue
        echo "---- $f (last lines)" >&2
        tail -n 30 "$f" >&2
    done
}

# The job steps of this cluster still running: slurmstepd with this SLURM_CONF (a zombie is not running).
our_steps() {
    for pid in $(pgrep -x slurmstepd || true); do
        [[ "$(ps -o stat= -p "$pid" 2>/dev/null)" == Z* ]] && continue
        tr '\0' '\n' <"/proc/$pid/environ" 2>/dev/null | grep -qx "SLURM_CONF=$tmp/slurm.conf" && echo "$pid"
    done
    return 0
}

# Cancels the jobs, stops the daemons (slurmd, slurmctld, then munged), checks that none of them
# and no job step is left running, and removes the folder.
cleanup() {
    local status=$? left="" pid
    [ "$status" -ne 0 ] && show_logs
    if [ ${#pids[@]} -ge 2 ] && kill -0 "${pids[1]}" 2>/dev/null; then   # slurmctld is up
        timeout 20 scancel --user="$(id -un)" 2>/dev/null || true
        for _ in $(seq 100); do [ -z "$(our_steps)" ] && break; sleep 0.1; done
    fi
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[i]}" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && { kill -9 "$pid" 2>/dev/null || true; left+=" $pid"; }
    done
    wait 2>/dev/null || true
    for pid in $(our_steps); do kill -9 "$pid" 2>/dev/null || true; left+=" slurmstepd:$pid"; done
    for pid in $(pgrep -f -- "$tmp" || true); do left+=" $pid"; done
    rm -rf "$tmp"
    if [ -n "$left" ]; then
        echo "slurm test: FAILED: left running:$left" >&2
        exit 1
    fi
    exit "$status"
}
trap cleanup EXIT

# ---- munge: its own key, socket, pid, seed and log ----
mkdir -m 700 "$tmp/munge"
head -c 1024 /dev/urandom > "$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
socket="$tmp/munge/munge.socket"
munged --foreground --force --key-file="$tmp/munge/munge.key" --socket="$socket" \
       --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munge/munged.log" \
       --seed-file="$tmp/munge/munged.seed" 2>>"$tmp/munge/munged.log" &
pids+=($!)
for _ in $(seq 100); do
    munge -S "$socket" -n 2>/dev/null | unmunge -S "$socket" >/dev/null 2>&1 && break
    kill -0 "${pids[0]}" 2>/dev/null || fail "munged exited"
    sleep 0.1
done
munge -S "$socket" -n | unmunge -S "$socket" >/dev/null || fail "munged does not answer on $socket"

# ---- Slurm: one node, this machine, on two free ports ----
host=$(hostname -s)
cpus=$(slurmd -C | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' | head -n 1)
[ -n "$cpus" ] || fail "slurmd -C names no CPUs: $(slurmd -C 2>&1)"
read -r ctld_port node_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
user=$(id -un)
mkdir "$tmp/state" "$tmp/spool"
export SLURM_CONF="$tmp/slurm.conf"
cat > "$SLURM_CONF" <<EOF
ClusterName=vpitest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
SlurmctldPort=$ctld_port
SlurmdPort=$node_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=farm Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" 2>"$tmp/slurmctld.err" &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" 2>"$tmp/slurmd.err" &
pids+=($!)
state=""
for _ in $(seq 600); do
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    kill -0 "${pids[1]}" 2>/dev/null || fail "slurmctld exited"
    kill -0 "${pids[2]}" 2>/dev/null || fail "slurmd exited"
    sleep 0.1
done
[ "$state" = idle ] || fail "node $host is not idle after 60 s (sinfo: '${state}')"

# ---- 12 frames: the bundled samples in turn, so that neighbouring frames differ ----
samples=(sphere torus hyperboloid hydrogen)
for ((f = 1; f <= frames; f++)); do
    cp "$src/samples/${samples[f % 4]}.vdb" "$(printf '%s/in.%04d.vdb' "$tmp" "$f")"
done
options=("$tmp/in.####.vdb" -q --format ply)

# Single-machine runs: the whole batch, and each chunk by --chunk.
"$cli" "${options[@]}" --frames "1-$frames" -o "$tmp/whole/"
for ((k = 0; k < chunks; k++)); do
    "$cli" "${options[@]}" --frames "1-$frames" --chunk "$k" --chunks "$chunks" -o "$tmp/chunked/"
done

# ---- The farm ----
start=$(date +%s.%N)
job=$("$src/tools/slurm/submit.sh" --frames "1-$frames" --chunk-size "$size" --logs "$tmp/logs" \
      --command "$cli" -- "${options[@]}" -o "$tmp/farm/")
[[ "$job" =~ ^[0-9]+$ ]] || fail "submit.sh printed '$job', not a job id"
for ((s = 0; s < wait_seconds * 2; s++)); do
    [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
    sleep 0.5
done
[ -z "$(squeue -h -j "$job")" ] || fail "job $job not done after ${wait_seconds} s: $(squeue -j "$job")"
end=$(date +%s.%N)

# Every task completed with exit status 0.
info=$(scontrol show job "$job")
tasks=$(grep -c "ArrayTaskId=" <<<"$info" || true)
completed=$(grep -c "JobState=COMPLETED" <<<"$info" || true)
[ "$tasks" -eq "$chunks" ] || fail "job $job has $tasks array tasks, not $chunks"
[ "$completed" -eq "$chunks" ] || fail "$completed of $chunks tasks completed: $info"
[ "$(grep -c "ExitCode=0:0" <<<"$info")" -eq "$chunks" ] || fail "a task did not exit 0: $info"

# Every mesh, byte for byte as on one machine.
for ((f = 1; f <= frames; f++)); do
    name=$(printf 'in.%04d.ply' "$f")
    [ -s "$tmp/farm/$name" ] || fail "the farm wrote no $name"
    cmp -s "$tmp/farm/$name" "$tmp/whole/$name" || fail "$name differs from the single-machine run"
    cmp -s "$tmp/farm/$name" "$tmp/chunked/$name" || fail "$name differs from its chunk run with --chunk"
done
[ "$(ls "$tmp/farm" | wc -l)" -eq "$frames" ] || fail "the farm wrote $(ls "$tmp/farm")"

# The chunks' logs gathered into one summary; a chunk's log taken away is missing frames.
summary=$("$src/tools/slurm/gather" "$tmp/logs")
echo "$summary"
[[ "$summary" =~ ^"gather: $frames frames in $chunks chunks: $frames ok, 0 skipped, 0 failed, 0 missing; "[0-9.]+" s in frames"$ ]] ||
    fail "gather: $summary"
mv "$tmp/logs/chunk.2.jsonl" "$tmp/chunk.2.jsonl"
if summary=$("$src/tools/slurm/gather" "$tmp/logs"); then fail "gather passed without chunk 2's log"; fi
grep -q "^missing: frames 7-9 of chunk 2 (no $tmp/logs/chunk.2.jsonl; see $tmp/logs/chunk.2.out)$" <<<"$summary" ||
    fail "gather without chunk 2's log: $summary"

# A chunk with a frame that fails (not a VDB file): gather names it and exits 1.
echo "not a volume" > "$tmp/bad.0001.vdb"
cp "$src/samples/sphere.vdb" "$tmp/bad.0002.vdb"
if "$cli" "$tmp/bad.####.vdb" -q --frames 1-2 --chunk 0 --chunks 1 -o "$tmp/bad/" --log "$tmp/badlogs/" 2>/dev/null; then
    fail "a chunk with a corrupt frame exited 0"
fi
if summary=$("$src/tools/slurm/gather" --frames 1-2 --chunks 1 "$tmp/badlogs"); then fail "gather passed a failed frame"; fi
[[ "$summary" =~ ^"gather: 2 frames in 1 chunk: 1 ok, 0 skipped, 1 failed, 0 missing; " ]] &&
    grep -q "^failed: frame 1 (chunk 0, exit status 3): .*bad.0001.vdb" <<<"$summary" || fail "gather: $summary"

# Tasks that each name their own log (a scheduler's frame range per task): gather reads every
# .jsonl of the folder, and a frame without a line is missing.
mkdir "$tmp/ranges"
"$cli" "$tmp/bad.####.vdb" -q --frames 2 -o "$tmp/bad/" --log "$tmp/ranges/frames.2.jsonl" ||
    fail "frame 2 of bad.####.vdb failed"
if summary=$("$src/tools/slurm/gather" --frames 1-2 "$tmp/ranges"); then fail "gather passed without frame 1's line"; fi
[ "$summary" = "$(printf 'gather: 2 frames: 1 ok, 0 skipped, 0 failed, 1 missing; %s\nmissing: frame 1 (no line in %s)' \
    "$(sed -n '1s/.*missing; //p' <<<"$summary")" "$tmp/ranges/*.jsonl")" ] || fail "gather of own logs: $summary"

printf 'slurm test: %d frames in %d chunks byte-identical to single-machine runs; farm wall time %.1f s\n' \
    "$frames" "$chunks" "$(python3 -c "print($end - $start)")"
