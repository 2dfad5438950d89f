#!/usr/bin/env bash
# Builds the benchmarks (with the PCL and libsvm peers when installed: apt-get install libpcl-dev
# libsvm-dev), runs them with JSON output into bench-out/, and regenerates docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
# GESTALT_BENCH_BUILD: a build folder to reuse (a Release configuration with the benchmarks on);
# by default build-bench/, configured here.
B=${GESTALT_BENCH_BUILD:-build-bench}
if [ ! -f "$B/CMakeCache.txt" ]; then
  cmake -S . -B "$B" -DCMAKE_BUILD_TYPE=Release -DGESTALT_BUILD_TESTS=OFF -DGESTALT_BUILD_BENCHMARKS=ON >/dev/null
fi
cmake --build "$B" -j2 --target bench_signal bench_svm bench_pipeline bench_primitive bench_features
mkdir -p bench-out
# Repetitions run in random interleaved order after a short warm-up, so that a slow phase of
# this shared machine falls on gestalt and its peer alike rather than on whichever runs first.
interleaved=(--benchmark_report_aggregates_only=true --benchmark_out_format=json
  --benchmark_enable_random_interleaving=true --benchmark_min_warmup_time=0.2)
common=(--benchmark_repetitions=5 "${interleaved[@]}")
# The signal level, the per-frame hot path, gets 15 repetitions: its ratio is what people check
# first, and slow phases of the machine last long enough to tilt a median of 5.
"$B"/benchmarks/bench_signal --benchmark_repetitions=15 "${interleaved[@]}" --benchmark_out=bench-out/signal.json
OMP_NUM_THREADS=1 "$B"/benchmarks/bench_svm --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_out_format=json --benchmark_out=bench-out/svm.json
"$B"/benchmarks/bench_pipeline "${common[@]}" --benchmark_out=bench-out/pipeline.json
"$B"/benchmarks/bench_primitive "${common[@]}" --benchmark_out=bench-out/primitive.json
"$B"/benchmarks/bench_features "${common[@]}" --benchmark_out=bench-out/features.json
python3 tools/bench_report.py docs/benchmarks.md bench-out/signal.json bench-out/svm.json bench-out/pipeline.json bench-out/primitive.json \
  bench-out/features.json
