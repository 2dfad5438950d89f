#!/usr/bin/env bash
# Runs the soak benchmark (benchmarks/soak.cpp: N synthetic frames in one process, RSS as it goes,
# the heap a Workspace holds at 640 x 480 and 1280 x 720) and writes its figures into
# docs/robustness.md between the soak markers. Needs the build in $GESTALT_BUILD (default build/).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${GESTALT_BUILD:-build}
# SOAK_JSON=FILE writes the figures of an earlier run of the same binary instead of running it.
out=${SOAK_JSON:-$(mktemp)}
[ -n "${SOAK_JSON:-}" ] || "$build/benchmarks/soak" --frames "${FRAMES:-10000}" --pool "${POOL:-50}" --json "$out"
python3 - "$out" docs/robustness.md "$(git rev-parse --short HEAD)" <<'PY'
import json, re, sys
src, doc, rev = sys.argv[1:]
s = json.load(open(src))
L = [f"At {rev}: {s['frames']} frames ({s['pool']} synthetic scenes cycled) through one Segmenter and one Workspace.", "",
     "| frame | RSS |", "|---:|---:|"]
for i, b in s["rss"]:
    if i == 100 or i == s["frames"] or i % 2000 == 0:
        L.append(f"| {i} | {b / 1e6:.1f} MB |")
L += ["", f"Growth between frame 100 and frame {s['frames']}: {(s['rss_at_end_bytes'] - s['rss_at_100_bytes']) / 1e6:.2f} MB, "
      f"**{s['growth_percent']:+.3f} %** of the RSS, {s['growth_percent_without_pool']:+.3f} % of the RSS without the "
      f"{s['pool_bytes'] / 1e6:.1f} MB of scenes held for cycling (target: under 1 %).", "",
      f"Heap a Workspace holds after five frames: {s['workspace_bytes_vga'] / 1e6:.1f} MB at 640 × 480, "
      f"{s['workspace_bytes_1280x720'] / 1e6:.1f} MB at 1280 × 720."]
text = open(doc).read()
text = re.sub(r"<!-- soak -->.*<!-- /soak -->", "<!-- soak -->\n" + "\n".join(L) + "\n<!-- /soak -->", text, flags=re.S)
open(doc, "w").write(text)
print("\n".join(L))
PY
[ -n "${SOAK_JSON:-}" ] || rm -f "$out"
