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
$G eval --stage surfaces --data "$data/test" --json results-out/surfaces_test.json
# The reported configuration, with its HTML report checked in headless Chromium (writes
# results-out/report_test/, and objects_test.json there and here).
bash tools/make_test_report.sh
cp results-out/report_test/objects_test.json results-out/objects_test.json
# The two reported configurations of the segmenter: structural + assembly (above, the default)
# and the structural level alone (SVM_st), the same committed model with --no-assembly.
$G eval --stage objects --data "$data/test" --model models/structural --no-assembly --json results-out/objects_test_st.json
# test/ is run for the reported configuration only (the default partition with the committed
# model); the alternatives are compared on learn, leave-one-category-out, below.
# Retrains the committed model (must reproduce models/structural) and reports leave-one-category-out
# segmentation on learn, the basis of the partition choice. gestalt train's defaults are the committed
# C 8 and gamma 0.3 (docs/tuning.md says why not the grid's pair-error optimum).
$G train --data "$data/learn" --out results-out/model --cv-segment --cv-json results-out/loco_learn.json
# The partition choice: the same leave-one-category-out runs with other partitions, of the
# structural level alone (--no-assembly: these choices were made before the assembly level, whose
# own choices are in docs/assembly.md, tools/make_assembly.sh).
$G train --data "$data/learn" --out results-out/model_x --cv-segment --no-assembly --partitioner fh --cv-json results-out/loco_learn_fh.json
for prior in 0.7 0.8 0.9; do
  $G train --data "$data/learn" --out results-out/model_x --cv-segment --no-assembly --prior $prior \
    --cv-json results-out/loco_learn_prior$prior.json
done
for px in 0 300 3000; do
  $G train --data "$data/learn" --out results-out/model_x --cv-segment --no-assembly --min-pixels $px \
    --cv-json results-out/loco_learn_minpx$px.json
done
for e in 0.5 1; do
  $G train --data "$data/learn" --out results-out/model_x --cv-segment --no-assembly --border-exponent $e \
    --cv-json results-out/loco_learn_bexp$e.json
done
# Depth-step edges left out, or with a fixed P instead of each fold's estimate.
for p in 0 0.1 0.5; do
  $G train --data "$data/learn" --out results-out/model_x --cv-segment --no-assembly --depth-step-p $p \
    --cv-json results-out/loco_learn_step$p.json
done
# The same with copy-paste composites in the training data (reported, not committed).
$G train --data "$data/learn" --out results-out/model_paste2 --paste 2 --cv-segment --no-assembly --cv-json results-out/loco_learn_paste2.json
cmp results-out/model/structural.model models/structural/structural.model && cmp results-out/model/assembly.model models/structural/assembly.model &&
  cmp results-out/model/manifest.txt models/structural/manifest.txt &&
  echo "models/structural reproduced"
if cmake --build build -j2 --target lccp_eval >/dev/null 2>&1; then
  build/benchmarks/lccp_eval "$data/test" results-out/lccp_test.json
fi
python3 tools/sweep_presegment.py $G "$data/learn" docs/presegmentation_sweep_learn.md
python3 tools/results_report.py results-out docs/results.md
