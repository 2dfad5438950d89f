#!/usr/bin/env bash
# The learn-side experiments of the assembly level (docs/protocol.md: choices are made on learn
# only): leave-one-category-out on mOSD learn of the segmenter without and with the level, the
# level's training data and parameters varied; the relation table of its training pairs; the
# stereo mug of pcl-samples with and without the level. Writes docs/assembly.md. Reads no test/ scene.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${GESTALT_DATA:-../shared/data}
learn=$data/mOSD/learn
# GESTALT_CLI: a gestalt binary already built from these sources (skips the build).
if [ -z "${GESTALT_CLI:-}" ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build -j2 --target gestalt_cli
fi
G=${GESTALT_CLI:-build/tools/gestalt}
O=results-out/assembly
mkdir -p $O
rows=()
run() {  # label, options, tag
  # shellcheck disable=SC2086
  $G train --data "$learn" --out $O/model_$3 $2 --cv-segment --cv-json $O/loco_$3.json --assembly-json $O/pairs_$3.json >$O/loco_$3.txt
}
specs=("structural level only (SVM_st)|--no-assembly|st"
       "structural + assembly, the committed configuration||base"
       "no occlusion composites|--assembly-occlusions 0|occ0"
       "4 occlusion composites per frame|--assembly-occlusions 4|occ4"
       "neutral P 0.3|--assembly-neutral-p 0.3|np03"
       "neutral P 0.5|--assembly-neutral-p 0.5|np05"
       "pairs between two groups summed|--assembly-join sum|jsum"
       "the most confident pair between two groups|--assembly-join max|jmax"
       "assembly with 300 synthetic pole scenes of its own|--assembly-synth 300|synth300"
       "surfaces of 1000 px and more|--assembly-min-pixels 1000|mp1000"
       "contours within 0.05 m|--assembly-max-distance 0.05|md005"
       "contours within 0.2 m|--assembly-max-distance 0.2|md02")
# Two at a time (2 cores).
for ((i = 0; i < ${#specs[@]}; i += 2)); do
  for s in "${specs[@]:i:2}"; do
    IFS='|' read -r what opts tag <<<"$s"
    run "$what" "$opts" "$tag" &
  done
  wait
done
for s in "${specs[@]}"; do
  IFS='|' read -r what opts tag <<<"$s"
  rows+=("$what${opts:+ ($opts)}=$O/loco_$tag.json")
done
# The stereo mug (no ground truth): objects with and without the level, and overlays.
mug=$data/pcl-samples/table_scene_mug_stereo_textured.pcd
mugs=()
if [ -f "$mug" ]; then
  $G segment "$mug" --model models/structural --out $O/mug_as >$O/mug_as.txt
  $G segment "$mug" --model models/structural --no-assembly --out $O/mug_st >$O/mug_st.txt
  mugs=("--mug" "$O/mug_st/table_scene_mug_stereo_textured_objects.json" "$O/mug_as/table_scene_mug_stereo_textured_objects.json")
fi
python3 tools/assembly_report.py docs/assembly.md $O/pairs_base.json "${mugs[@]}" -- "${rows[@]}"
