#!/usr/bin/env bash
# Installs dependencies, builds gestalt and runs the main job: segment an RGB-D frame into object
# hypotheses with the committed model. Without an argument the embedded synthetic scene is used;
# otherwise the .pcd file given.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${GESTALT_SKIP_DEPS:-0}" = 1 ] || bash tools/deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target gestalt_cli
out=${GESTALT_DEMO_OUT:-demo-out}
mkdir -p "$out"
if [ $# -ge 1 ]; then
  build/tools/gestalt info "$1"
  build/tools/gestalt segment "$1" --out "$out"
else
  build/tools/gestalt synth --seed 1 --out "$out"
  build/tools/gestalt segment "$out/synth_1.pcd" --out "$out"
fi
echo "demo: label PNG, overlay PNG and objects JSON in $out/"
