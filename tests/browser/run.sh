#!/usr/bin/env bash
# The dashboard's headless-browser tests (Debian's Chromium driven by playwright-core):
#   fixtures.test.js  the page against fixture views: populated, empty, coordinator down
#   live.test.js      the page against a real `coordinator serve`: a noop study, then a small one
# Needs /usr/bin/chromium (apt-get install -y chromium) and node ≥ 20 with npm (playwright-core
# 1.66 requires 20; Debian 12’s own nodejs is 18, this machine image has 20).
# COORDINATOR_BIN names the coordinator binary; without it, it is built with the test-release
# profile (a no-op after `cargo test --workspace --profile test-release`).
# Screenshots go to $OUT_DIR (default: a temporary directory, printed).
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"

chromium="${CHROMIUM_BIN:-/usr/bin/chromium}"
if [[ ! -x "$chromium" ]]; then
    echo "tests/browser/run.sh: no Chromium at $chromium; install it with: apt-get install -y chromium" >&2
    exit 2
fi
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
    echo "tests/browser/run.sh: node ≥ 20 and npm are needed" >&2
    exit 2
fi

cd "$here"
# Install the pinned playwright-core unless node_modules already holds that version.
pinned="$(node -p 'require("./package.json").devDependencies["playwright-core"]')"
installed="$(node -p 'require("./node_modules/playwright-core/package.json").version' 2>/dev/null || true)"
if [[ "$installed" != "$pinned" ]]; then
    npm ci --no-audit --no-fund --loglevel=error
fi

if [[ -z "${COORDINATOR_BIN:-}" ]]; then
    (cd "$root" && cargo build --quiet -p coordinator --profile test-release)
    COORDINATOR_BIN="${CARGO_TARGET_DIR:-$root/target}/test-release/coordinator"
fi
if [[ ! -x "$COORDINATOR_BIN" ]]; then
    echo "tests/browser/run.sh: no coordinator binary at $COORDINATOR_BIN" >&2
    exit 2
fi
export COORDINATOR_BIN CHROMIUM_BIN="$chromium"
export OUT_DIR="${OUT_DIR:-$(mktemp -d -t pulsefarm-browser-XXXXXX)}"
echo "tests/browser: coordinator $COORDINATOR_BIN, screenshots in $OUT_DIR"

exec node --test --test-concurrency=1 fixtures.test.js live.test.js
