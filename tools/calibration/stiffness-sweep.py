#!/usr/bin/env python3
"""One subject's pressures and ejection as α, every systemic artery's wave speed factor, varies
(issue 29; docs/model.md, "History matching").

    tools/calibration/stiffness-sweep.py SUBJECT --out DIR [--alpha 0.6,1,1.25]
        [--set heart.chambers.left_ventricle.source_resistance_s_m3=200 ...] [--aortic-diameter 0.87]
        [--worker target/release/worker] [--discretization fast-train] [--beats N] > report.md

SUBJECT is a subject file (format pulsefarm-subject/1: an evaluation's baseline-subject.json, or
what `worker subject baseline` prints) or the word `baseline`. Each `--set PATH=VALUE` replaces one
number of the file first (a dotted path of keys that must exist; a value that is not a number is
refused), and `--aortic-diameter F` multiplies the radius factor of every aortic segment by F
(the population's `aortic_diameter_common`: the aorta alone wider or narrower than the network's
radius scale puts it). Then, for each α, every segment the population's α acts on (the aorta, the other
systemic arteries and the coronary arteries: shared/anatomy/data/arteries.csv and
coronary_arteries.csv; `population::sampler`) gets its stiffness factor, the factor on k1 and k3,
multiplied by α², so that its wave speed scales by α as in the paper's k_{1,3} = k̄_{1,3} α². The
subject runs with `worker simulate` into DIR/alpha-<α>/ and the report tabulates its last beat:
aortic and left brachial pressures and PP, the mean fall to the left radial sensor, SV, the peak
aortic flow, aPWV and the ejection's shape (time to peak, LVET, the flow's RMS difference from
MS2015's), and between consecutive α the elasticities d ln x / d ln α of the aortic and
brachial PP, SV and the peak flow. A population's brachial PP follows α with the elasticity that
tools/calibration/pp-drivers.py fits; this shows where in one subject it comes from, and what a
change of the model does to it.

A run that fails is a row saying why; the script exits 1 when fewer than two α ran.
The standard library only, so that it runs wherever the project does.
"""

import argparse
import csv
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TABLES = ROOT / "shared" / "anatomy" / "data"
SEGMENT_DEFAULT = {"length": 1.0, "radius": 1.0, "stiffness": 1.0, "k2": 1.0}


def fail(message):
    sys.exit(f"stiffness-sweep: {message}")


def alpha_segments():
    """The segments α scales (the aorta, the systemic and the coronary arteries), and the aorta's."""
    names, aorta = [], []
    for table in ("arteries.csv", "coronary_arteries.csv"):
        try:
            with open(TABLES / table, newline="") as handle:
                for row in csv.DictReader(handle):
                    names.append(row["name"])
                    if row["kind"] == "aorta":
                        aorta.append(row["name"])
        except (OSError, KeyError) as error:
            fail(f"cannot read the segment names of {TABLES / table}: {error}")
    return names, aorta


def scale_aorta(subject, factor, aorta):
    segments = subject.setdefault("segments", {})
    for name in aorta:
        factors = dict(SEGMENT_DEFAULT, **segments.get(name, {}))
        factors["radius"] *= factor
        segments[name] = factors


def load_subject(spec, worker):
    if spec == "baseline":
        run = subprocess.run([worker, "subject", "baseline"], capture_output=True, text=True)
        if run.returncode != 0:
            fail(f"`{worker} subject baseline` failed: {run.stderr.strip() or run.returncode}")
        text, where = run.stdout, "the baseline"
    else:
        try:
            text, where = Path(spec).read_text(), spec
        except OSError as error:
            fail(f"cannot read {spec}: {error.strerror or error}")
    try:
        subject = json.loads(text)
    except json.JSONDecodeError as error:
        fail(f"{where} is not JSON: {error}")
    if not isinstance(subject, dict) or subject.get("format") != "pulsefarm-subject/1":
        fail(f"{where} is not a subject file (format pulsefarm-subject/1)")
    return subject


def set_number(subject, assignment):
    path, sep, value = assignment.partition("=")
    if not sep or not path:
        fail(f"--set {assignment!r}: write PATH=VALUE, e.g. heart.valves.aortic.max_area_m2=5e-4")
    try:
        number = float(value)
    except ValueError:
        fail(f"--set {assignment!r}: {value!r} is not a number")
    if not math.isfinite(number):
        fail(f"--set {assignment!r}: {value!r} is not finite")
    node, keys = subject, path.split(".")
    for i, key in enumerate(keys):
        if not isinstance(node, dict) or key not in node:
            fail(f"--set {assignment!r}: the subject has no {'.'.join(keys[:i + 1])}")
        if i + 1 < len(keys):
            node = node[key]
    if isinstance(node[keys[-1]], (dict, list)) or isinstance(node[keys[-1]], bool):
        fail(f"--set {assignment!r}: {path} is not a number in the subject")
    node[keys[-1]] = number


def with_alpha(subject, alpha, names):
    scaled = json.loads(json.dumps(subject))
    segments = scaled.setdefault("segments", {})
    for name in names:
        factors = dict(SEGMENT_DEFAULT, **segments.get(name, {}))
        factors["stiffness"] *= alpha * alpha
        segments[name] = factors
    return scaled


def simulate(worker, subject_file, out, discretization, beats):
    command = [worker, "simulate", "--subject", str(subject_file), "--discretization", discretization,
               "--out", str(out)]
    if beats is not None:
        command += ["--beats", str(beats)]
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        lines = (run.stderr.strip() or f"exit {run.returncode}").splitlines()
        return None, lines[-1]
    try:
        return json.loads((out / "summary.json").read_text()), None
    except (OSError, json.JSONDecodeError) as error:
        return None, f"no readable summary.json in {out}: {error}"


