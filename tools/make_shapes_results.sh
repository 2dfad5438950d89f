#!/usr/bin/env bash
# Runs the 2D shape-detection evaluation (gestalt eval --stage shapes) on mOSD and on synthetic
# scenes and regenerates docs/shapes.md and docs/shapes_budget.svg. Needs ../shared/data.
# docs/protocol.md: test/ (even half) is run for the reported configuration only, five times with
# grouping seeds 1-5 (the budgets are wall-clock; the report gives median and range); the
# comparison rows run on learn (choose half: boxes, cylindric; confirm half: stacked, occluded) and
# on the development synthetic scenes (seeds 1-30); the reported synthetic scenes are 1001-1030.
# Run it alone on the machine: the budgets are wall-clock.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${GESTALT_DATA:-../shared/data}/mOSD
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target gestalt_cli
G=build/tools/gestalt
O=results-out
mkdir -p $O
B=50,100,150,200,300,500,1000
cats=boxes,stacked,cylindric
seeds="1 2 3 4 5"
runs() { local out=$1; shift; local files=""; for s in $seeds; do
  $G eval --stage shapes --budget-ms $B --seed "$s" --json "$O/${out}_seed$s.json" "$@" >/dev/null
  files="$files${files:+,}$O/${out}_seed$s.json"; done; echo "$files"; }
test3=$(runs shapes_test --data "$data/test" --categories $cats)
testall=$(runs shapes_test_all --data "$data/test")
synth=$(runs shapes_synth --synth 30 --synth-first 1001)
learn_choose=$(runs shapes_learn_choose --data "$data/learn" --categories boxes,cylindric)
learn_confirm=$(runs shapes_learn_confirm --data "$data/learn" --categories stacked,occluded)
one() { local out=$1; shift; $G eval --stage shapes --budget-ms $B --json "$O/$out.json" "$@" >/dev/null; echo "$O/$out.json"; }
L="--data $data/learn --categories $cats"
S="--synth 30 --synth-first 1"
rows=()
rows+=("mOSD learn, boxes+stacked+cylindric (where parameters are chosen; one run, seed 1)=$(one shapes_learn $L)")
for spec in "without the upright-rim test|--no-upright|noup" "without the support region|--no-support-region|noreg" \
            "without the depth check|--no-depth-check|nodc" "lifted onto the table plane alone|--no-depth-support|nods" \
            "cuboids not checked for one connected surface inside|--connected-share 0|nocs" "colour edges alone|--no-depth-lines|nodl" \
            "ranking not weighed by depth contrast|--contrast-weight 0|nocw" "rim cylinders without heights from depth|--no-rim-depth|nord" \
            "cuboids lifted with the height of their outline|--no-depth-height|nodh" \
            "cuboids placed by their outline alone, not the depth of their faces|--no-depth-placement|nodp" \
            "the previous selection: outline contrast 0.2, relative cut 0.3|--depth-contrast 0.2 --min-relative-significance 0.3|prevsel"; do
  IFS='|' read -r what opts tag <<<"$spec"
  # shellcheck disable=SC2086
  rows+=("same, $what ($opts)=$(one shapes_learn_$tag $L $opts)")
done
rows+=("same, attention on the object=$(one shapes_learn_roi $L --roi-from-gt)")
rows+=("synthetic development scenes 1-30 (classes known exactly)=$(one shapes_synthdev $S)")
for spec in "without the depth check|--no-depth-check|nodc" "cuboids not checked for one connected surface inside|--connected-share 0|nocs" \
            "colour edges alone|--no-depth-lines|nodl" "ranking not weighed by depth contrast|--contrast-weight 0|nocw" \
            "rim cylinders without heights from depth|--no-rim-depth|nord" "cuboids lifted with the height of their outline|--no-depth-height|nodh" \
            "cuboids placed by their outline alone, not the depth of their faces|--no-depth-placement|nodp" \
            "the previous selection: outline contrast 0.2, relative cut 0.3|--depth-contrast 0.2 --min-relative-significance 0.3|prevsel"; do
  IFS='|' read -r what opts tag <<<"$spec"
  # shellcheck disable=SC2086
  rows+=("same, $what ($opts)=$(one shapes_synthdev_$tag $S $opts)")
done
python3 tools/shapes_report.py docs/shapes.md docs/shapes_budget.svg \
  "mOSD test-even, boxes+stacked+cylindric (the headline)=$test3" \
  "mOSD test-even, all categories=$testall" \
  "synthetic reporting scenes 1001-1030 (classes and boxes known exactly)=$synth" \
  "mOSD learn, choose half (boxes, cylindric)=$learn_choose" \
  "mOSD learn, confirm half (stacked, occluded)=$learn_confirm" \
  "${rows[@]}"
