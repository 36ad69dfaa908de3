#!/usr/bin/env bash
# A real single-node Slurm test of sharded sweeps (examples/slurm, docs/cluster.md).
#
# Installs the distribution's slurm-wlm and munge when absent (apt-get; needs root), starts
# munged, slurmctld and slurmd on this machine in a scratch directory, and then:
#   1. submits examples/slurm/sweep.sbatch as a 4-task array over a 12-point grid of
#      examples/duffing.toml, and the merge job with --dependency=afterok on the array;
#   2. compares the merged sweep.csv, sweep.json, sweep.svg and sweep.png with those of a
#      single-process `railvib sweep` of the same grid, byte for byte;
#   3. on an 8-point grid of the default vehicle (slow enough to cancel between points),
#      submits one shard alone, cancels it once its first point is written, submits it again
#      with --resume, and checks that exactly the missing points are computed and that the
#      points already written are untouched; the merge of that directory matches too.
# Every daemon it started is stopped on exit (trap), and every job cancelled.
#
#   .ci/slurm.sh            the test (about a minute once the packages are installed)
#   .ci/slurm.sh --scaling  also the throughput of the grid with 1 and 2 tasks (3 runs each)
#   KEEP=1 .ci/slurm.sh     keep the scratch directory
#   RAILVIB=path .ci/slurm.sh   test that binary instead of building one
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
scaling=0
[ "${1:-}" = "--scaling" ] && scaling=1

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "slurm.sh: installing slurm-wlm and munge"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
if [ -z "${RAILVIB:-}" ]; then # RAILVIB=path/to/railvib skips the build
    cargo build --release --locked --quiet
    RAILVIB=$root/target/release/railvib
fi
export RAILVIB

