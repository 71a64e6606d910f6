#!/usr/bin/env python3
"""Runs one study's farm under faults, the way a crash-prone cluster would (issue 30, item 2).

    tools/database/fault-farm.py STUDY OUT [--bin target/release] [--slots N]
        [--worker-kill-every-s 600] [--coordinator-kill-at 0.5] [--coordinator-down-s 10]
        [--max-worker-kills N] [--rng-seed 1] [--serve-args "--lease-ttl-s 60 ..."]

`coordinator serve --db OUT/farm.sqlite --study STUDY` on a fixed local port and one
`worker --url …` with its spool in OUT/spool. Then, until the study is done:
- the worker is killed with SIGKILL about every --worker-kill-every-s seconds (each interval drawn
  uniformly within ±20 %) and restarted at once, with the same spool (at most --max-worker-kills
  times, if given);
- once, when the share --coordinator-kill-at of the study's jobs has succeeded, the coordinator is
  killed with SIGKILL, left down for --coordinator-down-s seconds, and restarted on the same
  database and port (the worker rides it out: it retries for its unreachable budget);
- a worker that exits by itself before the study is done is restarted too, and recorded.

Before each kill the jobs then leased are read from the coordinator (`GET /api/v1/workers`) with
their subjects; at the end each interrupted job's attempts (`GET /api/v1/jobs/{id}`). When the
worker has said the study is done and nothing is queued or leased, the coordinator is stopped
(SIGTERM) and `coordinator check --db OUT/farm.sqlite --finished` must pass.

OUT/faults.json records it all: the settings, every event (seconds since the start, what happened,
the jobs succeeded by then, the jobs and subjects a kill interrupted), the interrupted jobs' attempts, the check's
output and the wall time. A rerun resumes the farm and appends to the record; the coordinator is
killed once over all the runs. Exit 0 when the check passed, 1 otherwise (2: bad arguments).
--serve-args passes options to `coordinator serve` (a test shortens its lease TTL and backoff so
that a killed worker's jobs come back in seconds). The logs are in OUT/logs/. The standard library only, so that it runs wherever the project does.
"""

import argparse
import json
import os
import random
import shlex
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path


def fail(message, code=1):
    print(f"fault-farm: {message}", file=sys.stderr)
    sys.exit(code)


def free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def get_json(url, timeout=10):
    with urllib.request.urlopen(url, timeout=timeout) as response:
        return json.load(response)


