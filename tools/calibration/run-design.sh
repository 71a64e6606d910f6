#!/usr/bin/env bash
# Runs a calibration design of `coordinator calibrate --design` one point at a time and commits
# each point's report (its study.toml, acceptance.json and acceptance.md) under
# docs/calibration/<design>/<evaluation>/ as soon as it exists, with the design's design.toml and
# design.csv beside them: a design of hours survives any stop, and its reports are in the
# repository point by point. The farms (SQLite, waveforms) stay in OUT.
#
#   tools/calibration/run-design.sh DESIGN.toml [FIRST [LAST]]
#
# Points FIRST to LAST − 1 (default: all); a point evaluated before is skipped by the coordinator
# (and committed if it was not). Environment: COORDINATOR (default target/release/coordinator,
# with the worker beside it), OUT (default out/calibration).
set -euo pipefail
cd "$(dirname "$0")/../.."

design=$1
first=${2:-0}
coordinator=${COORDINATOR:-target/release/coordinator}
out=${OUT:-out/calibration}
name=$(sed -n 's/^name *= *"\(.*\)"/\1/p' "$design" | head -n 1)
[[ -n $name ]] || { echo "run-design: $design has no name" >&2; exit 2; }

# The design's points (design.csv) exist once the coordinator has read the design: ask for none.
"$coordinator" calibrate --design "$design" --out "$out" --points 0..0
points=$(($(wc -l < "$out/$name/design.csv") - 1))
last=${3:-$points}
docs=docs/calibration/$name
mkdir -p "$docs"

commit() {
    # Only the design's own folder, so that work in progress elsewhere stays out of the commit;
    # a moment's wait if another git command holds the index.
    for _ in 1 2 3 4 5; do
        git add "$docs" && git commit -q -m "$1" -- "$docs" && return 0
        git diff --cached --quiet -- "$docs" && return 0
        sleep 5
    done
    echo "run-design: could not commit $docs" >&2
    return 1
}

for ((i = first; i < last; i++)); do
    "$coordinator" calibrate --design "$design" --out "$out" --points "$i..$((i + 1))"
    evaluation=$(awk -F, -v p="$i" 'NR > 1 && $1 == p { print $2 }' "$out/$name/design.csv")
    mkdir -p "$docs/$evaluation"
    cp "$out/$name/design.toml" "$out/$name/design.csv" "$docs/"
    [[ -f $out/$name/points.csv ]] && cp "$out/$name/points.csv" "$docs/"
    cp "$out/$name/$evaluation/study.toml" "$out/$name/$evaluation/acceptance.json" \
        "$out/$name/$evaluation/acceptance.md" "$docs/$evaluation/"
    commit "calibration $name: point $i of $points ($evaluation)"
done
