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

# The anchors, measured beside the first run of each capture on the same inputs:
#  - the mapper that is not the default (colmap mapper, sfm.mapper=incremental) from the run's matched database,
#    in WS/anchors/mapper (a workspace that stops after sfm);
#  - `colmap poisson_mesher` on the run's segment/hand_points.ply, in WS/anchors/colmap_poisson.ply
#    (the time it takes is in poisson_seconds.txt);
#  - the texture stage with views held out (run_holdout below), in WS/anchors/holdout;
#  - the mesh stage with mesh.method=visibility (run_visibility below), in WS/anchors/visibility.
run_anchors() {
  local ws=$1 capture=$2 anchors=$1/anchors gt=$2/gt
  mkdir -p "$anchors"
  local mapper=$anchors/mapper
  rm -rf "$mapper" && mkdir -p "$mapper"
  cp -a "$ws/images" "$ws/images.json" "$ws/colmap" "$mapper/"
  # Only the records of the stages copied: the others' outputs are not there.
  /usr/bin/python3 -c 'import json, sys
m = json.load(open(sys.argv[1]))
m["stages"] = {k: v for k, v in m["stages"].items() if k in ("ingest", "features", "matching")}
json.dump(m, open(sys.argv[2], "w"), indent=2)' "$ws/manifest.json" "$mapper/manifest.json"
  "$handrig" run-pipeline "$capture/images" -w "$mapper" -c configs/default.yaml --to sfm \
      --set sfm.mapper=incremental >"$anchors/mapper.log" 2>&1 || echo "bench: anchor mapper failed, see $anchors/mapper.log"
  "$handrig" eval -w "$mapper" --gt "$gt" --json "$anchors/mapper_eval.json" >/dev/null 2>&1 || true
  local start end
  start=$(date +%s.%N)
  # Trim 5, not the default 10: on a hand's cloud (densities 2-9) trim 10 leaves no face at all.
  if colmap poisson_mesher --input_path "$ws/segment/hand_points.ply" --PoissonMeshing.trim 5 \
      --output_path "$anchors/colmap_poisson.ply" >"$anchors/poisson.log" 2>&1; then
    end=$(date +%s.%N)
    awk "BEGIN {print $end - $start}" >"$anchors/poisson_seconds.txt"
    "$handrig" eval -w "$ws" --gt "$gt" --mesh "$anchors/colmap_poisson.ply" \
        --json "$anchors/poisson_eval.json" >/dev/null 2>&1 || true
  else
    echo "bench: anchor colmap poisson_mesher failed, see $anchors/poisson.log"
  fi
}

# A hard-linked copy of workspace SRC in DST (stages replace their outputs by rename, so the copy
# never writes into the run's files; manifest, config and logs are real copies), with the manifest
# records of the stages named after SRC DST dropped (their outputs would be stale there).
copy_workspace() {
  local src=$1 dst=$2 entry
  shift 2
  rm -rf "$dst" && mkdir -p "$dst"
  for entry in "$src"/*; do
    case $(basename "$entry") in
      anchors|logs|manifest.json|config.yaml|eval.json|load.txt) ;;
      *) cp -al "$entry" "$dst/" ;;
    esac
  done
  cp -a "$src/logs" "$src/config.yaml" "$dst/"
  /usr/bin/python3 -c 'import json, sys
m = json.load(open(sys.argv[1]))
m["stages"] = {k: v for k, v in m["stages"].items() if k not in sys.argv[3:]}
json.dump(m, open(sys.argv[2], "w"), indent=2)' "$src/manifest.json" "$dst/manifest.json" "$@"
}

# Texture on views it did not see: the texture stage again with every 5th view held out, in a
# copy of the workspace (WS/anchors/holdout), then eval's texture.held_out PSNR.
run_holdout() {
  local ws=$1 capture=$2 copy=$1/anchors/holdout
  copy_workspace "$ws" "$copy"
  if "$handrig" run-stage texture -w "$copy" --set texture.holdout_every=5 \
      >"$ws/anchors/holdout.log" 2>&1; then
    "$handrig" eval -w "$copy" --gt "$capture/gt" --json "$ws/anchors/holdout_eval.json" \
        >/dev/null 2>&1 || true
  else
    echo "bench: anchor texture hold-out failed, see $ws/anchors/holdout.log"
  fi
}

# The other mesher: the mesh stage again with mesh.method=visibility in a copy of the workspace
# (WS/anchors/visibility, without the stages after mesh), then eval.
run_visibility() {
  local ws=$1 capture=$2 copy=$1/anchors/visibility
  copy_workspace "$ws" "$copy" skeleton skin texture export
  if "$handrig" run-stage mesh -w "$copy" --set mesh.method=visibility \
      >"$ws/anchors/visibility.log" 2>&1; then
    "$handrig" eval -w "$copy" --gt "$capture/gt" --json "$ws/anchors/visibility_eval.json" \
        >/dev/null 2>&1 || true
  else
    echo "bench: anchor mesh.method=visibility failed, see $ws/anchors/visibility.log"
  fi
}

# name views pose seed [more synth options]. flat25L is a left hand; dark25 a dark-skinned one
# (synth seed 5), where highlights outshine the skin's texture.
captures=("spread25 25 spread 1" "spread50 50 spread 1" "spread100 100 spread 1" "curl50 50 curl 1"
          "flat25L 25 flat 2 --hand left" "dark25 25 spread 5")
results=()
for c in "${captures[@]}"; do
  read -r name views pose seed more <<<"$c"
  [ -z "$only" ] || [[ ",$only," == *",$name,"* ]] || continue
  capture=$tmp/captures/$name
  if [ ! -f "$capture/gt/images.txt" ]; then
    rm -rf "$capture"
    # shellcheck disable=SC2086  # $more is a list of options
    "$handrig" synth "$capture" --views "$views" --size 1600x1200 --pose "$pose" --seed "$seed" $more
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
    if [ "$r" = 1 ]; then
      run_anchors "$ws" "$capture"
      run_holdout "$ws" "$capture"
      run_visibility "$ws" "$capture"
    fi
    results+=("$name:$views:$pose:$ws")
  done
done

stamp=$(date -u +%Y-%m-%d)
/usr/bin/python3 scripts/bench_table.py "bench/results/$stamp" "$(nproc)" "${results[@]}"
cp "bench/results/$stamp.md" bench/results/latest.md
echo "bench: wrote bench/results/$stamp.json and bench/results/$stamp.md"
