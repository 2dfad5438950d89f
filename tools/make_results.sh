#!/usr/bin/env bash
# Runs every dataset evaluation on ../shared/data/mOSD and regenerates docs/results.md and the
# pre-segmentation sweep. Needs the data; the LCCP row needs a build with PCL (libpcl-dev).
set -euo pipefail
cd "$(dirname "$0")/.."
data=${GESTALT_DATA:-../shared/data}/mOSD
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target gestalt_cli
G=build/tools/gestalt
mkdir -p results-out
$G eval --stage presegment --data "$data/learn" --json results-out/presegment_learn.json
$G eval --stage presegment --data "$data/test" --json results-out/presegment_test.json
$G eval --stage surfaces --data "$data/learn" --json results-out/surfaces_learn.json
$G eval --stage objects --data "$data/test" --model models/structural --json results-out/objects_test.json
if cmake --build build -j2 --target lccp_eval >/dev/null 2>&1; then
  build/benchmarks/lccp_eval "$data/test" results-out/lccp_test.json
fi
python3 tools/sweep_presegment.py $G "$data/learn" docs/presegmentation_sweep_learn.md
python3 tools/results_report.py results-out docs/results.md
