#!/usr/bin/env bash
# The HTML report of the reported configuration (the committed model, structural + assembly) on
# mOSD test-even: results-out/report_test/index.html, then its check in headless Chromium (no
# console messages, every image decoded, the summary table and the scatter inside a 1400 x 1600
# screenshot, results-out/report_test/screenshot.png) and its size. A results script: test/ is
# run here for reporting, never for choosing (docs/protocol.md). tools/make_results.sh calls it.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${GESTALT_DATA:-../shared/data}/mOSD
out=results-out/report_test
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target gestalt_cli
rm -rf "$out" && mkdir -p "$out"
build/tools/gestalt eval --stage objects --data "$data/test" --model models/structural --json "$out/objects_test.json" --report "$out"
bytes=$(stat -c %s "$out/index.html")
echo "report: $out/index.html, $bytes bytes ($(awk -v b="$bytes" 'BEGIN { printf "%.2f", b / 1e6 }') MB; target < 5 MB)"
browser=(chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$out/.profile" --enable-logging=stderr --v=0 --window-size=1400,1600)
"${browser[@]}" --dump-dom "file://$PWD/$out/index.html" >"$out/dom.html" 2>"$out/chromium.log"
"${browser[@]}" --screenshot="$out/screenshot.png" "file://$PWD/$out/index.html" >/dev/null 2>&1
rm -rf "$out/.profile"
console=$(grep -c CONSOLE "$out/chromium.log" || true)
attrs=$(grep -o 'data-[a-z-]*="[^"]*"' "$out/dom.html" | tr '\n' ' ')
echo "chromium: $console console messages; $attrs"
# The summary table and the scatter must lie inside the screenshot (the page's data-layout boxes).
inside=$(python3 -c '
import re, sys
lay = dict(i.split(":") for i in re.search(r"data-layout=\"([^\"]*)\"", open(sys.argv[1]).read()).group(1).split(";"))
ok = all(sum(int(v) for v in lay[k].split(",")[1::2]) <= 1600 and int(lay[k].split(",")[0]) + int(lay[k].split(",")[2]) <= 1400 for k in ("summary", "scatter"))
print("yes" if ok else "no", lay["summary"], lay["scatter"])' "$out/dom.html")
echo "summary and scatter inside the screenshot: $inside"
[ "$console" = 0 ] && grep -q 'data-errors="0"' "$out/dom.html" && grep -q 'data-ready="1"' "$out/dom.html" && [ "$bytes" -lt 5000000 ] &&
  [ "${inside%% *}" = yes ] || { echo "report check failed"; exit 1; }
echo "report check passed; screenshot $out/screenshot.png"