D=$(mktemp -d /tmp/railvib-slurm.XXXXXX)
mkdir -p "$D/state" "$D/spool" "$D/log"
munge_pid=
cleanup() {
    local rc=$?
    set +e
    if [ -f "$D/slurmctld.pid" ]; then
        scancel --quiet $(squeue -h -o %A 2>/dev/null | sort -u) 2>/dev/null
        for _ in $(seq 100); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.2; done
    fi
    local pids=()
    for f in slurmd slurmctld; do
        [ -f "$D/$f.pid" ] && pids+=("$(cat "$D/$f.pid")")
    done
    [ -n "$munge_pid" ] && pids+=("$munge_pid")
    if [ ${#pids[@]} -gt 0 ]; then
        kill "${pids[@]}" 2>/dev/null
        for _ in $(seq 50); do
            alive=0
            for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
            [ $alive = 0 ] && break
            sleep 0.2
        done
        for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && kill -9 "$p"; done
        echo "slurm.sh: stopped slurmd, slurmctld and munged (pids ${pids[*]})"
    fi
    if [ "${KEEP:-0}" = 1 ] || [ $rc != 0 ]; then
        echo "slurm.sh: scratch directory kept: $D"
    else
        rm -rf "$D"
    fi
    exit $rc
}
trap cleanup EXIT
fail() {
    echo "slurm.sh: FAIL: $*" >&2
    for f in "$D"/log/*; do echo "--- $f" >&2; tail -20 "$f" >&2; done
    exit 1
}

# munge with its own key and socket, so nothing system-wide is touched.
dd if=/dev/urandom bs=1 count=1024 of="$D/munge.key" status=none
chmod 400 "$D/munge.key"
munged --force --key-file="$D/munge.key" --socket="$D/munge.socket" \
    --pid-file="$D/munged.pid" --log-file="$D/log/munged.log" --seed-file="$D/munge.seed"
for _ in $(seq 50); do [ -s "$D/munged.pid" ] && break; sleep 0.1; done
munge_pid=$(cat "$D/munged.pid")

H=$(hostname -s)
CPUS=$(nproc)
MEM=$(($(awk '/MemTotal/{print int($2 / 1024)}' /proc/meminfo) - 2048))
cat >"$D/slurm.conf" <<CONF
ClusterName=railvibci
SlurmctldHost=$H
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$D/munge.socket
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=$H CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$H Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$D/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 150); do
    [ "$(sinfo -h -o %t 2>/dev/null)" = idle ] && break
    sleep 0.2
done
[ "$(sinfo -h -o %t)" = idle ] || fail "the node did not come up: $(sinfo 2>&1)"
echo "slurm.sh: Slurm up on $H ($CPUS CPUs) in $D"

# 4 × 3 = 12 points of the Duffing oscillator, with stability (a few milliseconds each).
grid=("$root/examples/duffing.toml" --param nonlinear.0.coefficient=0.05:0.2:4
    --param force.0.amplitude=0.1,0.14,0.18 --stability)
combined=(sweep.csv sweep.json sweep.svg sweep.png)
sbatch_dir="$root/examples/slurm"

wait_jobs() { # job ids...; fails after 5 minutes
    for _ in $(seq 1500); do
        local left=0
        for j in "$@"; do [ -n "$(squeue -h -j "$j" 2>/dev/null)" ] && left=1; done
        [ $left = 0 ] && return 0
        sleep 0.2
    done
    fail "jobs $* still running after 5 minutes"
}
job_state() { # job id → "COMPLETED 0:0" for a job (or every task of an array)
    scontrol -o show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\) .*ExitCode=\([0-9:]*\) .*/\1 \2/p' | sort -u | tr '\n' ' '
}
same_bytes() { # dir_a dir_b
    for f in "${combined[@]}"; do
        cmp -s "$1/$f" "$2/$f" || fail "$2/$f differs from $1/$f"
    done
}

# 1. The array and its merge.
t0=$(date +%s.%N)
array=$(sbatch --parsable --array=0-3 -o "$D/log/sweep_%a.out" "$sbatch_dir/sweep.sbatch" \
    "${grid[@]}" --out "$D/sharded")
merge=$(sbatch --parsable --dependency=afterok:"$array" -o "$D/log/merge.out" \
    "$sbatch_dir/merge.sbatch" "$D/sharded" --out "$D/sharded")
wait_jobs "$array"
t1=$(date +%s.%N)
wait_jobs "$merge"
[ "$(job_state "$array")" = "COMPLETED 0:0 " ] || fail "array $array: $(job_state "$array")"
[ "$(job_state "$merge")" = "COMPLETED 0:0 " ] || fail "merge $merge: $(job_state "$merge")"
echo "slurm.sh: array $array (4 tasks, 12 points) in $(awk "BEGIN{print $t1 - $t0}") s; merge $merge done"

# 2. The same grid in one process.
"$RAILVIB" sweep "${grid[@]}" --out "$D/single" --quiet 2>"$D/log/single.out" ||
    fail "the single-process sweep failed"
same_bytes "$D/single" "$D/sharded"
echo "slurm.sh: merged files equal the single-process sweep byte for byte: ${combined[*]}"

# 3. Kill shard 2 of 4 after its first point, then resume it. The Duffing points above take a
# few milliseconds, too little to cancel a task between two of them, so this part uses 8 points
# of the default vehicle with stability (about a second each): shard 2 holds points 4 and 5.
kill_grid=(--param primary.beta=4:11:8 --stability)
"$RAILVIB" sweep "${kill_grid[@]}" --out "$D/kill-single" --quiet 2>"$D/log/kill-single.out" ||
    fail "the single-process sweep of the vehicle grid failed"
mkdir -p "$D/killed/points"
for k in 0 1 2 3 6 7; do
    cp "$D/kill-single/points/point-$(printf %06d $k).json" "$D/killed/points/"
done
one=(--array=2 --export=ALL,RAILVIB_SHARDS=4)
job=$(sbatch --parsable "${one[@]}" -o "$D/log/killed.out" "$sbatch_dir/sweep.sbatch" \
    "${kill_grid[@]}" --out "$D/killed")
for _ in $(seq 1500); do
    [ -f "$D/killed/points/point-000004.json" ] && break
    sleep 0.05
done
scancel "$job"
wait_jobs "$job"
present=()
for k in 4 5; do
    [ -f "$D/killed/points/point-00000$k.json" ] && present+=("$k")
done
[ ${#present[@]} -ge 1 ] || fail "the first point of shard 2 was never written"
[ ${#present[@]} -lt 2 ] || fail "shard 2 finished before it could be cancelled"
sum_before=$(cd "$D/killed/points" && sha256sum point-*.json)
missing=$((2 - ${#present[@]}))
echo "slurm.sh: shard 2 cancelled with point(s) ${present[*]} of 4 5 written"
job=$(sbatch --parsable "${one[@]}" -o "$D/log/resumed.out" "$sbatch_dir/sweep.sbatch" \
    "${kill_grid[@]}" --out "$D/killed" --resume)
wait_jobs "$job"
[ "$(job_state "$job")" = "COMPLETED 0:0 " ] || fail "resumed shard $job: $(job_state "$job")"
grep -q "points 4..6 of 8: $missing computed, ${#present[@]} skipped" "$D/log/resumed.out" ||
    fail "the resumed shard did not compute exactly the $missing missing point(s): $(cat "$D/log/resumed.out")"
while read -r sum name; do
    grep -q "$sum  $name" <(cd "$D/killed/points" && sha256sum "$name") ||
        fail "$name was rewritten by the resumed shard"
done <<<"$sum_before"
"$RAILVIB" merge "$D/killed" --out "$D/killed" 2>"$D/log/merge-killed.out" ||
    fail "the merge of the resumed study failed"
same_bytes "$D/kill-single" "$D/killed"
echo "slurm.sh: resume computed only the $missing missing point(s); its merge matches too"

# Throughput with 1 and 2 tasks (optional), on the 8 vehicle points.
if [ $scaling = 1 ]; then
    for tasks in 1 2; do
        for run in 1 2 3; do
            out="$D/scaling-$tasks-$run"
            t0=$(date +%s.%N)
            j=$(sbatch --parsable --array=0-$((tasks - 1)) -o "$D/log/scaling-%a.out" \
                "$sbatch_dir/sweep.sbatch" "${kill_grid[@]}" --out "$out")
            wait_jobs "$j"
            t1=$(date +%s.%N)
            "$RAILVIB" merge "$out" --out "$out" 2>/dev/null || fail "scaling merge failed"
            cpu=$(sed -n 's/.*"compute_time_s": \([0-9.e+-]*\).*/\1/p' "$out/manifest.json")
            awk -v t=$tasks -v r=$run -v w="$(awk "BEGIN{print $t1 - $t0}")" -v c="$cpu" \
                'BEGIN{printf "slurm.sh: scaling tasks=%d run=%d wall_s=%.2f points_per_s=%.3f compute_s_per_point=%.3f\n", t, r, w, 8 / w, c / 8}'
        done
    done
fi
echo "slurm.sh: OK"
