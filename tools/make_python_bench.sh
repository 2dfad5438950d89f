#!/usr/bin/env bash
# Measures the Python module against C++ in one process (benchmarks/python_bench.py: per-call
# overhead, two threads against one) and gestalt.batch on a LocalCluster of two workers against
# one (benchmarks/dask_bench.py), data-set loops with and without keep_freed_memory
# (benchmarks/freed_memory_bench.py), and writes the figures into docs/python.md between its
# python-bench markers. Needs the module built in $GESTALT_BUILD (default build/) for
# /usr/bin/python3 (or $PYTHON) with numpy and python3-distributed.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${GESTALT_BUILD:-build}
py=${PYTHON:-/usr/bin/python3}
data=${GESTALT_DATA:-../shared/data}
out=$(mktemp -d)
export PYTHONPATH=$build/python
"$py" benchmarks/python_bench.py --data "$data" --reps "${REPS:-15}" --json "$out/python.json"
"$py" benchmarks/dask_bench.py --data "$data/mOSD/learn" --reps "${DASK_REPS:-3}" --json "$out/dask.json"
"$py" benchmarks/freed_memory_bench.py --cli "$build/tools/gestalt" --data "$data/mOSD/learn" --reps "${FREED_REPS:-5}" --json "$out/freed.json"
"$py" - "$out" docs/python.md "$(git rev-parse --short HEAD)" <<'PY'
import json, re, sys
out, doc, rev = sys.argv[1:]
p = json.load(open(f"{out}/python.json"))
d = json.load(open(f"{out}/dask.json"))
m = json.load(open(f"{out}/freed.json"))
L = [f"At {rev}, medians of {p['reps']} interleaved repetitions.", "",
     "| frame | segment() from Python | the same call in a C++ loop | overhead |", "|---|---:|---:|---:|"]
for r in p["overhead"]:
    L.append(f"| {r['frame']} | {r['python_ms']:.2f} ms | {r['cpp_ms']:.2f} ms | {100 * (r['ratio'] - 1):+.2f} % |")
L += ["", "Target: at most +3 %.", "", "| frames | one thread, both in a row | two threads at once | speed-up |", "|---|---:|---:|---:|"]
for r in p["threads"]:
    L.append(f"| {' + '.join(r['frames'])} | {r['one_thread_ms']:.2f} ms | {r['two_threads_ms']:.2f} ms | {r['speedup']:.2f}× |")
L += ["", "Target: at least 1.7×.", "",
      f"gestalt.batch over mOSD learn ({d['frames']} frames, medians of {d['reps']} interleaved runs): one worker "
      f"{d['one_worker_s']:.2f} s, two workers {d['two_workers_s']:.2f} s, **{d['speedup']:.2f}×** (target ≥ 1.7×); "
      f"outputs identical: {'yes' if d['identical_outputs'] else 'NO'}.", "",
      f"Freed memory kept in the process (`gestalt.keep_freed_memory`, medians of {m['reps']} interleaved runs over the same frames, "
      "each a fresh process):", "",
      "| loop over mOSD learn | memory handed back (GESTALT_KEEP_FREED_MEMORY=0) | kept | speed-up |", "|---|---:|---:|---:|",
      f"| `gestalt eval --data learn` (whole process) | {m['median_s']['cli_free']:.2f} s | {m['median_s']['cli_keep']:.2f} s | {m['cli_speedup']:.2f}× |",
      f"| `gestalt.batch --workers 0` | {m['median_s']['batch_free']:.2f} s | {m['median_s']['batch_keep']:.2f} s | {m['batch_speedup']:.2f}× |"]
text = open(doc).read()
text = re.sub(r"<!-- python-bench -->.*<!-- /python-bench -->", "<!-- python-bench -->\n" + "\n".join(L) + "\n<!-- /python-bench -->", text, flags=re.S)
open(doc, "w").write(text)
print("\n".join(L))
PY
rm -rf "$out"
