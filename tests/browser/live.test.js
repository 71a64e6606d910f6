// The dashboard against a real `coordinator serve`, driven over raw HTTP with the study's token:
// 1. `--test-jobs N` (noop jobs, no physics): the page shows the numbers of /api/v1/status,
//    follows them as this script leases, completes and fails jobs, escapes the failure texts,
//    shows "finished" at the end and "disconnected" once the coordinator has stopped;
// 2. a small real study (`--study`), whose jobs this script completes with made-up but
//    well-formed simulate results: the page draws the coordinator's Fig. 5 histograms, the
//    acceptance breakdown and the example waveforms.
// No console error or failed request may occur while the coordinator is up.
"use strict";
const assert = require("node:assert/strict");
const { spawn } = require("node:child_process");
const fs = require("fs");
const net = require("net");
const os = require("os");
const path = require("path");
const { test, before, after } = require("node:test");
const { launchBrowser, openRecordedPage, textOf, waitForText, saveScreenshot, formatInteger } = require("./browser");

const JOBS = 6;
const POLL_MS = 300;
const WORKER_ID = "browser-" + process.pid + "-0badc0de";
const HOSTILE_ERROR = "noop told to fail <img src=x onerror=\"window.__xss=1\">";
const HOSTILE_LOG = "<script>window.__xss = 1;</script>\nline 2 & </pre>";

let browser;
let coordinator; // { process, base, token, log }, the one the current test drives

async function freePort() {
  const server = net.createServer();
  await new Promise(resolve => server.listen(0, "127.0.0.1", resolve));
  const { port } = server.address();
  await new Promise(resolve => server.close(resolve));
  return port;
}

async function until(what, check, timeoutMs = 20000) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    try {
      const value = await check();
      if (value) return value;
    } catch (_) { /* not yet */ }
    if (Date.now() > deadline) {
      throw new Error("timed out waiting for " + what + "\ncoordinator log:\n" + (coordinator ? coordinator.log : ""));
    }
    await new Promise(resolve => setTimeout(resolve, 100));
  }
}

async function api(method, route, body) {
  const response = await fetch(coordinator.base + route, {
    method,
    headers: { "Content-Type": "application/json", Authorization: "Bearer " + coordinator.token },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await response.text();
  if (!response.ok) throw new Error(method + " " + route + " answered " + response.status + ": " + text);
  return JSON.parse(text);
}

async function lease() {
  return api("POST", "/api/v1/lease", { worker_id: WORKER_ID, host: os.hostname(), version: "0.1.0", slots: 1 });
}

function noopResult(spec) {
  return {
    kind: "noop",
    provenance: { code_version: "0.1.0 (browser test)", host: os.hostname(), worker_id: WORKER_ID, wall_time_s: 0.01,
                  discretization: "noop", time_step_s: 0, beats: 0, elements: 0 },
    payload: "x".repeat(Number(spec.payload_bytes) || 0),
  };
}

async function complete(leased) {
  const outcome = await api("POST", "/api/v1/jobs/" + leased.job_id + "/complete",
                            { lease_token: leased.lease_token, result: noopResult(leased.spec) });
  assert.equal(outcome.outcome, "recorded");
}

// Waits until the page shows every count of the coordinator's current status.
async function assertPageMatchesStatus(page) {
  const status = await (await fetch(coordinator.base + "/api/v1/status")).json();
  for (const state of ["queued", "leased", "succeeded", "failed", "cancelled"]) {
    await waitForText(page, "#count-" + state, formatInteger(status.counts[state]));
  }
  const total = Object.values(status.counts).reduce((a, b) => a + b, 0);
  const finished = status.counts.succeeded + status.counts.failed + status.counts.cancelled;
  await waitForText(page, "#done-fraction", formatInteger(finished) + " / " + formatInteger(total));
  return status;
}

// Starts `coordinator serve` on a fresh database and a free port with the extra arguments.
async function startCoordinator(extraArgs) {
  const binary = process.env.COORDINATOR_BIN;
  assert.ok(binary, "COORDINATOR_BIN must name the coordinator binary (tests/browser/run.sh sets it)");
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "pulsefarm-browser-live-"));
  const db = path.join(dir, "farm.sqlite");
  const port = await freePort();
  const child = spawn(binary, ["serve", "--db", db, "--listen", "127.0.0.1:" + port].concat(extraArgs(dir)),
                      { stdio: ["ignore", "pipe", "pipe"] });
  coordinator = { process: child, base: "http://127.0.0.1:" + port, token: null, log: "" };
  child.stdout.on("data", chunk => { coordinator.log += chunk; });
  child.stderr.on("data", chunk => { coordinator.log += chunk; });
  await until("the coordinator's /healthz", async () => (await fetch(coordinator.base + "/healthz")).ok);
  coordinator.token = fs.readFileSync(db + ".token", "utf8").trim();
  return coordinator;
}

