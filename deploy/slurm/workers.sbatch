#!/usr/bin/env bash
# The farm's workers as a Slurm job array: each array task is one worker with one simulation per
# allocated CPU. Start it after the coordinator job (coordinator.sbatch):
#   export PULSEFARM_DIR=/shared/project/farm
#   sbatch --array=0-31 deploy/slurm/workers.sbatch
# The worker's exit codes decide what Slurm does next:
#   0   drained: the study is done (array task completes), or Slurm's TERM before the time
#       limit made it release its jobs, which then requeues the task to carry on
#   75  the coordinator was unreachable past the worker's budget: requeue (it may have moved
#       to another node, and writes its new address to PULSEFARM_DIR/coordinator.url)
#   78  bad configuration or token, or quarantined: fail, do not requeue (would fail again)
#
#SBATCH --job-name=pulsefarm-worker
#SBATCH --array=0-7
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=2G
#SBATCH --time=24:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=pulsefarm-worker-%A_%a.log
set -euo pipefail

farm_dir="${PULSEFARM_DIR:?set PULSEFARM_DIR to the directory of the coordinator job}"
worker="${PULSEFARM_WORKER_BIN:-worker}"
task="${SLURM_ARRAY_TASK_ID:-0}"

# The coordinator job writes its address once it serves; wait for it (10 min at most).
for _ in $(seq 1 120); do
    [[ -s "$farm_dir/coordinator.url" && -s "$farm_dir/token" ]] && break
    sleep 5
done
if [[ ! -s "$farm_dir/coordinator.url" ]]; then
    echo "pulsefarm: no $farm_dir/coordinator.url after 10 min: is the coordinator job running?" >&2
    scontrol requeue "$SLURM_JOB_ID"
    exit 75
fi
url="$(cat "$farm_dir/coordinator.url")"

# The spool is per array task on the shared filesystem, so a requeued task on another node
# resends what it had finished but not yet delivered.
export PULSEFARM_SPOOL="$farm_dir/spool/task-$task"
mkdir -p "$PULSEFARM_SPOOL"

"$worker" --url "$url" --token-file "$farm_dir/token" --slots "${SLURM_CPUS_PER_TASK:-1}" &
worker_pid=$!

terminating=0
# shellcheck disable=SC2317  # called by the trap
on_term() {
    terminating=1
    kill -TERM "$worker_pid" 2>/dev/null || true
}
trap on_term TERM

# `wait` returns early when the trap runs; wait again for the worker's own exit status.
status=0
wait "$worker_pid" || status=$?
if [[ $terminating -eq 1 ]]; then
    status=0
    wait "$worker_pid" 2>/dev/null || status=$?
fi

case "$status" in
    0)
        if [[ $terminating -eq 1 ]]; then
            echo "pulsefarm: drained before the time limit; requeueing to carry on"
            scontrol requeue "$SLURM_JOB_ID" || true
        fi
        exit 0
        ;;
    75)
        echo "pulsefarm: coordinator unreachable; requeueing"
        scontrol requeue "$SLURM_JOB_ID" || true
        exit 75
        ;;
    78)
        echo "pulsefarm: configuration, token or quarantine problem (exit 78); not requeueing" >&2
        exit 78
        ;;
    *)
        exit "$status"
        ;;
esac
