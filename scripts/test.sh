#!/usr/bin/env bash
# Runs handrig's tests: installs what is missing (scripts/setup.sh), builds, and runs ctest.
#   scripts/test.sh              every test (unit and end-to-end)
#   scripts/test.sh -L unit      unit tests only (ctest arguments pass through)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir build --output-on-failure --no-tests=error "$@"
