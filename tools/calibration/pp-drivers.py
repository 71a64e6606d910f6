#!/usr/bin/env python3
"""What sets a population's brachial pulse pressure (issue 29; docs/model.md, "History matching").

    tools/calibration/pp-drivers.py SUBJECTS.csv[.gz] [MORE ...] > report.md

Reads the training subjects of `coordinator export` files (the published database's
subjects.csv.gz, or an evaluation's farm exported with `coordinator export --no-waveforms`) and
writes, as Markdown:
- the brachial PP's quantiles and the two tails of the acceptance criterion (either arm's PP
  above 100 or below 25 mmHg, as `pulse::acceptance` judges it), and how many of each tail also
  fail the aorto-iliac reflection criterion |R_f| > 0.3;
- the PP distribution's spread against the most that the paper's counts allow (≤ 1 % below 25
  and ≤ 11.17 % above 100 together need the 88.83rd percentile over the 1st to be ≤ 4);
- a log-linear fit of the left brachial PP on the subject-level draws (and SV):
  ln PP = c + Σ e_k ln x_k, with each e_k (an elasticity: PP changes by e_k % for 1 % of x_k) and
  the share of ln PP's variance that e_k² var(ln x_k) accounts for;
- what the paper's two counts ask of the population: at the level that puts the paper's 11.17 %
  above 100 (every PP scaled alike), the share below 25 and the median; and the largest
  elasticity to α (steps of 0.05) that would bring the share below 25 to 1 % at that level.

The standard library only, so that it runs wherever the project does.
"""

import csv
import gzip
import math
import sys

DRAWS = [
    ("arterial_stiffness", "α, every systemic artery's wave speed"),
    ("aortic_stiffening", "β, the aorta's wave speed on top of α"),
    ("aortic_diameter_common", "the aorta's diameter factor"),
    ("diameter_common", "every other segment's diameter factor"),
    ("length_common", "every segment's length factor"),
    ("other_stiffness", "γ, every other vessel's wave speed"),
    ("k2", "the k-law's k2 factor"),
    ("heart_rate_per_min", "the sampled mean heart rate"),
    ("sv_ml", "the stroke volume (an outcome, not a draw)"),
]
REFLECTION_LIMIT = 0.3  # |R_f| > 0.3 rejects (docs/model.md, acceptance)
PP_LOW, PP_HIGH = 25.0, 100.0  # mmHg
PAPER_PP_OUT = 1115 / 9986  # the paper's PP rejections, all of them "too large"


def read(paths):
    rows = []
    for path in paths:
        opener = gzip.open if path.endswith(".gz") else open
        try:
            handle = opener(path, "rt", newline="")
        except OSError as error:
            sys.exit(f"pp-drivers: cannot read {path}: {error.strerror or error}")
        with handle:
            reader = csv.DictReader(handle)
            if "split" not in (reader.fieldnames or []):
                sys.exit(f"pp-drivers: {path} is not a subjects file of `coordinator export` (no column split)")
            for line, row in enumerate(reader, start=2):
                if row.get("split") != "train":
                    continue
                try:
                    left = float(row["brachial_left_sbp_mmhg"]) - float(row["brachial_left_dbp_mmhg"])
                    right = float(row["brachial_right_sbp_mmhg"]) - float(row["brachial_right_dbp_mmhg"])
                    rf = float(row["reflection_coefficient"])
                    draws = {name: float(row[name]) for name, _ in DRAWS}
                except KeyError as missing:
                    sys.exit(f"pp-drivers: {path} has no column {missing}")
                except ValueError:
                    continue  # a subject without a result (empty cells)
                if not all(math.isfinite(v) for v in [left, right, rf, *draws.values()]) or left <= 0:
                    sys.exit(f"pp-drivers: {path}, line {line}: a value is not finite or PP ≤ 0")
                rows.append({"left": left, "right": right, "rf": rf, **draws})
    return rows


def solve(a, b):
    """Gauss–Jordan elimination with partial pivoting (a small normal-equation system)."""
    n = len(b)
    m = [list(a[i]) + [b[i]] for i in range(n)]
    for i in range(n):
        pivot = max(range(i, n), key=lambda r: abs(m[r][i]))
        m[i], m[pivot] = m[pivot], m[i]
        if abs(m[i][i]) < 1e-12:
            sys.exit("pp-drivers: the draws are collinear (too few subjects?)")
        for r in range(n):
            if r != i:
                f = m[r][i] / m[i][i]
                m[r] = [x - f * y for x, y in zip(m[r], m[i])]
    return [m[i][n] / m[i][i] for i in range(n)]