async function stopCoordinator() {
  const child = coordinator.process;
  if (child.exitCode === null && child.signalCode === null) child.kill("SIGTERM");
  await until("the coordinator to exit", () => child.exitCode !== null || child.signalCode !== null);
}

before(async () => { browser = await launchBrowser(); });

after(async () => {
  if (browser) await browser.close();
  if (coordinator && coordinator.process.exitCode === null) coordinator.process.kill("SIGKILL");
});

test("live numbers from a real coordinator, updated as jobs finish", async () => {
  const { base } = await startCoordinator(() => ["--test-jobs", String(JOBS)]);
  const recorded = await openRecordedPage(browser.context);
  const { page, problems } = recorded;
  await page.goto(base + "/?poll_ms=" + POLL_MS);
  const initial = await assertPageMatchesStatus(page);
  assert.equal(initial.counts.queued, JOBS);
  assert.equal(await textOf(page, "#workers .empty"), "No workers have connected yet.");

  // Three leases: two completed, one failed for good with hostile text.
  const leases = [await lease(), await lease(), await lease()];
  for (const leased of leases) assert.equal(leased.status, "leased", JSON.stringify(leased));
  await assertPageMatchesStatus(page);
  await waitForText(page, `[data-worker-id="${WORKER_ID}"] td:nth-child(4)`, "active");
  await complete(leases[0]);
  await complete(leases[1]);
  const failed = await api("POST", "/api/v1/jobs/" + leases[2].job_id + "/fail",
                           { lease_token: leases[2].lease_token, permanent: true, error: HOSTILE_ERROR,
                             log_tail: HOSTILE_LOG });
  assert.equal(failed.outcome, "failed");
  const middle = await assertPageMatchesStatus(page);
  assert.equal(middle.counts.succeeded, 2);
  assert.equal(middle.counts.failed, 1);
  await waitForText(page, ".failure-error", HOSTILE_ERROR);
  await page.locator("details.failure-group summary").first().click();
  assert.equal(await page.locator("pre.log").first().textContent(), HOSTILE_LOG);
  assert.equal(await page.locator("#failures img, #failures script").count(), 0);
  assert.equal(await page.evaluate(() => window.__xss), undefined);
  console.log("screenshot: " + await saveScreenshot(page, "dashboard-live-middle"));

  // The rest, until the coordinator says the study is done.
  for (;;) {
    const next = await lease();
    if (next.status === "done") break;
    assert.equal(next.status, "leased", JSON.stringify(next));
    await complete(next);
  }
  const final = await assertPageMatchesStatus(page);
  assert.equal(final.counts.succeeded, JOBS - 1);
  await waitForText(page, "#eta", "finished");
  await waitForText(page, "#done-percent", "100.0 %");
  assert.equal(await page.locator(".render-error:not(:empty)").count(), 0);
  console.log("screenshot: " + await saveScreenshot(page, "dashboard-live-final"));
  assert.deepEqual(problems, [], "problems on the page:\n" + problems.join("\n"));

  // The coordinator stops: the page says so and keeps the last numbers.
  recorded.setOutage(true);
  await stopCoordinator();
  assert.equal(coordinator.process.exitCode, 0, "SIGTERM should stop the coordinator cleanly:\n" + coordinator.log);
  await page.waitForFunction(() => document.getElementById("connection").dataset.state === "disconnected",
                             null, { timeout: 10000 });
  assert.equal(await textOf(page, "#count-succeeded"), formatInteger(JOBS - 1));
  assert.deepEqual(problems, [], "problems on the page:\n" + problems.join("\n"));
  await page.close();
});

// ---- a real study with made-up results -------------------------------------------------------

const SENSOR_SITES = ["LCA", "RCA", "LRad", "RRad", "RFem", "LFem"];
const PA_PER_MMHG = 133.322387415;

