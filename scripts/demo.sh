#!/usr/bin/env bash
# The README's first command: set up if needed, then run the pipeline on the bundled sample
# capture (samples/hand24) into the workspace ws/demo (or the folder given as $1).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ws=${1:-ws/demo}
build/handrig run-pipeline samples/hand24/images -w "$ws"
build/handrig status -w "$ws"
