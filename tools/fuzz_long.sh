#!/usr/bin/env bash
# Long fuzz runs of every parser (issue 38's target: 5 minutes each without a crash, a hang over
# 10 s, or an allocation over 1 GiB), one target after the other, and a JSON summary of each
# run. CI runs the same targets for 15 s each (tools/test.sh step 5).
#   bash tools/fuzz_long.sh [SECONDS=300] [BUILD_DIR=build-fuzz]
# Writes BUILD_DIR/long/<target>.log, the corpus it grew in BUILD_DIR/long/corpus_<target>, and
# BUILD_DIR/long/summary.json: per target its exit status, executions, final coverage and
# largest RSS (libFuzzer's own figures; ASan's shadow memory counts in the RSS). An input that
# failed is saved as BUILD_DIR/long/<target>-crash-... (or -leak-, -timeout-, -oom-).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-300}
B=${2:-build-fuzz}
command -v clang++ >/dev/null || { echo "fuzz_long: clang++ (libFuzzer) not found"; exit 1; }
cmake -S . -B "$B" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DGESTALT_BUILD_FUZZERS=ON \
  -DGESTALT_BUILD_TESTS=OFF -DGESTALT_BUILD_TOOLS=OFF -DGESTALT_BUILD_EXAMPLES=OFF -DGESTALT_BUILD_BENCHMARKS=OFF \
  -DGESTALT_WITH_PYTHON=OFF -DGESTALT_WITH_PCL=OFF >/dev/null
cmake --build "$B" -j"${GESTALT_JOBS:-2}" >/dev/null
L=$B/long
rm -rf "$L" && mkdir -p "$L"
"$B/fuzz/fuzz_seeds" "$L/seeds"
summary="["
for exe in "$B"/fuzz/fuzz_*; do
  t=${exe##*/fuzz_}
  [ "$t" = seeds ] && continue
  corpus=$L/corpus_$t
  mkdir -p "$corpus" && cp "$L/seeds/$t"/* "$corpus/"
  echo "fuzz_$t: ${seconds} s ($(date +%T))"
  rc=0
  "$exe" -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=1024 -malloc_limit_mb=1024 -timeout=10 -print_final_stats=1 -artifact_prefix="$L/$t-" \
    "$corpus" >"$L/$t.log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$L/$t.log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$L/$t.log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$L/$t.log" | tail -1 | grep -o '[0-9]*' || echo 0)
  findings=$( (ls "$L/$t-"* 2>/dev/null || true) | wc -l)  # crash-, leak-, timeout-, oom- inputs libFuzzer saved
  echo "  exit $rc, ${runs:-?} runs, coverage ${cov:-?}, peak RSS ${rss:-?} MB"
  [ "$summary" = "[" ] || summary+=","
  summary+="{\"target\": \"fuzz_$t\", \"seconds\": $seconds, \"exit\": $rc, \"runs\": ${runs:-0}, \"coverage\": ${cov:-0}, \"peak_rss_mb\": ${rss:-0}, \"findings\": $findings}"
done
echo "$summary]" >"$L/summary.json"
echo "fuzz_long: $L/summary.json"
grep -q '"exit": [1-9]' "$L/summary.json" && { echo "fuzz_long: a target failed (see its log)"; exit 1; }
exit 0
