#!/usr/bin/env bash
# The farm's coordinator as a Slurm job: serves the study and publishes its address on the
# shared filesystem for the worker array (workers.sbatch).
#   export PULSEFARM_DIR=/shared/project/farm     # on the shared filesystem, seen by every node
#   sbatch deploy/slurm/coordinator.sbatch
# PULSEFARM_DIR/coordinator.url    http://<this node>:<port>, written once /healthz answers
# PULSEFARM_DIR/token              the study's bearer token (mode 0600), for the workers
# PULSEFARM_DB                     the database; default PULSEFARM_DIR/farm.sqlite (see README:
#                                  SQLite's WAL needs a local disk, or one exclusive coordinator)
#
#SBATCH --job-name=pulsefarm-coordinator
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=7-00:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=pulsefarm-coordinator-%j.log
set -euo pipefail

farm_dir="${PULSEFARM_DIR:?set PULSEFARM_DIR to a directory on the shared filesystem}"
db="${PULSEFARM_DB:-$farm_dir/farm.sqlite}"
study="${PULSEFARM_STUDY:-$farm_dir/study.toml}"
port="${PULSEFARM_PORT:-8080}"
coordinator="${PULSEFARM_COORDINATOR_BIN:-coordinator}"
umask 077
mkdir -p "$farm_dir" "$(dirname "$db")"

# A stale address from an earlier run must not send workers to the wrong node.
rm -f "$farm_dir/coordinator.url"

# Every interface, because the workers run on other nodes: the read-only views are then open
# to the cluster network (worker and admin calls still need the token).
"$coordinator" serve --db "$db" --listen "0.0.0.0:$port" --study "$study" &
coordinator_pid=$!

# Slurm sends TERM to this shell 120 s before the time limit (and on scancel): pass it on.
terminating=0
# shellcheck disable=SC2317  # called by the trap
on_term() {
    terminating=1
    kill -TERM "$coordinator_pid" 2>/dev/null || true
}
trap on_term TERM

# Publish the address once the coordinator answers (the token exists by then).
url="http://$(hostname --fqdn):$port"
for _ in $(seq 1 120); do
    if ! kill -0 "$coordinator_pid" 2>/dev/null; then break; fi
    if curl --fail --silent --max-time 2 "http://127.0.0.1:$port/healthz" >/dev/null; then
        install -m 0600 "$db.token" "$farm_dir/token.tmp" && mv "$farm_dir/token.tmp" "$farm_dir/token"
        printf '%s\n' "$url" >"$farm_dir/coordinator.url.tmp" && mv "$farm_dir/coordinator.url.tmp" "$farm_dir/coordinator.url"
        echo "pulsefarm: coordinator at $url (dashboard: ssh -L $port:$(hostname --fqdn):$port, then http://127.0.0.1:$port/)"
        break
    fi
    sleep 1
done

# `wait` returns early when the trap runs; wait again for the coordinator's own exit status.
status=0
wait "$coordinator_pid" || status=$?
if [[ $terminating -eq 1 ]]; then
    status=0
    wait "$coordinator_pid" 2>/dev/null || status=$?
fi
rm -f "$farm_dir/coordinator.url"
# The time limit is near: come back (on whichever node) once the database is closed. After
# scancel the job is already cancelled and Slurm refuses the requeue, as it should.
if [[ $terminating -eq 1 ]]; then
    echo "pulsefarm: coordinator stopped (exit $status); requeueing"
    scontrol requeue "$SLURM_JOB_ID" 2>/dev/null || true
fi
exit "$status"
