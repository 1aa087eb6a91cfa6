#!/usr/bin/env bash
# Browser end-to-end suite: client-web/ in Debian's headless Chromium (npm playwright-core, never a
# downloaded browser) against the real build/bin/canopy-server (the release build `./canopy test`
# makes first; CANOPY_SERVER=PATH picks another binary). Screenshots: tests/artifacts/e2e/.
# `npm ci` runs only when node_modules is missing or package-lock.json changed.
set -euo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
root=$PWD

fail() { echo "e2e: $*" >&2; exit 1; }
command -v node >/dev/null || fail "node not found (install nodejs)"
command -v npm >/dev/null || fail "npm not found (install npm)"
major=$(node -p 'process.versions.node.split(".")[0]')
[ "$major" -ge 18 ] || fail "Node $major is too old (need 18+)"
chromium=${CANOPY_CHROMIUM:-/usr/bin/chromium}
[ -x "$chromium" ] || fail "$chromium not found (apt-get install chromium)"
server=${CANOPY_SERVER:-$root/build/bin/canopy-server}
[ -x "$server" ] || fail "$server is not built (run ./canopy build release)"
export CANOPY_SERVER=$server CANOPY_CHROMIUM=$chromium

cd tests/e2e
stamp=node_modules/.canopy-lock.sha256
want=$(sha256sum package-lock.json | cut -d' ' -f1)
if [ ! -d node_modules ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  npm ci --no-audit --no-fund --loglevel=error
  echo "$want" > "$stamp"
fi
mkdir -p "$root/tests/artifacts/e2e"
status=0
node --test --test-reporter=spec --test-reporter-destination=stdout ./*.test.mjs || status=$?
echo "e2e: screenshots and server logs in tests/artifacts/e2e/"
exit "$status"
