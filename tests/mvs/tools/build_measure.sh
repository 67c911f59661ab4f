#!/bin/bash
# Builds measure_mvs against the libraries of a build tree (default build-mvs), after
# `cmake --build BUILD --target handrig`. Not part of CI.
set -e
B=${1:-/work/main/build-mvs}
S=$(cd "$(dirname "$0")/../../.." && pwd)
L=/usr/lib/x86_64-linux-gnu
c++ -std=c++20 -O2 -w -I"$S/include" -I/usr/include/eigen3 -I/usr/include/opencv4 \
  "$S/tests/mvs/tools/measure_mvs.cpp" -o "$B/${OUT:-measure_mvs}" \
  "$B/libhandrig_mvs.a" "$B/libhandrig_eval.a" "$B/libhandrig_geometry.a" "$B/libhandrig_io.a" \
  "$B/libhandrig_core.a" -lspdlog -lfmt -lyaml-cpp -lopencv_imgcodecs -lopencv_imgproc \
  -lopencv_core -lexiv2 -lheif -lembree3 -lpthread
