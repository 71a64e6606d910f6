#!/usr/bin/env python3
"""Where a design's points put the systemic arterial compliance, and what that does to brachial PP
(issue 29; docs/model.md, "History matching").

    tools/calibration/compliance-budget.py DESIGN_DIR [MORE ...] > report.md

A design directory is what `coordinator calibrate --design` commits (docs/calibration/wave-2/):
its design.csv (point, evaluation, the knobs) and, for a population's point, the evaluation's
pp-drivers.md (tools/calibration/pp-drivers.py). For every point with both, it writes as Markdown:
- the baseline subject's arterial compliance, split into the 1D systemic arteries (A0/(ρ c0²)
  along each segment at its reference pressure, the radii times the point's
  `systemic_arterial_radius_scale`, c0 from the tables' k-law at the scaled radius, as the model
  builds it) and the systemic and coronary beds' C_art (the tables' times the point's
  `bed_arterial_compliance_scale`); a knob the design does not vary is the tables' 1;
- the 1D tree's share of it, next to the point's PP spread, PP's elasticity to α and the SD of
  ln PP from its pp-drivers.md;
- straight-line fits of the spread and of the elasticity on the 1D share over the points, their
  correlation, and the share (and so the total compliance at the points' mean 1D compliance) at
  which the fitted spread would reach 4, the most the paper's counts allow. That share is an
  extrapolation when it lies outside the points' range, and the report says so.

The compliance is the baseline's, at α = 1: the population's draws scale it subject by subject,
the budget says where the knobs put its centre. The segment integral is the anatomy generator's
(`tools/anatomy/generate.py`, `compliance_1d`, which also writes shared/anatomy/data/summary.csv's
C_1d_systemic_arteries), so at scale 1 this reproduces the tables' summary.

The standard library only, so that it runs wherever the project does.
"""

import csv
import importlib.util
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TABLES = ROOT / "shared" / "anatomy" / "data"
ML_PER_MMHG = 1e-6 / 133.322387415  # m³/Pa in one mL/mmHg
MOST_SPREAD = 4.0  # 100 / 25: the paper's two PP bands together (pp-drivers.py)
RADIUS_KNOB = "systemic_arterial_radius_scale"
COMPLIANCE_KNOB = "bed_arterial_compliance_scale"


def fail(message):
    sys.exit(f"compliance-budget: {message}")


