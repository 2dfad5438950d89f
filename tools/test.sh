#!/usr/bin/env bash
# Installs dependencies, builds and runs every test configuration gestalt promises:
#   0. the lines the last commit changed are formatted as .clang-format says; docs/architecture.md
#      lists every header; the API reference (Doxygen, docs/Doxyfile) builds without a warning
#   1. main build (OpenCV adapters on, warnings as errors) + the whole test suite, with the PCL,
#      ROS and Python adapters' tests and the libsvm cross-checks
#   2. Eigen-only build (OpenCV OFF) of the CLI: the core needs nothing else, and its labels of a
#      learn frame and a synthetic one are bit-identical to the main build's
#   3. AddressSanitizer + UndefinedBehaviorSanitizer build, also without OpenCV, + the test suite
#      but for the heavy [dataset] and [slow] tests, which step 1 ran; then a ThreadSanitizer
#      build of the threading tests alone
#   4. install, then a consumer project built with find_package(gestalt CONFIG)
#   5. a short libFuzzer run of every parser (when clang++ is present): PCD, SVM model, camera
#      JSON, model folder, PointCloud2 and, with OpenCV, RGB-D image pairs
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
jobs=${GESTALT_JOBS:-2}
[ "${GESTALT_SKIP_DEPS:-0}" = 1 ] || bash tools/deps.sh
B=${GESTALT_BUILD_ROOT:-$root/build-ci}
mkdir -p "$B"

step() { echo; echo "=== $* ($(date +%T)) ==="; }

step "0/5 format of the changed lines (.clang-format)"
bash tools/format_check.sh "${GESTALT_FORMAT_BASE:-HEAD~1}"
python3 tools/check_architecture.py
# Every public type and function is documented: Doxygen warns of any that is not (and of a
# broken reference), and a warning fails the step.
if command -v doxygen >/dev/null; then
  (cd "$root" && sed "s|^OUTPUT_DIRECTORY .*|OUTPUT_DIRECTORY = $B/docs|" docs/Doxyfile | doxygen - >"$B/doxygen.log" 2>"$B/doxygen.warnings")
  if [ -s "$B/doxygen.warnings" ]; then head -40 "$B/doxygen.warnings"; echo "doxygen: $(wc -l <"$B/doxygen.warnings") warnings"; exit 1; fi
  echo "doxygen: API reference without warnings ($B/docs/html/index.html)"
else
  echo "doxygen not found: API reference check skipped"
fi

step "1/5 main build (Release, OpenCV AUTO, -Werror)"
# The Python module is built for Debian's python3 (which has numpy and pytest), not for another
# python3 that may come first on PATH.
py=(); [ -x /usr/bin/python3 ] && py=(-DPYTHON_EXECUTABLE=/usr/bin/python3)
# The test suite in unity batches of twelve sources (the sanitizer build: sixteen), so that a
# test source missing an include, hidden by the source before it in one batching, shows in the
# other; everything else is built a source at a time.
cmake -S . -B "$B/main" -DCMAKE_BUILD_TYPE=Release -DGESTALT_WARNINGS_AS_ERRORS=ON -DCMAKE_INSTALL_PREFIX="$B/prefix" \
  -DGESTALT_UNITY_TESTS=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=12 "${py[@]}" >"$B/main.configure.log"
cmake --build "$B/main" -j"$jobs"
(cd "$B/main" && ctest -j"$jobs" --output-on-failure)
count() { (cd "$1" && ctest -N | sed -n 's/^Total Tests: //p'); }
total=$(count "$B/main")

step "2/5 Eigen-only build (GESTALT_WITH_OPENCV=OFF): the CLI, for the labels with and without OpenCV"
# The CLI alone: the core's tests without OpenCV run in the sanitizer build (step 3), which is
# configured without it too; the examples and benchmarks are built by the main configuration.
cmake -S . -B "$B/eigen" -DCMAKE_BUILD_TYPE=Release -DGESTALT_WITH_OPENCV=OFF -DGESTALT_BUILD_BENCHMARKS=OFF -DGESTALT_BUILD_TESTS=OFF \
  -DGESTALT_BUILD_EXAMPLES=OFF -DGESTALT_WITH_PYTHON=OFF -DGESTALT_WITH_PCL=OFF -DGESTALT_WITH_LIBSVM=OFF -DGESTALT_WARNINGS_AS_ERRORS=ON >"$B/eigen.configure.log"
