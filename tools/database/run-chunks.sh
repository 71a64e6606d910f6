#!/usr/bin/env bash
# Runs chunks of a published database, one after another, each as an ordinary farm study:
#
#   tools/database/run-chunks.sh [--faults] DATABASE CHUNK...   e.g.  vdb-4242 train-00 train-01 test-00
#
# For each chunk: `coordinator run coordinator/studies/DATABASE/CHUNK.toml --no-analysis` (a rerun
# resumes the chunk's farm under out/DATABASE/CHUNK), then `coordinator export --gzip
# --no-waveforms` into data/DATABASE/CHUNK/, a run.json beside it (command, code, times, cores),
# `coordinator manifest data/DATABASE`, and a git commit of that chunk alone, so an interruption
# loses at most the chunk in progress. A chunk already in data/ is skipped.
#
# --faults: each chunk's farm runs under faults instead, through tools/database/fault-farm.py (the
# worker killed with SIGKILL about every 10 min and restarted, the coordinator killed once at half
# the chunk and restarted; `coordinator check --finished` must pass), and run.json carries its
# record of the faults (OUT/faults.json) under "faults". PULSEFARM_FAULT_ARGS adds options to it.
#
# PULSEFARM_BIN: the folder holding the `coordinator` and `worker` binaries that simulate and
# export (default target/release). Build them from a clean checkout of the commit the database's
# manifest names: the code version of every row must be the same for the chunks to merge.
# PULSEFARM_MANIFEST_BIN: the folder of the `coordinator` that writes the manifest (default
# PULSEFARM_BIN); a failed manifest is reported and the chunk committed all the same.
set -euo pipefail
cd "$(dirname "$0")/../.."
faults=false
if [ "${1:-}" = --faults ]; then
    faults=true
    shift
fi
if [ $# -lt 2 ]; then
    sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
database=$1
shift
bin=${PULSEFARM_BIN:-target/release}
coordinator="$bin/coordinator"
manifest_coordinator="${PULSEFARM_MANIFEST_BIN:-$bin}/coordinator"
cores=$(nproc)
for chunk in "$@"; do
    study="coordinator/studies/$database/$chunk.toml"
    out="out/$database/$chunk"
    data="data/$database/$chunk"
    if [ ! -f "$study" ]; then
        echo "run-chunks: no study file $study" >&2
        exit 2
    fi
    if [ -f "$data/subjects.csv.gz" ]; then
        echo "run-chunks: $chunk is published already ($data), skipped" >&2
        continue
    fi
    started=$(date -u +%Y-%m-%dT%H:%M:%SZ)
    t0=$(date +%s)
    export_command="coordinator export --db $out/farm.sqlite --out $data --format csv --gzip --no-waveforms"
    if $faults; then
        # shellcheck disable=SC2086
        python3 tools/database/fault-farm.py "$study" "$out" --bin "$bin" --slots "$cores" ${PULSEFARM_FAULT_ARGS:-}
        farm_command="tools/database/fault-farm.py $study $out --slots $cores ${PULSEFARM_FAULT_ARGS:-}"
        fault_record=$(cat "$out/faults.json")
    else
        "$coordinator" run "$study" --no-analysis --out "$out" --local-workers 1 --slots-per-worker "$cores"
        farm_command="coordinator run $study --no-analysis --out $out --local-workers 1 --slots-per-worker $cores"
        fault_record=null
    fi
    "$coordinator" export --db "$out/farm.sqlite" --out "$data" --format csv --gzip --no-waveforms
    t1=$(date +%s)
    cat > "$data/run.json" <<JSON
{
  "chunk": "$chunk",
  "command": "$farm_command; $export_command",
  "coordinator": "$("$coordinator" --version)",
  "started_utc": "$started",
  "finished_utc": "$(date -u +%Y-%m-%dT%H:%M:%SZ)",
  "wall_s": $((t1 - t0)),
  "cores": $cores,
  "host": "$(uname -n)",
  "faults": $fault_record
}
JSON
    "$manifest_coordinator" manifest "data/$database" || echo "run-chunks: the manifest was not written" >&2
    for attempt in 1 2 3 4 5; do
        paths=("$data")
        [ -f "data/$database/manifest.json" ] && paths+=("data/$database/manifest.json")
        if git add "${paths[@]}" && git commit -q -m "data/$database: chunk $chunk" -- "${paths[@]}"; then
            break
        fi
        sleep 5
    done
done
