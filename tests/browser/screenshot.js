// A screenshot of a running farm's dashboard, for the README and docs (not a test):
//   node tests/browser/screenshot.js URL OUT.png [settle-seconds]
// Opens URL (a `coordinator serve`'s address, e.g. `cat out/<study>/farm.sqlite.url`) in
// Debian's headless Chromium at a laptop's viewport, waits for the page's first views and then
// `settle-seconds` (default 5) more for its charts, and writes the full page as PNG. Exits 1
// if the page reported a problem (a console error, a failed request).
"use strict";
const { launchBrowser, openRecordedPage } = require("./browser");

async function main() {
  const [url, out, settle = "5"] = process.argv.slice(2);
  if (!url || !out) {
    console.error("usage: node tests/browser/screenshot.js URL OUT.png [settle-seconds]");
    process.exit(2);
  }
  const browser = await launchBrowser();
  try {
    const { page, problems } = await openRecordedPage(browser.context);
    await page.goto(url, { waitUntil: "networkidle" });
    await page.waitForTimeout(1000 * Number(settle));
    await page.screenshot({ path: out, fullPage: true });
    if (problems.length) {
      console.error(`the page reported problems:\n${problems.join("\n")}`);
      process.exitCode = 1;
    }
  } finally {
    await browser.close();
  }
}

main().catch(error => {
  console.error(error);
  process.exit(1);
});
