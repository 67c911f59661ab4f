#!/usr/bin/env bash
# Installs everything handrig needs on Debian 12 and builds it. Idempotent: quick when all is there.
#   scripts/setup.sh            packages + models + build
#   scripts/setup.sh --no-build packages + models only
set -euo pipefail
cd "$(dirname "$0")/.."

DEB_PACKAGES=(
  build-essential cmake pkg-config ccache git
  colmap
  libcgal-dev libceres-dev libeigen3-dev libopencv-dev libopencv-contrib-dev
  libopenmesh-dev libtinygltf-dev nlohmann-json3-dev libembree-dev libnanoflann-dev
  libmeshoptimizer-dev libexiv2-dev libheif-dev libcli11-dev libspdlog-dev libyaml-cpp-dev
  libsqlite3-dev libgtest-dev libgmock-dev libbenchmark-dev libboost-graph-dev libtbb-dev
  blender python3 python3-numpy sqlite3
)
MEDIAPIPE_HANDS_VERSION=0.4.1675469240
GLTF_VALIDATOR_VERSION=2.0.0-dev.3.10

missing_packages() {
  dpkg-query -W -f='${Package} ${Status}\n' "${DEB_PACKAGES[@]}" 2>/dev/null |
    awk '$4 != "installed" {print $1}'
  # dpkg-query prints nothing for packages it has never heard of.
  for p in "${DEB_PACKAGES[@]}"; do dpkg-query -W "$p" >/dev/null 2>&1 || echo "$p"; done
}

install_packages() {
  local missing
  missing=$(missing_packages | sort -u | tr '\n' ' ')
  if [ -z "${missing// /}" ]; then echo "setup: Debian packages present"; return; fi
  echo "setup: installing Debian packages: $missing"
  local sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing
}

install_node() {
  # The machine may ship its own Node.js (which conflicts with Debian's npm); use Debian's only if none.
  command -v npm >/dev/null && return
  local sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends nodejs npm
}

install_models() {
  # MediaPipe hand models and the Khronos glTF validator come from npm into models/ (git-ignored).
  local want="models/node_modules/@mediapipe/hands/hand_landmark_full.tflite"
  if [ -f "$want" ] && [ -f models/node_modules/gltf-validator/package.json ]; then
    echo "setup: npm models present"; return
  fi
  echo "setup: fetching @mediapipe/hands@$MEDIAPIPE_HANDS_VERSION and gltf-validator from npm"
  mkdir -p models
  (cd models && [ -f package.json ] || echo '{"name":"handrig-models","private":true}' > package.json)
  (cd models && npm install --no-audit --no-fund --loglevel=error \
      "@mediapipe/hands@$MEDIAPIPE_HANDS_VERSION" "gltf-validator@$GLTF_VALIDATOR_VERSION")
}

build() {
  local type=${HANDRIG_BUILD_TYPE:-Release}
  if [ ! -f build/CMakeCache.txt ]; then
    cmake -S . -B build -DCMAKE_BUILD_TYPE="$type"
  fi
  cmake --build build -j"$(nproc)"
}

install_packages
install_node
install_models
[ "${1:-}" = "--no-build" ] || build
