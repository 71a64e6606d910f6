#!/usr/bin/env python3
"""Re-simulates some of a published chunk's subjects, each alone on a clean farm, and compares
their exported rows with the chunk's (issue 30, item 2: results deterministic under faults).

    tools/database/replay-subjects.py CHUNK_DIR --out DIR [--subjects 20] [--bin target/release]
        [--rng-seed 1] > report.md

CHUNK_DIR is a chunk of a published database (data/DATABASE/CHUNK: subjects.csv.gz, study.toml,
run.json). The subjects replayed are first those a fault interrupted (the jobs leased when a
process was killed, from run.json's "faults" record of tools/database/fault-farm.py), then others
of the chunk's simulated subjects drawn at random (--rng-seed), up to --subjects. Each one gets a
study of its own: the chunk's stored study with the subject's index as `first_index` and one
subject in its split, run with `coordinator run STUDY --no-analysis --out DIR/subject-<i>` (a
fresh database, one local worker) and exported with `coordinator export --gzip --no-waveforms`.

Its row must equal the chunk's row cell for cell, as text, in every column but `wall_time_s` (the
run's measured cost, which no two runs share). The report is a markdown table on standard output,
and DIR/replay.json holds the same per subject (interrupted or drawn, identical, the columns that
differ with both values). Exit 0 when every row is identical, 1 when one differs or a run fails,
2 on bad arguments. The standard library only, so that it runs wherever the project does.
"""

import argparse
import csv
import gzip
import json
import random
import re
import subprocess
import sys
from pathlib import Path

MEASURED = {"wall_time_s"}


def fail(message, code=2):
    print(f"replay-subjects: {message}", file=sys.stderr)
    sys.exit(code)


def read_rows(path):
    try:
        with gzip.open(path, "rt", newline="") as handle:
            reader = csv.DictReader(handle)
            rows = {row["subject"]: row for row in reader}
            return reader.fieldnames, rows
    except (OSError, KeyError, csv.Error) as error:
        fail(f"{path} is not an export's subjects file: {error}")


def interrupted_subjects(run_json):
    """The subjects of the jobs leased at each kill, in the order of the kills."""
    try:
        record = json.loads(run_json.read_text()).get("faults") or {}
    except (OSError, ValueError) as error:
        fail(f"{run_json} cannot be read: {error}")
    subjects = []
    for event in record.get("events", []):
        for subject in (event.get("leased") or {}).get("subjects", []):
            if subject is not None and str(subject) not in subjects:
                subjects.append(str(subject))
    return subjects


def single_subject_study(text, subject, split):
    """The chunk's stored study narrowed to one subject of its split, under its own name."""
    def put(text, key, value):
        line = f"{key} = {value}"
        pattern = re.compile(rf"^{key}\s*=.*$", re.MULTILINE)
        if pattern.search(text):
            return pattern.sub(line, text, count=1)
        # A top-level key goes before the first table.
        head, _, tail = text.partition("\n[")
        return f"{head.rstrip()}\n{line}\n" + (f"\n[{tail}" if tail else "")

    name = re.search(r'^name\s*=\s*"([^"]*)"', text, re.MULTILINE)
    if not name:
        fail("the chunk's study.toml has no name")
    text = put(text, "name", f'"{name.group(1)}-replay-{subject}"')
    text = put(text, "first_index", subject)
    text = put(text, "train_subjects", 1 if split == "train" else 0)
    text = put(text, "test_subjects", 1 if split == "test" else 0)
    return text


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("chunk")
    parser.add_argument("--out", required=True)
    parser.add_argument("--subjects", type=int, default=20)
    parser.add_argument("--bin", default="target/release")
    parser.add_argument("--rng-seed", type=int, default=1)
    args = parser.parse_args()
    chunk, out = Path(args.chunk), Path(args.out)
    coordinator = Path(args.bin) / "coordinator"
    for needed in ("subjects.csv.gz", "study.toml", "run.json"):
        if not (chunk / needed).is_file():
            fail(f"{chunk} is not a published chunk: no {needed}")
    if not coordinator.is_file():
        fail(f"no coordinator binary at {coordinator} (pass --bin)")
    if args.subjects < 1:
        fail("--subjects must be at least 1")
    columns, rows = read_rows(chunk / "subjects.csv.gz")
    study_text = (chunk / "study.toml").read_text()
    simulated = [s for s, row in rows.items() if row.get("code_version")]
    chosen = [s for s in interrupted_subjects(chunk / "run.json") if s in rows][: args.subjects]
    interrupted = set(chosen)
    rest = sorted((s for s in simulated if s not in interrupted), key=int)
    chosen += random.Random(args.rng_seed).sample(rest, min(len(rest), args.subjects - len(chosen)))
    out.mkdir(parents=True, exist_ok=True)
    report, failures = [], 0
    for subject in chosen:
        row = rows[subject]
        run_dir = out / f"subject-{subject}"
        study = run_dir / "study.toml"
        run_dir.mkdir(parents=True, exist_ok=True)
        study.write_text(single_subject_study(study_text, subject, row["split"]))
        entry = {"subject": int(subject), "split": row["split"], "interrupted": subject in interrupted}
        steps = [
            [str(coordinator), "run", str(study), "--no-analysis", "--out", str(run_dir / "farm"), "--local-workers", "1"],
            [str(coordinator), "export", "--db", str(run_dir / "farm" / "farm.sqlite"), "--out", str(run_dir / "export"),
             "--gzip", "--no-waveforms"],
        ]
        for step in steps:
            done = subprocess.run(step, capture_output=True, text=True)
            if done.returncode != 0:
                entry["error"] = f"`{' '.join(step[1:3])}` exited with {done.returncode}: {done.stderr.strip()[-2000:]}"
                break
        if "error" not in entry:
            replay_columns, replay_rows = read_rows(run_dir / "export" / "subjects.csv.gz")
            replay = replay_rows.get(subject)
            if replay_columns != columns:
                entry["error"] = "the replay's export has other columns than the chunk's"
            elif replay is None:
                entry["error"] = f"the replay's export has no row for subject {subject}"
            else:
                entry["differs"] = {
                    c: {"chunk": row[c], "replay": replay[c]}
                    for c in columns if c not in MEASURED and row[c] != replay[c]
                }
        entry["identical"] = "error" not in entry and not entry["differs"]
        failures += not entry["identical"]
        report.append(entry)
        print(f"replay-subjects: subject {subject}: {'identical' if entry['identical'] else 'DIFFERS'}", file=sys.stderr)
    compared = len(columns) - len(MEASURED & set(columns))
    (out / "replay.json").write_text(json.dumps({
        "chunk": str(chunk), "columns_compared": compared, "not_compared": sorted(MEASURED),
        "subjects": report, "identical": len(report) - failures, "different_or_failed": failures,
    }, indent=1) + "\n")
    print(f"# Replay of {chunk}: {len(report) - failures} of {len(report)} rows identical\n")
    print(f"Each subject alone on a clean farm; {compared} columns compared as text, all but "
          f"{', '.join(f'`{c}`' for c in sorted(MEASURED))} (the run's measured cost).\n")
    print("| subject | split | why chosen | result |")
    print("|---|---|---|---|")
    for entry in report:
        result = "identical" if entry["identical"] else entry.get("error") or "differs in " + ", ".join(entry["differs"])
        why = "interrupted by a kill" if entry["interrupted"] else "drawn at random"
        print(f"| {entry['subject']} | {entry['split']} | {why} | {result} |")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
