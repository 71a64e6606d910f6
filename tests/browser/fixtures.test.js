// The dashboard against fixture views (no coordinator needed): a populated study, a database just
// created, and a coordinator that goes down and comes back.
"use strict";
const assert = require("node:assert/strict");
const fs = require("fs");
const path = require("path");
const { test, before, after } = require("node:test");
const { FixtureServer } = require("./fixture-server");
const { launchBrowser, openRecordedPage, textOf, waitForText, saveScreenshot, formatInteger } = require("./browser");

const POLL_MS = 300;
let browser;

function fixture(set, view) {
  return JSON.parse(fs.readFileSync(path.join(__dirname, "fixtures", set, view + ".json"), "utf8"));
}

before(async () => { browser = await launchBrowser(); });
after(async () => { if (browser) await browser.close(); });

test("a populated study: numbers, workers, failures as text, histograms and waveforms", async () => {
  const server = new FixtureServer("populated");
  const base = await server.start();
  const { page, problems } = await openRecordedPage(browser.context);
  try {
    await page.goto(base + "/?poll_ms=" + POLL_MS);
    const status = fixture("populated", "status");
    await waitForText(page, "#count-succeeded", formatInteger(status.counts.succeeded));
    for (const state of ["queued", "leased", "failed", "cancelled"]) {
      assert.equal(await textOf(page, "#count-" + state), formatInteger(status.counts[state]), state);
    }
    const total = Object.values(status.counts).reduce((a, b) => a + b, 0);
    const finished = status.counts.succeeded + status.counts.failed + status.counts.cancelled;
    assert.equal(await textOf(page, "#done-fraction"), finished + " / " + total);
    assert.equal(await page.getAttribute("#progress-bar", "aria-valuenow"), String(finished));
    assert.equal(await textOf(page, "#eta"), "4 min 0 s");
    assert.equal(await textOf(page, "#rate"), "241 jobs/h");
    assert.match(await textOf(page, "#connection"), /^live/);

    // Workers: one row each, quarantined ones marked.
    const workers = fixture("populated", "workers");
    assert.equal(await page.locator("#workers tbody tr").count(), workers.length);
    assert.equal(await textOf(page, '[data-worker-id="node03-13-00ff00ff"] .state-quarantined'), "quarantined");
    // Running jobs with the beat their heartbeats said (job 33's said none).
    assert.equal(await textOf(page, '[data-worker-id="node01-4242-0a1b2c3d"] td:last-child'),
                 "31 (beat 7), 32 (beat 2), 33");

    // Failures: hostile strings arrive as text, and nothing of them ran.
    const failures = fixture("populated", "failures");
    await page.locator("details.failure-group summary").nth(1).click();
    const errors = await page.locator(".failure-error").allTextContents();
    assert.deepEqual(errors.slice().sort(), failures.map(f => f.error).sort());
    assert.equal(await page.locator("pre.log").nth(1).textContent(), failures[1].log_tail);
    assert.equal(await page.locator("#failures img, #failures script, #failures b").count(), 0);
    assert.equal(await page.evaluate(() => window.__xss), undefined);
    // An open group stays open across refreshes.
    await page.waitForTimeout(3 * POLL_MS);
    assert.equal(await page.locator("details.failure-group[open]").count(), 1);

    // Acceptance by criterion, eight histograms with unit labels, three examples.
    await page.locator("#histograms figure").nth(7).waitFor();
    await page.locator("#examples figure").nth(2).waitFor();
    assert.equal(await textOf(page, "#accepted-count"), "24");
    assert.equal(await page.locator("#acceptance tbody tr").count(), 2);
    assert.equal(await page.locator("#histograms figure svg").count(), 8);
    const labels = await page.locator("#histograms text.axis-label").allTextContents();
    for (const label of ["HR (1/min)", "SV (mL)", "CO (L/min)", "aPWV (m/s)", "MBP (mmHg)", "PP (mmHg)",
                         "DBP (mmHg)", "SBP (mmHg)"]) {
      assert.ok(labels.includes(label), "missing axis label " + label);
    }
    assert.equal(await page.locator("#examples figure").count(), 3);
    assert.equal(await page.locator("#examples polyline.trace").count(), 12);
    assert.ok((await page.locator("#examples text.axis-label").allTextContents()).includes("pressure (mmHg)"));
    assert.equal(await page.locator(".render-error:not(:empty)").count(), 0);
    console.log("screenshot: " + await saveScreenshot(page, "dashboard-fixture-populated"));
    await page.emulateMedia({ colorScheme: "dark" });
    console.log("screenshot: " + await saveScreenshot(page, "dashboard-fixture-populated-dark"));
    assert.deepEqual(problems, []);
  } finally {
    await page.close();
    await server.stop();
  }
});