def generator():
    """The anatomy generator as a module, for its `compliance_1d`."""
    path = ROOT / "tools" / "anatomy" / "generate.py"
    spec = importlib.util.spec_from_file_location("anatomy_generate", path)
    if spec is None or spec.loader is None:
        fail(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def read_csv(path):
    try:
        with open(path, newline="") as handle:
            return list(csv.DictReader(handle))
    except OSError as error:
        fail(f"cannot read {path}: {error.strerror or error}")


class Budget:
    """The tables' systemic arteries and beds, and their compliance under the two knobs."""

    def __init__(self):
        self.compliance_1d = generator().compliance_1d
        self.arteries = []
        for line, row in enumerate(read_csv(TABLES / "arteries.csv"), start=2):
            try:
                self.arteries.append({"length_m": float(row["length_m"]),
                                      "inlet_radius_m": float(row["inlet_radius_m"]),
                                      "outlet_radius_m": float(row["outlet_radius_m"]),
                                      "wall_law": row["wall_law"]})
            except (KeyError, ValueError) as error:
                fail(f"{TABLES / 'arteries.csv'} line {line}: {error}")
        self.beds_m3_pa = 0.0
        for line, row in enumerate(read_csv(TABLES / "beds.csv"), start=2):
            if row.get("bed_type") == "pulmonary":
                continue
            try:
                self.beds_m3_pa += float(row["C_art_m3_pa"])
            except (KeyError, ValueError) as error:
                fail(f"{TABLES / 'beds.csv'} line {line}: {error}")

    def one_d(self, radius_scale):
        """The 1D systemic arteries' compliance, mL/mmHg."""
        total = 0.0
        for artery in self.arteries:
            scaled = dict(artery, inlet_radius_m=artery["inlet_radius_m"] * radius_scale,
                          outlet_radius_m=artery["outlet_radius_m"] * radius_scale)
            total += self.compliance_1d(scaled, artery["wall_law"])
        return total / ML_PER_MMHG

    def beds(self, compliance_scale):
        return self.beds_m3_pa * compliance_scale / ML_PER_MMHG


PATTERNS = {
    "spread": r"is \*\*([0-9.]+)\*\*",
    "elasticity": r"\| arterial_stiffness \|[^|]*\| ([+-]?[0-9.]+) \|",
    "sd": r"SD of ln PP ([0-9.]+)",
    "above": r"PP above 100 \(either arm\): [0-9]+ \(([0-9.]+) %\)",
    "below": r"PP below 25 \(either arm\): [0-9]+ \(([0-9.]+) %\)",
}


def drivers(path):
    text = path.read_text()
    found = {}
    for name, pattern in PATTERNS.items():
        match = re.search(pattern, text)
        if match is None:
            fail(f"{path} has no {name} (is it a pp-drivers.py report?)")
        found[name] = float(match.group(1))
    return found


def points(design_dir, budget):
    design = Path(design_dir)
    rows = read_csv(design / "design.csv")
    if rows and ("point" not in rows[0] or "evaluation" not in rows[0]):
        fail(f"{design / 'design.csv'} has no point and evaluation columns")
    found = []
    for line, row in enumerate(rows, start=2):
        report = design / row["evaluation"] / "pp-drivers.md"
        if not report.is_file():
            continue
        try:
            radius = float(row.get(RADIUS_KNOB) or 1.0)
            compliance = float(row.get(COMPLIANCE_KNOB) or 1.0)
        except ValueError as error:
            fail(f"{design / 'design.csv'} line {line}: {error}")
        one_d, beds = budget.one_d(radius), budget.beds(compliance)
        found.append(dict(drivers(report), design=design.name, point=row["point"], radius=radius,
                          compliance=compliance, one_d=one_d, beds=beds, share=one_d / (one_d + beds)))
    return found


def fit(xs, ys):
    """Least squares y = a + b x and the correlation."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    if sxx == 0.0 or syy == 0.0:
        return None
    b = sxy / sxx
    return my - b * mx, b, sxy / math.sqrt(sxx * syy)


def main(args):
    if not args or any(a in ("-h", "--help") for a in args):
        print(__doc__.strip())
        return 0 if args else 2
    budget = Budget()
    rows = [p for design in args for p in points(design, budget)]
    if len(rows) < 3:
        fail(f"{len(rows)} point(s) with a pp-drivers.md under {', '.join(args)}: at least 3 are needed for a fit")
    print("# The arterial compliance budget against brachial PP's spread\n")
    print(f"From {', '.join(args)}: {len(rows)} points with a pp-drivers.md. Compliance in mL/mmHg, the"
          " baseline subject's at its reference pressure (1D systemic arteries, and the systemic and"
          f" coronary beds' C_art); at the tables' scale 1 the 1D tree holds {budget.one_d(1.0):.3f} and"
          f" the beds {budget.beds(1.0):.3f}.\n")
    print("| design | point | radius | C_art | 1D | beds | total | 1D share | spread | e_α | SD ln PP | PP > 100 % | PP < 25 % |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for p in rows:
        print(f"| {p['design']} | {p['point']} | {p['radius']:.3f} | {p['compliance']:.2f} | {p['one_d']:.2f} |"
              f" {p['beds']:.2f} | {p['one_d'] + p['beds']:.2f} | {p['share']:.2f} | {p['spread']:.2f} |"
              f" {p['elasticity']:+.2f} | {p['sd']:.3f} | {p['above']:.1f} | {p['below']:.1f} |")
    shares = [p["share"] for p in rows]
    low, high = min(shares), max(shares)
    print()
    for name, label in (("spread", "the spread"), ("elasticity", "e_α"), ("sd", "SD of ln PP")):
        line = fit(shares, [p[name] for p in rows])
        if line is None:
            print(f"- {label}: no fit (no variation over the points)")
            continue
        a, b, r = line
        print(f"- {label} = {a:.2f} {'+' if b >= 0 else '−'} {abs(b):.2f} × share (r = {r:.2f})")
        if name == "spread":
            if b <= 0.0:
                print("  - the fitted spread does not fall with the 1D share: no share brings it to 4 on this line")
                continue
            needed = (MOST_SPREAD - a) / b
            one_d = sum(p["one_d"] for p in rows) / len(rows)
            where = "inside" if low <= needed <= high else "outside, an extrapolation of"
            if needed <= 0.0:
                print(f"  - it reaches {MOST_SPREAD:g} only below a 1D share of 0: never")
            else:
                print(f"  - it reaches {MOST_SPREAD:g} at a 1D share of {needed:.2f} ({where} the points' "
                      f"{low:.2f}–{high:.2f}); with the points' mean 1D compliance ({one_d:.2f}) that is a "
                      f"total of {one_d / needed:.1f} mL/mmHg, the beds holding {one_d / needed - one_d:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