// A well-formed simulate result for the lease: the numbers are invented for drawing (they vary
// with the subject index so the histograms have spread), never physics.
function simulateResult(leased, accepted) {
  const k = leased.spec.subject_index;
  const timing = base => ({ ptt_ff_ms: base, ptt_p_ms: base + 60, ptt_d_ms: base + 20, dat_ms: base + 250,
                            pat_ff_ms: base + 90, pat_p_ms: base + 150, pat_d_ms: base + 110, pat_dat_ms: base + 340 });
  const samples = 800, dbp = 70 + 3 * k, pp = 40 + 4 * k;
  const beat = delay => Array.from({ length: samples }, (_, i) => {
    const t = i / 1000 - delay;
    return (dbp + pp * (t > 0 ? Math.exp(-(((t - 0.12) / 0.07) ** 2)) : 0)) * PA_PER_MMHG;
  });
  const site = (name, delay) => ({ name, pressure_pa: beat(delay), flow_m3_s: new Array(samples).fill(1e-6),
                                   area_m2: new Array(samples).fill(5e-5) });
  return {
    kind: "simulate",
    provenance: { code_version: "0.1.0 (browser test)", host: os.hostname(), worker_id: WORKER_ID, wall_time_s: 0.01,
                  discretization: leased.spec.discretization, time_step_s: 1e-5, beats: leased.spec.beats,
                  elements: 1 },
    summary: { aortic_mbp_mmhg: dbp + pp / 3 },
    timings: Object.fromEntries(SENSOR_SITES.map((name, i) => [name, timing(20 + 10 * i + k)])),
    differences: Object.fromEntries(["LCA-Fem", "LCA-RCA", "LRad-RRad"].map(name =>
      [name, { ff_ms: 30 + k, p_ms: 31 + k, d_ms: 32 + k, dat_ms: { missing: "no_dicrotic_notch" } }])),
    targets: { apwv_m_s: 6 + 0.5 * k, dbp_mmhg: dbp, sbp_mmhg: dbp + pp, sv_ml: 60 + 5 * k },
    acceptance: accepted
      ? { accepted: true, reasons: [], reflection_coefficient: 0.1 }
      : { accepted: false, reasons: [{ criterion: "brachial_pp_outside_25_100", detail: "left brachial PP 104.0 mmHg outside 25–100" }],
          reflection_coefficient: 0.1 },
    path_length_cm: Object.fromEntries(SENSOR_SITES.map((name, i) => [name, 17 + 15 * i])),
    hr_bpm: 60 + 5 * k,
    waveforms: { sample_interval_s: 0.001, samples,
                 sites: [site("aortic_root", 0), site("left_carotid", 0.02), site("left_radial", 0.06),
                         site("left_femoral", 0.08)] },
  };
}

test("a real study: the coordinator's histograms, acceptance and example waveforms drawn", async () => {
  const { base } = await startCoordinator(dir => {
    const study = path.join(dir, "study.toml");
    fs.writeFileSync(study, 'name = "browser"\nseed = 5\ntrain_subjects = 4\ntest_subjects = 1\nbeats = 2\n' +
                            'train_discretization = "paper-train"\ntest_discretization = "paper-test"\n');
    return ["--study", study];
  });
  const { page, problems } = await openRecordedPage(browser.context);
  await page.goto(base + "/?poll_ms=" + POLL_MS);
  await assertPageMatchesStatus(page);
  await waitForText(page, "#histograms .empty", "No accepted results yet.");

  // Every job done; the last one rejected by a criterion.
  for (let n = 0; ; n++) {
    const leased = await lease();
    if (leased.status === "done") break;
    assert.equal(leased.status, "leased", JSON.stringify(leased));
    assert.equal(leased.spec.kind, "simulate");
    const outcome = await api("POST", "/api/v1/jobs/" + leased.job_id + "/complete",
                              { lease_token: leased.lease_token, result: simulateResult(leased, n < 4) });
    assert.equal(outcome.outcome, "recorded");
  }
  const status = await assertPageMatchesStatus(page);
  assert.equal(status.counts.succeeded, 5);
  assert.equal(status.acceptance.accepted, 4);

  // The acceptance breakdown and the histograms are the coordinator's.
  await waitForText(page, "#accepted-count", "4");
  assert.deepEqual(await page.locator("#acceptance tbody td:first-child").allTextContents(),
                   Object.keys(status.acceptance.rejected_by_criterion));
  const histograms = await (await fetch(base + "/api/v1/histograms")).json();
  await page.locator("#histograms figure svg").nth(7).waitFor();
  for (const [key, histogram] of Object.entries(histograms.variables)) {
    const bars = page.locator(`#histograms figure[data-histogram="${key}"] rect.bin`);
    assert.equal(await bars.count(), histogram.counts.length, key);
    const label = await page.getAttribute(`#histograms figure[data-histogram="${key}"] svg`, "aria-label");
    assert.match(label, new RegExp(", " + histogram.counts.reduce((a, b) => a + b, 0) + " subjects$"), key);
  }
  assert.equal(Object.keys(histograms.variables).length, 8);

  // The three latest results' pressures, four sites each.
  const examples = await (await fetch(base + "/api/v1/examples?n=3")).json();
  await page.locator("#examples figure").nth(examples.examples.length - 1).waitFor();
  assert.equal(examples.examples.length, 3);
  assert.equal(await page.locator("#examples polyline.trace").count(), 12);
  assert.equal(await page.locator(".render-error:not(:empty)").count(), 0);
  console.log("screenshot: " + await saveScreenshot(page, "dashboard-live-study"));
  assert.deepEqual(problems, [], "problems on the page:\n" + problems.join("\n"));
  await page.close();
  await stopCoordinator();
});
