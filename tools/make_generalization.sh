#!/usr/bin/env bash
# The learn-side experiments of generalization (docs/protocol.md: choices are made on learn only):
# the structural level leave-one-category-out with its training widened in several ways, with the
# errors attributed to the decision behind them; and the 2D grouping's hand-set thresholds on the
# choose half of learn (boxes, cylindric), confirmed on the other (stacked, occluded), at a fixed
# step count (reproducible, unlike a wall-clock budget). Writes docs/generalization.md. Reads no
# test/ scene.
set -euo pipefail
cd "$(dirname "$0")/.."
learn=${GESTALT_DATA:-../shared/data}/mOSD/learn
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target gestalt_cli
G=build/tools/gestalt
O=results-out/generalization
mkdir -p $O
loco=()
for spec in "the committed configuration: learn + synthetic scenes 1-100, 15 % of the objects bowls||base" \
            "learn alone|--synth-train 0|learn" \
            "learn + synthetic scenes 1-30, no bowls|--synth-train 30 --synth-bowl-share 0|synth30" \
            "learn + synthetic scenes 1-100, no bowls|--synth-train 100 --synth-bowl-share 0|synth100" \
            "learn + synthetic scenes 1-300, no bowls|--synth-train 300 --synth-bowl-share 0|synth300" \
            "learn + synthetic scenes 1-100, 10 % bowls|--synth-bowl-share 0.1|bowls10" \
            "learn + synthetic scenes 1-100, 20 % bowls|--synth-bowl-share 0.2|bowls20" \
            "learn + synthetic scenes 1-100, 30 % bowls|--synth-bowl-share 0.3|bowls30" \
            "learn + synthetic scenes 1-100, 50 % bowls|--synth-bowl-share 0.5|bowls50" \
            "learn + synthetic scenes 1-50, 15 % bowls|--synth-train 50|bowls15_50" \
            "learn + synthetic scenes 1-200, 15 % bowls|--synth-train 200|bowls15_200" \
            "learn + synthetic scenes 1-100, 30 % cups, no bowls|--synth-bowl-share 0 --synth-cup-share 0.3|cups30" \
            "the committed configuration, classes weighted by inverse frequency|--balance|balance" \
            "the committed configuration, one pre-segmentation per frame (no angle augmentation)|--augment 1|aug1" \
            "the committed configuration, five pre-segmentations per frame|--augment 5|aug5"; do
  IFS='|' read -r what opts tag <<<"$spec"
  # shellcheck disable=SC2086
  $G train --data "$learn" --out $O/model_$tag $opts --cv-segment --cv-json $O/loco_$tag.json >$O/loco_$tag.txt
  loco+=("$what$([ -n "$opts" ] && echo " ($opts)")=$O/loco_$tag.json")
done
steps=30000
shapes=()
for spec in "defaults||base" "outline contrast 0.3|--depth-contrast 0.3|c03" "outline contrast 0.4|--depth-contrast 0.4|c04" \
            "outline contrast 0.6|--depth-contrast 0.6|c06" "outline contrast 0.7|--depth-contrast 0.7|c07" \
            "connected share 0.6|--connected-share 0.6|cs06" "connected share 0.7|--connected-share 0.7|cs07" "connected share 0.9|--connected-share 0.9|cs09" \
            "contrast weight 0|--contrast-weight 0|cw0" "contrast weight 0.5|--contrast-weight 0.5|cw05" "contrast weight 2|--contrast-weight 2|cw2" \
            "relative cut 0.02|--min-relative-significance 0.02|rc002" "relative cut 0.1|--min-relative-significance 0.1|rc01" \
            "relative cut 0.2|--min-relative-significance 0.2|rc02"; do
  IFS='|' read -r what opts tag <<<"$spec"
  for half in choose confirm; do
    cats=boxes,cylindric; [ $half = confirm ] && cats=stacked,occluded
    # shellcheck disable=SC2086
    $G eval --stage shapes --data "$learn" --categories $cats --steps $steps $opts --json $O/shapes_${half}_$tag.json >/dev/null
  done
  shapes+=("$what$([ -n "$opts" ] && echo " ($opts)")=$O/shapes_choose_$tag.json,$O/shapes_confirm_$tag.json")
done
python3 tools/generalization_report.py docs/generalization.md $steps "${loco[@]}" -- "${shapes[@]}"