test("a database just created: empty states, no errors", async () => {
  const server = new FixtureServer("empty");
  const base = await server.start();
  const { page, problems } = await openRecordedPage(browser.context);
  try {
    await page.goto(base + "/?poll_ms=" + POLL_MS);
    await waitForText(page, "#count-queued", "10");
    assert.equal(await textOf(page, "#done-fraction"), "0 / 10");
    assert.equal(await textOf(page, "#eta"), "no active worker");
    assert.equal(await textOf(page, "#rate"), "—");
    assert.equal(await textOf(page, "#workers .empty"), "No workers have connected yet.");
    assert.equal(await textOf(page, "#failures .empty"), "No failures.");
    assert.equal(await textOf(page, "#acceptance .empty"), "No results yet.");
    assert.equal(await textOf(page, "#histograms .empty"), "No accepted results yet.");
    assert.equal(await textOf(page, "#examples .empty"), "No results yet.");
    assert.equal(await page.locator(".render-error:not(:empty)").count(), 0);
    console.log("screenshot: " + await saveScreenshot(page, "dashboard-fixture-empty"));
    assert.deepEqual(problems, []);
  } finally {
    await page.close();
    await server.stop();
  }
});

test("a coordinator that goes down: 'disconnected', the last numbers kept, then live again", async () => {
  const server = new FixtureServer("populated");
  const base = await server.start();
  const recorded = await openRecordedPage(browser.context);
  const { page, problems } = recorded;
  try {
    await page.goto(base + "/?poll_ms=" + POLL_MS);
    await waitForText(page, "#count-succeeded", "30");
    await page.locator("#histograms figure").nth(7).waitFor();
    recorded.setOutage(true);
    await server.stop();
    await page.waitForFunction(() => document.getElementById("connection").dataset.state === "disconnected",
                               null, { timeout: 10000 });
    assert.match(await textOf(page, "#connection"), /^disconnected · retrying/);
    assert.equal(await textOf(page, "#count-succeeded"), "30");
    assert.equal(await page.locator("#histograms figure").count(), 8);
    console.log("screenshot: " + await saveScreenshot(page, "dashboard-fixture-disconnected"));
    const pollsBefore = Number(await page.getAttribute("body", "data-polls"));
    assert.ok(recorded.outageFailures.length > 0, "the page never retried while the server was down");
    await server.start();
    await page.waitForFunction(() => document.getElementById("connection").dataset.state === "live",
                               null, { timeout: 10000 });
    // The outage ends once the page is live again, not when the server listens: a poll refused
    // just before it listened can be reported by the browser a moment later (CI saw it).
    recorded.setOutage(false);
    const pollsLive = Number(await page.getAttribute("body", "data-polls"));
    assert.ok(pollsLive > pollsBefore);
    // Live means live: the next polls succeed, and nothing fails from here on.
    await page.waitForFunction(n => Number(document.body.dataset.polls) >= n + 2, pollsLive,
                               { timeout: 10000 });
    assert.equal(await page.evaluate(() => document.getElementById("connection").dataset.state), "live");
    assert.deepEqual(problems, []);
  } finally {
    await page.close();
    await server.stop();
  }
});

test("one view failing: 'partly updated', the other views still drawn, its section kept", async () => {
  const server = new FixtureServer("populated");
  const base = await server.start();
  const { page, problems } = await openRecordedPage(browser.context);
  try {
    await page.goto(base + "/?poll_ms=" + POLL_MS);
    await waitForText(page, "#count-succeeded", "30");
    server.failingView = "workers";
    await page.waitForFunction(() => document.getElementById("connection").dataset.state === "degraded",
                               null, { timeout: 10000 });
    assert.match(await textOf(page, "#connection"), /^partly updated · 1 view\(s\) failed/);
    assert.equal(await page.getAttribute("#connection", "title"), "api/v1/workers answered HTTP 500");
    assert.equal(await page.locator("#workers tbody tr").count(), 3);
    // Every problem recorded is the deliberate 500 (its response and Chromium's console line).
    assert.ok(problems.length > 0);
    for (const problem of problems) assert.match(problem, /500/);
    server.failingView = null;
    await page.waitForFunction(() => document.getElementById("connection").dataset.state === "live",
                               null, { timeout: 10000 });
  } finally {
    await page.close();
    await server.stop();
  }
});

test("behind a reverse proxy under a path prefix: the views are found relative to the page", async () => {
  const server = new FixtureServer("populated", "/farm");
  const base = await server.start();
  const { page, problems } = await openRecordedPage(browser.context);
  try {
    await page.goto(base + "/farm/?poll_ms=" + POLL_MS);
    await waitForText(page, "#count-succeeded", "30");
    await page.locator("#examples figure").nth(2).waitFor();
    assert.match(await textOf(page, "#connection"), /^live/);
    assert.deepEqual(problems, []);
  } finally {
    await page.close();
    await server.stop();
  }
});
