#!/usr/bin/env bash
# A learning curve of a published database: r of some models against the number of accepted
# training subjects they are fitted on, the test split the same throughout.
#
#   tools/database/learning-curve.sh DATABASE OUT.csv MODELS N...
#       e.g.  vdb-4242 data/vdb-4242/results/learning_curve.csv PTT_LCA/ff+p/aPWV,PTT_RFem/ff/aPWV 100 300 1000 all
#
# For each N: `coordinator analyze --dataset <every chunk> --train-subjects N --bootstrap 0
# --models MODELS` into out/learning-curve/DATABASE/nN (`all`: no --train-subjects). The cuts are
# nested (the first N accepted training subjects in the seed's order). OUT.csv gets one line per
# model and N: `training_subjects,setup,inputs,target,r` (training_subjects: the N, or every
# accepted training subject for `all`; a model leaves out the few whose inputs are missing, as
# its report says). Point estimates: the fits are deterministic, so a rerun gives the same file.
#
# PULSEFARM_BIN: the folder holding `coordinator` (default target/release).
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ $# -lt 4 ]; then
    sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
database=$1
out=$2
models=$3
shift 3
coordinator="${PULSEFARM_BIN:-target/release}/coordinator"
datasets=()
for file in data/"$database"/*/subjects.csv.gz; do
    datasets+=(--dataset "$file")
done
lines=()
for n in "$@"; do
    dir="out/learning-curve/$database/n$n"
    cut=()
    if [ "$n" != all ]; then
        cut=(--train-subjects "$n")
    fi
    "$coordinator" analyze "${datasets[@]}" --out "$dir" --bootstrap 0 --models "$models" "${cut[@]}" --threads 1 >&2
    # tables.csv: setup,inputs,target,r,ci_lo,ci_hi.
    if [ "$n" = all ]; then
        size=$(gzip -dc data/"$database"/*/subjects.csv.gz | awk -F, 'NR == 1 || $1 == "subject" {
                   for (i = 1; i <= NF; i++) { if ($i == "split") s = i; if ($i == "accepted") a = i }; next }
               $s == "train" && $a == "true" { n++ } END { print n }')
    else
        size=$n
    fi
    while IFS= read -r line; do
        lines+=("$size,$(echo "$line" | cut -d, -f1-4)")
    done < <(tail -n +2 "$dir/tables.csv")
done
mkdir -p "$(dirname "$out")"
{
    echo "training_subjects,setup,inputs,target,r"
    printf '%s\n' "${lines[@]}"
} > "$out"
echo "$out: ${#lines[@]} lines" >&2