cmake --build "$B/eigen" -j"$jobs" --target gestalt_cli
if grep -rq opencv "$B/eigen/tools/CMakeFiles/gestalt_cli.dir/link.txt"; then echo "Eigen-only build links OpenCV"; exit 1; fi
# The same frames give the same labels with and without OpenCV: gestalt segment's label PNG and
# labelled PLY from both builds must be byte-identical.
learn30=${GESTALT_DATA:-$root/../shared/data}/mOSD/learn/learn30.pcd
inputs=("")
if [ -f "$learn30" ]; then inputs+=("$learn30"); else echo "determinism across builds: $learn30 not found, synthetic frame only"; fi
for input in "${inputs[@]}"; do
  for build in main eigen; do
    rm -rf "$B/same_$build" && (cd "$B" && "$B/$build/tools/gestalt" segment ${input:+"$input"} --out "$B/same_$build" >/dev/null)
  done
  for f in "$B"/same_main/*_labels.png "$B"/same_main/*_labels.ply; do
    cmp "$f" "$B/same_eigen/$(basename "$f")" || { echo "Eigen-only and OpenCV builds differ on ${input:-the synthetic frame}: $(basename "$f")"; exit 1; }
  done
  echo "Eigen-only and OpenCV builds: identical labels for ${input:-the synthetic frame}"
done

step "3/5 sanitizer builds (-fsanitize=address,undefined: the tests without OpenCV; -fsanitize=thread: the threading tests)"
# -g1: line tables and function names are all a sanitizer report needs; full debug info (variable
# locations) was a large share of this build's time. A unity build of the tests, sixteen sources per
# translation unit (the main configuration batches them by twelve). Without OpenCV: the core's tests
# pass without it (its adapters' tests run in step 1, their parser under the fuzzer in step 5).
# The heavy tests ([dataset], [slow]) ran in step 1 and are not registered here.
unity=(-DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16)
cmake -S . -B "$B/asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DGESTALT_SANITIZE=ON -DGESTALT_BUILD_BENCHMARKS=OFF \
  -DGESTALT_BUILD_EXAMPLES=OFF -DGESTALT_WITH_OPENCV=OFF -DGESTALT_WITH_PYTHON=OFF -DGESTALT_WITH_PCL=OFF -DGESTALT_WITH_LIBSVM=OFF -DGESTALT_HEAVY_TESTS=OFF \
  -DGESTALT_WARNINGS_AS_ERRORS=ON "${unity[@]}" >"$B/asan.configure.log"
cmake --build "$B/asan" -j"$jobs"
if grep -rq opencv "$B/asan/tests/CMakeFiles/gestalt_tests.dir/link.txt"; then echo "the sanitizer build (without OpenCV) links OpenCV"; exit 1; fi
(cd "$B/asan" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest -j"$jobs" --output-on-failure)
total=$((total + $(count "$B/asan")))
# ThreadSanitizer needs only the threading tests (one Segmenter and one shape detector shared by
# several threads, tests/threads/): a build of that one program, -O1 to keep the run short.
cmake -S . -B "$B/tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DGESTALT_SANITIZE=thread \
  -DGESTALT_BUILD_BENCHMARKS=OFF -DGESTALT_BUILD_EXAMPLES=OFF -DGESTALT_WITH_OPENCV=OFF -DGESTALT_WITH_PYTHON=OFF -DGESTALT_WITH_PCL=OFF \
  -DGESTALT_WITH_LIBSVM=OFF -DGESTALT_WARNINGS_AS_ERRORS=ON >"$B/tsan.configure.log"
cmake --build "$B/tsan" -j"$jobs" --target gestalt_thread_tests
TSAN_OPTIONS="halt_on_error=1" "$B/tsan/tests/gestalt_thread_tests"

step "4/5 install + find_package(gestalt CONFIG) consumer + the installed CLI away from the sources"
cmake --install "$B/main" >/dev/null
# The installed gestalt finds its model relative to its own prefix: moved elsewhere, with the
# source tree's models out of reach (renamed for the run), it still segments.
rm -rf "$B/relocated" && cp -r "$B/prefix" "$B/relocated"
mv "$root/models" "$root/models.hidden" && trap 'mv "$root/models.hidden" "$root/models"' EXIT
help=$(cd "$B" && "$B/relocated/bin/gestalt" segment --help)
grep -qF "default $B/relocated/share/gestalt/models/structural" <<<"$help" || { echo "installed gestalt does not default to its installed model"; exit 1; }
(cd "$B" && "$B/relocated/bin/gestalt" segment --out "$B/relocated-out")
# The installed Python module, moved with its prefix, imports and segments with its own model.
if [ -d "$B"/relocated/lib/python3.*/dist-packages/gestalt ]; then
  (cd "$B" && PYTHONPATH=$(echo "$B"/relocated/lib/python3.*/dist-packages) /usr/bin/python3 -c \
    "import gestalt; d = gestalt.default_model_dir(); assert d.startswith('$B/relocated/'), d; print(len(gestalt.Segmenter.from_model().segment(gestalt.synth(1))['objects']), 'objects from the installed module')")
