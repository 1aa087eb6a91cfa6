#!/usr/bin/env bash
# Regenerates the reference images of the *_gltest suites, deliberately. Run from anywhere;
# review the new PNGs (git diff --stat, an image viewer) before committing them.
set -euo pipefail
cd "$(dirname "$0")/../.."
cmake --preset release >/dev/null
cmake --build --preset release
CANOPY_UPDATE_REFERENCES=1 ctest --preset release -L gl -R 'Reference' --output-on-failure
git status --short tests/gl/references
