#!/usr/bin/env python3
"""Sets two `coordinator analyze` runs of the same models side by side: the paper's refit reps
against the cheaper fixed-hyperparameter reps (or any two methods), model by model.

    tools/database/compare-intervals.py REFIT_DIR FIXED_DIR [--tolerance 0.02]

Each DIR is an analyze output folder (tables.csv, results.jsonl). Prints a Markdown table: the
point r (the same fit in both runs), each run's 95 % interval, the differences of the ends, and,
from the logs, each run's bootstrap replicates (median, and how many lie more than 0.1 below the
point estimate). Exits 0 when every model has both intervals with both ends within the tolerance,
1 otherwise, 2 on bad input. Standard library only.
"""

import csv
import json
import statistics
import sys


def tables(folder):
    with open(f"{folder}/tables.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {f"{r['setup']}/{r['inputs']}/{r['target']}": r for r in rows}


def replicates(folder):
    reps = {}
    with open(f"{folder}/results.jsonl") as handle:
        next(handle)
        for line in handle:
            if not line.strip():
                continue
            record = json.loads(line)
            if record["kind"] == "bootstrap" and record["r"] is not None:
                reps.setdefault(record["model"], []).append(record["r"])
    return reps


def number(text):
    return float(text) if text not in ("", None) else None


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    tolerance = 0.02
    if "--tolerance" in argv:
        tolerance = float(argv[argv.index("--tolerance") + 1])
        args.remove(argv[argv.index("--tolerance") + 1])
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    (a_dir, b_dir) = args
    a, b = tables(a_dir), tables(b_dir)
    a_reps, b_reps = replicates(a_dir), replicates(b_dir)
    if set(a) != set(b):
        print(f"the runs hold different models: {sorted(set(a) ^ set(b))}", file=sys.stderr)
        return 2
    print(
        "| model | r | refit CI | fixed-θ CI | Δ low | Δ high | refit reps: median, > 0.1 below r"
        " | fixed-θ reps: median, > 0.1 below r |"
    )
    print("|---|---|---|---|---|---|---|---|")
    passed = 0
    for model in a:
        r = number(a[model]["r"])
        if r != number(b[model]["r"]):
            print(f"{model}: the point estimates differ ({a[model]['r']} against {b[model]['r']})", file=sys.stderr)
            return 2
        ends = [number(x[model][k]) for x in (a, b) for k in ("ci_lo", "ci_hi")]

        def interval(lo, hi):
            return "—" if lo is None or hi is None else f"{lo:.3f}–{hi:.3f}"

        if None in ends:
            low = high = None
        else:
            low, high = abs(ends[0] - ends[2]), abs(ends[1] - ends[3])
            passed += low <= tolerance and high <= tolerance

        def spread(reps):
            reps = reps.get(model, [])
            if not reps:
                return "—"
            below = sum(1 for x in reps if x < r - 0.1)
            return f"{statistics.median(reps):.3f}, {below} of {len(reps)}"

        delta = lambda d: "—" if d is None else f"{d:.3f}"
        print(
            f"| {model} | {r:.3f} | {interval(ends[0], ends[1])} | {interval(ends[2], ends[3])} | "
            f"{delta(low)} | {delta(high)} | {spread(a_reps)} | {spread(b_reps)} |"
        )
    print(f"\n{passed} of {len(a)} models have both ends within {tolerance}.")
    return 0 if passed == len(a) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