fi
mv "$root/models.hidden" "$root/models" && trap - EXIT
cmake -S tests/consumer -B "$B/consumer" -DCMAKE_PREFIX_PATH="$B/prefix" >"$B/consumer.configure.log"
cmake --build "$B/consumer" -j"$jobs"
"$B/consumer/consumer"
if [ -x "$B/consumer/consumer_native" ]; then "$B/consumer/consumer_native"; fi

step "5/5 parser fuzz smoke runs (PCD, SVM model, camera JSON, model folder, PointCloud2, RGB-D pairs)"
if command -v clang++ >/dev/null; then
  # OpenCV AUTO: the RGB-D pair target needs it; the others build against the core alone.
  cmake -S . -B "$B/fuzz" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DGESTALT_BUILD_FUZZERS=ON \
    -DGESTALT_BUILD_TESTS=OFF -DGESTALT_BUILD_TOOLS=OFF -DGESTALT_BUILD_EXAMPLES=OFF -DGESTALT_BUILD_BENCHMARKS=OFF \
    -DGESTALT_WITH_PYTHON=OFF -DGESTALT_WITH_PCL=OFF >"$B/fuzz.configure.log"
  cmake --build "$B/fuzz" -j"$jobs"
  rm -rf "$B/fuzz/seeds" "$B"/fuzz/corpus_*
  "$B/fuzz/fuzz/fuzz_seeds" "$B/fuzz/seeds"
  for exe in "$B"/fuzz/fuzz/fuzz_*; do
    t=${exe##*/fuzz_}
    [ "$t" = seeds ] && continue
    corpus=$B/fuzz/corpus_$t
    mkdir -p "$corpus" && cp "$B/fuzz/seeds/$t"/* "$corpus/"
    "$exe" -max_total_time="${GESTALT_FUZZ_SECONDS:-10}" -max_len=65536 -rss_limit_mb=1024 -malloc_limit_mb=1024 -timeout=10 -artifact_prefix="$B/fuzz/$t-" \
      "$corpus" 2>"$B/fuzz/fuzz_$t.log" || { tail -40 "$B/fuzz/fuzz_$t.log"; exit 1; }
    echo "fuzz_$t: $(tail -1 "$B/fuzz/fuzz_$t.log")"
  done
else
  echo "clang++ not found: fuzz smoke run skipped"
fi

step "all configurations passed (main, Eigen-only CLI, address/undefined and thread sanitizers; consumer; fuzz)"
echo "tests: $total passed, 0 failed"