def row_of(summary):
    s = summary
    return {
        "aortic_sbp": s["aortic_sbp_mmhg"], "aortic_dbp": s["aortic_dbp_mmhg"],
        "aortic_pp": s["aortic_sbp_mmhg"] - s["aortic_dbp_mmhg"],
        "brachial_pp": s["brachial_left_sbp_mmhg"] - s["brachial_left_dbp_mmhg"],
        "radial_minus_aortic_sbp": s["radial_left_sbp_mmhg"] - s["aortic_sbp_mmhg"],
        "radial_fall": s["aortic_mbp_mmhg"] - s["radial_left_mbp_mmhg"],
        "sv": s["sv_ml"], "peak_flow": s["peak_aortic_flow_ml_s"], "apwv": s["apwv_m_s"],
        "time_to_peak": s["time_to_peak_flow_ms"], "lvet": s["lvet_ms"],
        "flow_rms": 100.0 * s["aortic_flow_rms_rel"],
    }


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("subject")
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--alpha", default="0.6,1,1.25")
    parser.add_argument("--set", action="append", default=[], dest="assignments")
    parser.add_argument("--aortic-diameter", type=float)
    parser.add_argument("--worker", default=str(ROOT / "target" / "release" / "worker"))
    parser.add_argument("--discretization", default="fast-train")
    parser.add_argument("--beats", type=int)
    args = parser.parse_args(argv)
    try:
        alphas = [float(a) for a in args.alpha.split(",")]
    except ValueError:
        fail(f"--alpha {args.alpha!r}: a comma-separated list of numbers, e.g. 0.6,1,1.25")
    if len(alphas) < 2 or any(not math.isfinite(a) or a <= 0 for a in alphas) or alphas != sorted(set(alphas)):
        fail(f"--alpha {args.alpha!r}: two or more positive numbers, increasing")
    if not Path(args.worker).is_file():
        fail(f"no worker binary at {args.worker} (build it, or name it with --worker)")
    subject = load_subject(args.subject, args.worker)
    for assignment in args.assignments:
        set_number(subject, assignment)
    names, aorta = alpha_segments()
    if args.aortic_diameter is not None:
        if not math.isfinite(args.aortic_diameter) or args.aortic_diameter <= 0:
            fail(f"--aortic-diameter {args.aortic_diameter}: a positive factor")
        scale_aorta(subject, args.aortic_diameter, aorta)
        args.assignments.append(f"aorta's radius × {args.aortic_diameter:g}")
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for alpha in alphas:
        run_dir = args.out / f"alpha-{alpha:g}"
        subject_file = args.out / f"alpha-{alpha:g}.json"
        subject_file.write_text(json.dumps(with_alpha(subject, alpha, names)))
        summary, error = simulate(args.worker, subject_file, run_dir, args.discretization, args.beats)
        results.append((alpha, row_of(summary) if summary else None, error))

    print(f"# One subject as α varies: {args.subject}\n")
    print("`tools/calibration/stiffness-sweep.py " + " ".join(argv) + "`\n")
    changes = ", ".join(f"`{a}`" for a in args.assignments) or "none"
    beats = f" --beats {args.beats}" if args.beats else ""
    print(f"`worker simulate --discretization {args.discretization}{beats}`; changes to the subject: {changes}. α multiplies"
          f" the wave speed of {len(names)} segments (stiffness × α²). Pressures in mmHg, SV in mL, flow in mL/s.\n")
    print("The ejection's shape: the time to peak flow after the valve opens and the ejection time (MS2015: 80 and"
          " 282 ms), and the RMS difference of the aortic-root flow from MS2015's, in % of its peak, after aligning"
          " the valve's opening (the baseline's target: at most 15 %; docs/model.md).\n")
    print("| α | aortic SBP/DBP | aortic PP | brachial PP | radial − aortic SBP | radial fall | SV | peak flow | aPWV m/s"
          " | time to peak ms | LVET ms | flow vs MS2015 % |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for alpha, row, error in results:
        if row is None:
            print(f"| {alpha:g} | failed: {error} | | | | | | | | | | |")
            continue
        print(f"| {alpha:g} | {row['aortic_sbp']:.1f}/{row['aortic_dbp']:.1f} | {row['aortic_pp']:.1f} |"
              f" {row['brachial_pp']:.1f} | {row['radial_minus_aortic_sbp']:+.1f} | {row['radial_fall']:.1f} |"
              f" {row['sv']:.1f} | {row['peak_flow']:.0f} | {row['apwv']:.2f} | {row['time_to_peak']:.0f} |"
              f" {row['lvet']:.0f} | {row['flow_rms']:.1f} |")
    ran = [(a, r) for a, r, _ in results if r is not None]
    if len(ran) >= 2:
        print("\n| α from → to | e(aortic PP) | e(brachial PP) | e(SV) | e(peak flow) |")
        print("|---|---|---|---|---|")
        for (a0, r0), (a1, r1) in zip(ran, ran[1:]):
            step = math.log(a1 / a0)
            e = {k: math.log(r1[k] / r0[k]) / step for k in ("aortic_pp", "brachial_pp", "sv", "peak_flow")}
            print(f"| {a0:g} → {a1:g} | {e['aortic_pp']:+.2f} | {e['brachial_pp']:+.2f} | {e['sv']:+.2f} |"
                  f" {e['peak_flow']:+.2f} |")
    return 0 if len(ran) >= 2 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
