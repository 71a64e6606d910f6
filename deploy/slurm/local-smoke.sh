#!/usr/bin/env bash
# Runs coordinator.sbatch and workers.sbatch on this machine without Slurm, to check what they
# do with real binaries: the address and token files, the exit-code contract and the requeues.
# A stand-in `scontrol` on PATH records requeue requests; `coordinator serve --study` is given
# noop test jobs instead (no physics). Usage:
#   deploy/slurm/local-smoke.sh COORDINATOR_BIN WORKER_BIN
# Checks, each printed as ok/FAIL:
#   the coordinator job publishes coordinator.url and token (0600) once it serves;
#   a worker task drains the study and exits 0 without a requeue;
#   a worker task told to stop (TERM) while jobs remain exits 0 and asks for a requeue;
#   a wrong token exits 78 without a requeue; an unreachable coordinator exits 75 with one;
#   the coordinator job stops on TERM, removes coordinator.url and asks for a requeue.
set -euo pipefail

coordinator_bin="$(realpath "${1:?usage: local-smoke.sh COORDINATOR_BIN WORKER_BIN}")"
worker_bin="$(realpath "${2:?usage: local-smoke.sh COORDINATOR_BIN WORKER_BIN}")"
slurm_dir="$(cd "$(dirname "$0")" && pwd)"
scratch="$(mktemp -d -t pulsefarm-slurm-smoke-XXXXXX)"
coordinator_job=""
cleanup() {
    if [[ -n "$coordinator_job" ]]; then kill -TERM "$coordinator_job" 2>/dev/null || true; fi
    rm -rf "$scratch"
}
trap cleanup EXIT
passed=0
failed=0
expect() {
    local name="$1"
    shift
    if "$@"; then passed=$((passed + 1)); echo "ok    $name"; else failed=$((failed + 1)); echo "FAIL  $name"; fi
}

mkdir -p "$scratch/bin" "$scratch/farm"
cat >"$scratch/bin/scontrol" <<'STUB'
#!/usr/bin/env bash
echo "$*" >>"$PULSEFARM_DIR/scontrol.log"
STUB
# The coordinator job's `--study FILE` becomes a study of noop jobs.
cat >"$scratch/bin/coordinator" <<STUB
#!/usr/bin/env bash
args=()
while [[ \$# -gt 0 ]]; do
    if [[ "\$1" == --study ]]; then args+=(--test-jobs "\${SMOKE_JOBS:-20}"); shift 2; else args+=("\$1"); shift; fi
done
exec "$coordinator_bin" "\${args[@]}"
STUB
chmod +x "$scratch/bin/scontrol" "$scratch/bin/coordinator"
export PATH="$scratch/bin:$PATH"
export PULSEFARM_DIR="$scratch/farm"
export PULSEFARM_PORT
PULSEFARM_PORT="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
export PULSEFARM_COORDINATOR_BIN="$scratch/bin/coordinator" PULSEFARM_WORKER_BIN="$worker_bin"
touch "$PULSEFARM_DIR/scontrol.log"
requeues() { grep -c "^requeue $1\$" "$PULSEFARM_DIR/scontrol.log" || true; }
worker_task() { # JOB_ID [ENV=VALUE…]: runs one array task, prints its exit status
    local job="$1" status=0
    shift
    env SLURM_JOB_ID="$job" SLURM_ARRAY_TASK_ID="$job" SLURM_CPUS_PER_TASK=2 "$@" \
        bash "$slurm_dir/workers.sbatch" >"$scratch/worker-$job.log" 2>&1 || status=$?
    echo "$status"
}

# A study of 5000 noop jobs: more than a worker finishes before it is told to stop.
SMOKE_JOBS=5000 SLURM_JOB_ID=100 bash "$slurm_dir/coordinator.sbatch" >"$scratch/coordinator.log" 2>&1 &
coordinator_job=$!
for _ in $(seq 1 100); do [[ -s "$PULSEFARM_DIR/coordinator.url" ]] && break; sleep 0.2; done
expect "coordinator job publishes coordinator.url" test -s "$PULSEFARM_DIR/coordinator.url"
expect "coordinator job publishes the token, mode 0600" \
    test "$(stat -c %a "$PULSEFARM_DIR/token" 2>/dev/null)" = 600

# TERM while jobs remain: drained (exit 0) and requeued to carry on.
env SLURM_JOB_ID=201 SLURM_ARRAY_TASK_ID=1 SLURM_CPUS_PER_TASK=2 \
    bash "$slurm_dir/workers.sbatch" >"$scratch/worker-201.log" 2>&1 &
task=$!
# Stop it as soon as it has recorded a result.
for _ in $(seq 1 200); do
    curl --silent "http://127.0.0.1:$PULSEFARM_PORT/api/v1/status" | python3 -c \
        'import json, sys; sys.exit(0 if json.load(sys.stdin)["counts"]["succeeded"] > 0 else 1)' && break
    sleep 0.1
done
kill -TERM "$task"
status=0
wait "$task" || status=$?
expect "worker task told to stop exits 0 (exit $status)" test "$status" -eq 0
expect "worker task told to stop asks for a requeue" test "$(requeues 201)" -eq 1

# The rest of the study: done, exit 0, no requeue.
status="$(worker_task 202)"
expect "worker task that finishes the study exits 0 (exit $status)" test "$status" -eq 0
expect "worker task that finishes the study is not requeued" test "$(requeues 202)" -eq 0

# A wrong token: 78, no requeue.
cp "$PULSEFARM_DIR/token" "$scratch/token.good"
printf '%064d\n' 0 >"$PULSEFARM_DIR/token"
status="$(worker_task 203)"
cp "$scratch/token.good" "$PULSEFARM_DIR/token"
expect "worker task with a wrong token exits 78 (exit $status)" test "$status" -eq 78
expect "worker task with a wrong token is not requeued" test "$(requeues 203)" -eq 0

# The coordinator job told to stop: clean exit, address gone, requeue asked.
kill -TERM "$coordinator_job"
status=0
wait "$coordinator_job" || status=$?
coordinator_job=""
expect "coordinator job stops on TERM (exit $status)" test "$status" -eq 0
expect "coordinator job removes coordinator.url" test ! -e "$PULSEFARM_DIR/coordinator.url"
expect "coordinator job asks for a requeue" test "$(requeues 100)" -eq 1

# An address nobody answers at: 75 after the (shortened) budget, requeued.
echo "http://127.0.0.1:$PULSEFARM_PORT" >"$PULSEFARM_DIR/coordinator.url"
status="$(worker_task 204 PULSEFARM_UNREACHABLE_BUDGET_S=2)"
expect "worker task without a coordinator exits 75 (exit $status)" test "$status" -eq 75
expect "worker task without a coordinator is requeued" test "$(requeues 204)" -eq 1

if [[ $failed -gt 0 ]]; then
    for log in "$scratch"/*.log "$PULSEFARM_DIR/scontrol.log"; do
        [[ -f "$log" ]] && { echo "---- $(basename "$log")"; tail -n 20 "$log"; }
    done
fi
echo "deploy/slurm/local-smoke.sh: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
