// Shared plumbing of the dashboard's browser tests: Debian's Chromium through playwright-core,
// with a fresh profile and background networking off (the closed network here refuses the
// connections Chromium would otherwise make), and a record of everything that went wrong on the
// page: console errors, uncaught exceptions, failed requests and HTTP error responses.
"use strict";
const fs = require("fs");
const os = require("os");
const path = require("path");
const { chromium } = require("playwright-core");

const CHROMIUM = process.env.CHROMIUM_BIN || "/usr/bin/chromium";
const CHROMIUM_ARGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync",
];

async function launchBrowser() {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "pulsefarm-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM, args: CHROMIUM_ARGS, headless: true,
    viewport: { width: 1366, height: 900 }, // a laptop
  });
  return {
    context,
    async close() {
      await context.close();
      fs.rmSync(profile, { recursive: true, force: true });
    },
  };
}

// Opens a page and records its problems in `problems` (console errors, page errors, failed
// requests, 4xx/5xx responses). `expectedOutage()` marks the failures of a deliberate outage.
async function openRecordedPage(context) {
  const page = await context.newPage();
  const problems = [];
  const outageFailures = [];
  let inOutage = false;
  page.on("console", message => {
    if (message.type() !== "error") return;
    // Chromium logs each refused request as a console error; during a deliberate outage
    // those are the behaviour under test, not a fault of the page.
    if (inOutage && /Failed to load resource|ERR_CONNECTION_REFUSED|ERR_EMPTY_RESPONSE/.test(message.text())) {
      outageFailures.push("console: " + message.text());
      return;
    }
    problems.push("console error: " + message.text());
  });
  page.on("pageerror", error => problems.push("uncaught exception: " + error.message));
  page.on("dialog", dialog => {
    problems.push("unexpected dialog: " + dialog.message());
    dialog.dismiss().catch(() => {});
  });
  page.on("requestfailed", request => {
    const line = "request failed: " + request.url() + " (" + (request.failure() || {}).errorText + ")";
    (inOutage ? outageFailures : problems).push(line);
  });
  page.on("response", response => {
    if (response.status() >= 400) problems.push("HTTP " + response.status() + " for " + response.url());
  });
  return {
    page,
    problems,
    outageFailures,
    setOutage(flag) { inOutage = flag; },
  };
}

async function textOf(page, selector) {
  return (await page.locator(selector).first().textContent() || "").trim();
}

// Waits until `selector`'s text equals `expected`, and says what it saw if it never did.
async function waitForText(page, selector, expected, timeoutMs = 10000) {
  const deadline = Date.now() + timeoutMs;
  let seen = null;
  while (Date.now() < deadline) {
    seen = await page.locator(selector).first().textContent().catch(() => null);
    if (seen !== null && seen.trim() === expected) return;
    await page.waitForTimeout(100);
  }
  throw new Error(selector + ": expected text " + JSON.stringify(expected) + ", saw " + JSON.stringify(seen));
}

async function saveScreenshot(page, name) {
  const dir = process.env.OUT_DIR || path.join(os.tmpdir(), "pulsefarm-browser");
  fs.mkdirSync(dir, { recursive: true });
  const file = path.join(dir, name + ".png");
  await page.screenshot({ path: file, fullPage: true });
  return file;
}

function formatInteger(n) {
  return Math.round(n).toLocaleString("en-US");
}

module.exports = { launchBrowser, openRecordedPage, textOf, waitForText, saveScreenshot, formatInteger };
