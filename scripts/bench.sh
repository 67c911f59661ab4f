#!/usr/bin/env bash
# The benchmark table: renders the standard synthetic captures, runs the pipeline as far as it is
# implemented, evaluates against ground truth, and writes bench/results/<date>.{json,md} plus
# bench/results/latest.md. Stage times are medians over --runs runs (default: 3 for captures of
# up to 25 views, 1 above; the 100-view run alone takes tens of minutes on 2 cores).
#   scripts/bench.sh                      all standard captures
#   scripts/bench.sh --only spread25,curl50   some captures
#   scripts/bench.sh --runs 3             force the number of runs
set -euo pipefail
cd "$(dirname "$0")/.."
only=""
runs=""
while [ $# -gt 0 ]; do
  case $1 in
    --only) only=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    *) echo "usage: scripts/bench.sh [--only NAME] [--runs N]" >&2; exit 2 ;;
  esac
done
[ -x build/handrig ] || scripts/setup.sh
handrig=$PWD/build/handrig
tmp=$PWD/bench/tmp
mkdir -p "$tmp" bench/results

# name views pose
captures=("spread25 25 spread" "spread50 50 spread" "spread100 100 spread" "curl50 50 curl")
results=()
for c in "${captures[@]}"; do
  read -r name views pose <<<"$c"
  [ -z "$only" ] || [[ ",$only," == *",$name,"* ]] || continue
  capture=$tmp/captures/$name
  if [ ! -f "$capture/gt/images.txt" ]; then
    rm -rf "$capture"
    "$handrig" synth "$capture" --views "$views" --size 1600x1200 --pose "$pose" --seed 1
  fi
  n=${runs:-$([ "$views" -le 25 ] && echo 3 || echo 1)}
  for r in $(seq 1 "$n"); do
    ws=$tmp/ws/$name-run$r
    rm -rf "$ws"
    echo "bench: $name run $r/$n"
    load_before=$(cut -d' ' -f1 /proc/loadavg)
    "$handrig" run-pipeline "$capture/images" -w "$ws" -c configs/default.yaml >"$tmp/$name-run$r.log" 2>&1 || {
      echo "bench: $name run $r failed (exit $?), see $tmp/$name-run$r.log"; }
    # The 1-minute load average before and after: other work on the machine skews the times.
    echo "$load_before $(cut -d' ' -f1 /proc/loadavg)" >"$ws/load.txt"
    "$handrig" eval -w "$ws" --gt "$capture/gt" --json "$ws/eval.json" >/dev/null 2>&1 || true
    results+=("$name:$views:$pose:$ws")
  done
done

stamp=$(date -u +%Y-%m-%d)
/usr/bin/python3 scripts/bench_table.py "bench/results/$stamp" "$(nproc)" "${results[@]}"
cp "bench/results/$stamp.md" bench/results/latest.md
echo "bench: wrote bench/results/$stamp.json and bench/results/$stamp.md"