def main(paths):
    rows = read(paths)
    n = len(rows)
    if n < 30:
        sys.exit(f"pp-drivers: {n} training subjects with a result; 30 or more are needed")
    high = [r for r in rows if max(r["left"], r["right"]) > PP_HIGH]
    low = [r for r in rows if min(r["left"], r["right"]) < PP_LOW]
    fails_rf = lambda group: sum(abs(r["rf"]) > REFLECTION_LIMIT for r in group)
    pp = sorted(r["left"] for r in rows)
    q = lambda p: pp[round(p * (n - 1))]
    print(f"# What sets brachial PP: {n} training subjects\n")
    shown = paths if len(paths) <= 3 else [paths[0], "…", paths[-1]]
    print(f"From {len(paths)} file(s): " + ", ".join(p if p == "…" else f"`{p}`" for p in shown) + "\n")
    print("| left brachial PP, mmHg | 1 % | 5 % | 25 % | 50 % | 75 % | 95 % | 99 % |")
    print("|---|---|---|---|---|---|---|---|")
    print("| quantile | " + " | ".join(f"{q(p):.1f}" for p in (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)) + " |\n")
    print(f"- PP above 100 (either arm): {len(high)} ({100 * len(high) / n:.1f} %), "
          f"of which {fails_rf(high)} also fail |R_f| > 0.3")
    print(f"- PP below 25 (either arm): {len(low)} ({100 * len(low) / n:.1f} %), "
          f"of which {fails_rf(low)} also fail |R_f| > 0.3")
    print(f"- every subject: {100 * fails_rf(rows) / n:.1f} % fail |R_f| > 0.3\n")
    # The spread the paper's counts leave room for, whatever the level: with at most 11.17 % of
    # subjects above 100 (its 1115 PP rejections of 9986, all "too large") and at most 1 % below 25
    # (the band), the 88.83rd percentile of the larger arm's PP over the 1st percentile of the
    # smaller arm's must be at most 100/25 = 4. A change that scales every subject's PP alike
    # (the level) leaves this ratio as it is.
    larger = sorted(max(r["left"], r["right"]) for r in rows)
    smaller = sorted(min(r["left"], r["right"]) for r in rows)
    upper, lower = larger[round((1 - PAPER_PP_OUT) * (n - 1))], smaller[round(0.01 * (n - 1))]
    print(f"- the spread: the {100 * (1 - PAPER_PP_OUT):.2f}th percentile of the larger arm's PP "
          f"({upper:.1f}) over the 1st of the smaller arm's ({lower:.1f}) is **{upper / lower:.2f}**; "
          f"the paper's counts allow at most {PP_HIGH / PP_LOW:.0f} (a level that meets both bands "
          f"exists only then)\n")

    names = [name for name, _ in DRAWS]
    x = [[1.0] + [math.log(r[name]) for name in names] for r in rows]
    y = [math.log(r["left"]) for r in rows]
    k = len(x[0])
    a = [[sum(row[i] * row[j] for row in x) for j in range(k)] for i in range(k)]
    b = [sum(row[i] * v for row, v in zip(x, y)) for i in range(k)]
    coef = solve(a, b)
    mean_y = sum(y) / n
    var_y = sum((v - mean_y) ** 2 for v in y) / n
    residual = sum((v - sum(c * xi for c, xi in zip(coef, row))) ** 2 for row, v in zip(x, y)) / n
    print(f"ln PP (left brachial) on the logs of the draws: R² {1 - residual / var_y:.3f}, "
          f"SD of ln PP {math.sqrt(var_y):.3f}\n")
    print("| draw | what | elasticity | share of var(ln PP) |")
    print("|---|---|---|---|")
    for i, name in enumerate(names, start=1):
        column = [row[i] for row in x]
        mean = sum(column) / n
        var = sum((v - mean) ** 2 for v in column) / n
        what = dict(DRAWS)[name]
        print(f"| {name} | {what} | {coef[i]:+.2f} | {100 * coef[i] ** 2 * var / var_y:.0f} % |")
    print("\nA share is e_k² var(ln x_k) / var(ln PP); the draws are independent, SV is not, so the "
          "shares need not add to R².")
    level_and_shape(rows, coef[names.index("arterial_stiffness") + 1])


def at_paper_level(larger, smaller):
    """Scales every PP alike so that 11.17 % of the larger arms lie above 100, as in the paper;
    returns the factor, the share below 25 then and the smaller arm's median."""
    n = len(larger)
    factor = PP_HIGH / sorted(larger)[round((1 - PAPER_PP_OUT) * (n - 1))]
    below = sum(v * factor < PP_LOW for v in smaller) / n
    return factor, below, factor * sorted(smaller)[n // 2]


def level_and_shape(rows, elasticity):
    """What the paper's two PP counts ask of this population: its level, and PP's elasticity to α.

    The level: every PP scaled alike until the paper's share lies above 100. The shape: each
    subject's PP times α^(e − ê), with ê the fitted elasticity, so that PP follows α with
    elasticity e and everything else as before (the fit explains ln PP almost whole, R² above)."""
    larger = [max(r["left"], r["right"]) for r in rows]
    smaller = [min(r["left"], r["right"]) for r in rows]
    factor, below, median = at_paper_level(larger, smaller)
    print(f"\nAt the paper's level (every PP × {factor:.2f}, so that {100 * PAPER_PP_OUT:.2f} % lie above "
          f"100): {100 * below:.1f} % below 25, the median PP {median:.0f} mmHg.")
    needed = None
    for step in range(41):
        e = round(elasticity - 0.05 * step, 2)
        shape = [r["arterial_stiffness"] ** (e - elasticity) for r in rows]
        _, below_e, median_e = at_paper_level([v * f for v, f in zip(larger, shape)],
                                              [v * f for v, f in zip(smaller, shape)])
        if below_e <= 0.01:
            needed = (e, below_e, median_e)
            break
    if needed is None:
        print(f"No elasticity to α from {elasticity:+.2f} down to {elasticity - 2:+.2f} brings PP below 25 to 1 % at that level.")
    elif needed[0] == round(elasticity, 2):
        print(f"At that level PP below 25 is already within 1 %, with this population's elasticity to α ({elasticity:+.2f}).")
    else:
        print(f"For at most 1 % below 25 at that level, PP's elasticity to α would have to be {needed[0]:+.2f} or less "
              f"(this population's: {elasticity:+.2f}); then {100 * needed[1]:.1f} % lie below 25 and the median is "
              f"{needed[2]:.0f} mmHg (steps of 0.05).")


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) > 1 else 2)
    main(sys.argv[1:])