class Farm:
    def __init__(self, args):
        self.args = args
        self.out = Path(args.out)
        self.db = self.out / "farm.sqlite"
        self.logs = self.out / "logs"
        self.logs.mkdir(parents=True, exist_ok=True)
        bin_dir = Path(args.bin)
        self.coordinator = bin_dir / "coordinator"
        self.worker_bin = bin_dir / "worker"
        for binary in (self.coordinator, self.worker_bin):
            if not os.access(binary, os.X_OK):
                fail(f"no executable {binary} (build it with `cargo build --release -p coordinator -p worker`, or pass --bin)", 2)
        self.record_path = self.out / "faults.json"
        if self.record_path.exists():
            try:
                self.record = json.loads(self.record_path.read_text())
            except (OSError, ValueError) as error:
                fail(f"{self.record_path} cannot be read back ({error}); move it away to start a new record", 2)
        else:
            self.record = {"study": str(args.study), "port": free_port(), "runs": [], "events": []}
        self.record["runs"].append({
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "worker_kill_every_s": args.worker_kill_every_s,
            "coordinator_kill_at": args.coordinator_kill_at,
            "coordinator_down_s": args.coordinator_down_s,
            "rng_seed": args.rng_seed,
            "slots": args.slots,
            "max_worker_kills": args.max_worker_kills,
            "serve_args": args.serve_args,
        })
        self.port = self.record["port"]
        self.base = f"http://127.0.0.1:{self.port}"
        self.rng = random.Random(args.rng_seed + len(self.record["runs"]))
        self.t0 = time.monotonic()
        self.offset = sum(run.get("wall_s", 0) for run in self.record["runs"][:-1])
        self.serve = None
        self.worker = None
        self.workers_started = 0

    def now(self):
        return round(self.offset + time.monotonic() - self.t0, 1)

    def save(self):
        temporary = self.record_path.with_suffix(".json.tmp")
        with open(temporary, "w") as handle:
            json.dump(self.record, handle, indent=1)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, self.record_path)

    def spawn(self, command, log):
        handle = open(self.logs / log, "a")
        handle.write(f"=== started {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} ===\n")
        handle.flush()
        return subprocess.Popen(command, stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)

    def start_serve(self):
        self.serve = self.spawn([
            str(self.coordinator), "serve", "--db", str(self.db), "--study", str(self.args.study),
            "--listen", f"127.0.0.1:{self.port}", *shlex.split(self.args.serve_args),
        ], "serve.log")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.serve.poll() is not None:
                fail(f"coordinator serve exited with {self.serve.returncode} (see {self.logs / 'serve.log'})")
            try:
                get_json(f"{self.base}/readyz", timeout=2)
                return
            except (OSError, ValueError):
                time.sleep(0.5)
        fail(f"coordinator serve did not become ready on {self.base} within 60 s")

    def start_worker(self):
        self.workers_started += 1
        command = [
            str(self.worker_bin), "--url", self.base, "--token-file", f"{self.db}.token",
            "--spool", str(self.out / "spool"),
        ]
        if self.args.slots:
            command += ["--slots", str(self.args.slots)]
        self.worker = self.spawn(command, "worker.log")

    def status(self):
        try:
            return get_json(f"{self.base}/api/v1/status")
        except (OSError, ValueError):
            return None

    def leased(self):
        """The jobs leased now, each with its subject (what a kill interrupts)."""
        try:
            workers = get_json(f"{self.base}/api/v1/workers")
        except (OSError, ValueError) as error:
            return {"error": str(error)}
        jobs = sorted({job for worker in workers for job in worker.get("leased_jobs", [])})
        subjects = []
        for job in jobs:
            try:
                subjects.append(get_json(f"{self.base}/api/v1/jobs/{job}")["job"]["subject_index"])
            except (OSError, ValueError, KeyError):
                subjects.append(None)
        return {"jobs": jobs, "subjects": subjects}

    def event(self, kind, status, **extra):
        succeeded = (status or {}).get("counts", {}).get("succeeded")
        event = {"t_s": self.now(), "event": kind, "succeeded": succeeded, **extra}
        self.record["events"].append(event)
        self.save()
        print(f"fault-farm: {event}", file=sys.stderr, flush=True)

    def kill(self, process):
        if process is not None and process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()

    def stop(self, process, grace_s=30):
        if process is None or process.poll() is not None:
            return
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            self.kill(process)

    def coordinator_killed(self):
        return any(event["event"] == "coordinator SIGKILL" for event in self.record["events"])

    def next_worker_kill(self):
        period = self.args.worker_kill_every_s
        return time.monotonic() + period * self.rng.uniform(0.8, 1.2)

    def run(self):
        self.start_serve()
        self.start_worker()
        worker_kill = self.next_worker_kill()
        while True:
            time.sleep(2)
            status = self.status()
            counts = (status or {}).get("counts", {})
            total = sum(counts.get(k, 0) for k in ("queued", "leased", "succeeded", "failed", "cancelled"))
            remaining = counts.get("queued", 0) + counts.get("leased", 0)
            exited = self.worker.poll()
            if exited is not None:
                if exited == 0 and status is not None and remaining == 0:
                    break
                self.event("worker exited by itself", status, exit_code=exited)
                self.start_worker()
                continue
            if status is None:
                continue
            if (not self.coordinator_killed() and total
                    and counts.get("succeeded", 0) >= self.args.coordinator_kill_at * total and remaining):
                interrupted = self.leased()
                self.kill(self.serve)
                self.event("coordinator SIGKILL", status, leased=interrupted, down_s=self.args.coordinator_down_s)
                time.sleep(self.args.coordinator_down_s)
                self.start_serve()
                self.event("coordinator restarted", self.status())
                continue
            worker_kills = sum(event["event"] == "worker SIGKILL" for event in self.record["events"])
            if self.args.max_worker_kills is not None and worker_kills >= self.args.max_worker_kills:
                continue
            if time.monotonic() >= worker_kill and remaining:
                interrupted = self.leased()
                self.kill(self.worker)
                self.event("worker SIGKILL", status, leased=interrupted)
                self.start_worker()
                worker_kill = self.next_worker_kill()
        self.finish(self.status())

    def finish(self, status):
        attempts = {}
        for event in self.record["events"]:
            for job in (event.get("leased") or {}).get("jobs", []):
                attempts.setdefault(str(job), None)
        for job in attempts:
            try:
                view = get_json(f"{self.base}/api/v1/jobs/{job}")
                attempts[job] = {
                    "subject": view["job"]["subject_index"],
                    "state": view["job"]["state"],
                    "attempts": [{k: a.get(k) for k in ("attempt", "worker_id", "outcome")} for a in view["attempts"]],
                }
            except (OSError, ValueError, KeyError) as error:
                attempts[job] = {"error": str(error)}
        self.record["interrupted_jobs"] = attempts
        self.record["final_counts"] = (status or {}).get("counts")
        self.stop(self.serve)
        check = subprocess.run(
            [str(self.coordinator), "check", "--db", str(self.db), "--finished"], capture_output=True, text=True
        )
        self.record["check"] = {"exit_code": check.returncode, "output": (check.stdout + check.stderr).strip()}
        self.record["runs"][-1]["wall_s"] = round(time.monotonic() - self.t0, 1)
        self.record["wall_s"] = round(self.offset + time.monotonic() - self.t0, 1)
        self.record["worker_starts"] = self.record.get("worker_starts", 0) + self.workers_started
        self.save()
        if check.returncode != 0:
            fail(f"coordinator check --finished failed:\n{self.record['check']['output']}")
        kills = sum("SIGKILL" in event["event"] for event in self.record["events"])
        print(f"fault-farm: done; {kills} kills, check passed", file=sys.stderr)

    def close(self):
        self.stop(self.worker, grace_s=15)
        self.stop(self.serve)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study")
    parser.add_argument("out")
    parser.add_argument("--bin", default="target/release")
    parser.add_argument("--slots", type=int, default=0, help="the worker's slots (default: its own choice)")
    parser.add_argument("--worker-kill-every-s", type=float, default=600.0)
    parser.add_argument("--max-worker-kills", type=int, default=None)
    parser.add_argument("--coordinator-kill-at", type=float, default=0.5)
    parser.add_argument("--coordinator-down-s", type=float, default=10.0)
    parser.add_argument("--rng-seed", type=int, default=1)
    parser.add_argument("--serve-args", default="", help="more options of `coordinator serve` (its lease TTL, backoff…)")
    args = parser.parse_args()
    if not Path(args.study).is_file():
        fail(f"no study file {args.study}", 2)
    if args.worker_kill_every_s <= 0 or not 0 < args.coordinator_kill_at < 1 or args.coordinator_down_s < 0:
        fail("--worker-kill-every-s must be > 0, --coordinator-kill-at within (0, 1), --coordinator-down-s >= 0", 2)
    farm = Farm(args)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        farm.run()
    finally:
        farm.close()


if __name__ == "__main__":
    main()
