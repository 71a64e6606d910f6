#!/usr/bin/env bash
# Runs a calibration design of `coordinator calibrate --design` one point at a time and commits
# each point's report (its study.toml, acceptance.json and acceptance.md, and for a population's
# point its pp-drivers.md) under
# docs/calibration/<design>/<evaluation>/ as soon as it exists, with the design's design.toml and
# design.csv beside them: a design of hours survives any stop, and its reports are in the
# repository point by point. The farms (SQLite, waveforms) stay in OUT.
#
#   tools/calibration/run-design.sh DESIGN.toml [FIRST [LAST]]
#
# Points FIRST to LAST − 1 (default: all); a point evaluated before is skipped by the coordinator
# (and committed if it was not). Environment: COORDINATOR (default target/release/coordinator,
# with the worker beside it), OUT (default out/calibration), STEP (points a call and a commit,
# default 1; a screen's points take seconds, so commit them by the 32, say).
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

step=${STEP:-1}
[[ $step =~ ^[1-9][0-9]*$ ]] || { echo "run-design: STEP=$step is not a positive number" >&2; exit 2; }
for ((i = first; i < last; i += step)); do
    end=$((i + step < last ? i + step : last))
    "$coordinator" calibrate --design "$design" --out "$out" --points "$i..$end"
    cp "$out/$name/design.toml" "$out/$name/design.csv" "$docs/"
    [[ -f $out/$name/points.csv ]] && cp "$out/$name/points.csv" "$docs/"
    for ((p = i; p < end; p++)); do
        evaluation=$(awk -F, -v p="$p" 'NR > 1 && $1 == p { print $2 }' "$out/$name/design.csv")
        mkdir -p "$docs/$evaluation"
        cp "$out/$name/$evaluation/study.toml" "$out/$name/$evaluation/acceptance.json" \
            "$out/$name/$evaluation/acceptance.md" "$docs/$evaluation/"
        # A population's point also gets what sets its brachial PP (tools/calibration/pp-drivers.py,
        # from the farm's export without waveforms), where Python is there to run it.
        farm=$out/$name/$evaluation/farm/farm.sqlite
        if [[ -f $farm && ! -f $docs/$evaluation/pp-drivers.md ]] && command -v python3 > /dev/null; then
            # A diagnostic: if it fails, say so and go on with the design.
            if ! { "$coordinator" export --db "$farm" --out "$out/$name/$evaluation/export" --no-waveforms > /dev/null &&
                tools/calibration/pp-drivers.py "$out/$name/$evaluation/export/subjects.csv" \
                    | sed "s#^From 1 file(s): .*#From the evaluation's farm (\`coordinator export --no-waveforms\`)#" \
                    > "$docs/$evaluation/pp-drivers.md"; }; then
                echo "run-design: no pp-drivers.md for $evaluation (above: why)" >&2
                rm -f "$docs/$evaluation/pp-drivers.md"
            fi
        fi
    done
    if ((end == i + 1)); then
        commit "calibration $name: point $i of $points ($evaluation)"
    else
        commit "calibration $name: points $i to $((end - 1)) of $points"
    fi
done
