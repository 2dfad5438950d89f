#!/usr/bin/env bash
# Installs dependencies, builds gestalt and runs the main job on the embedded synthetic scene, or
# on a file given as the first argument.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${GESTALT_SKIP_DEPS:-0}" = 1 ] || bash tools/deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DGESTALT_BUILD_TESTS=OFF -DGESTALT_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build -j2 --target gestalt_cli
out=${GESTALT_DEMO_OUT:-demo-out}
mkdir -p "$out"
if [ $# -ge 1 ]; then
  input=$1
else
  build/tools/gestalt synth --seed 1 --out "$out"
  input=$out/synth_1.pcd
fi
build/tools/gestalt info "$input"
echo "demo: outputs in $out/"
