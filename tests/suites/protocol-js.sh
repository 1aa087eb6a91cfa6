#!/usr/bin/env bash
# Node side of the protocol: protocol/canopy-protocol.mjs against the shared vectors
# (protocol/vectors/) plus builder/decoder tests. Needs Node 18+; no npm packages.
set -euo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
command -v node >/dev/null || { echo "protocol-js: node not found (install nodejs)" >&2; exit 1; }
major=$(node -p 'process.versions.node.split(".")[0]')
if [ "$major" -lt 18 ]; then
  echo "protocol-js: Node $major is too old (need 18+)" >&2
  exit 1
fi
exec node --test protocol/tests/
