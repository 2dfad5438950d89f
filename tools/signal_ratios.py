#!/usr/bin/env python3
"""Repeats the signal-level benchmark (normals + clustering against PCL IINE + OMPS) several
times and reports the speed-up of every run and the median over the runs.

One run of bench_signal gives medians of 5 repetitions in random interleaved order, but this
machine is shared: whole runs are sometimes slower on one side than the other. The median over
several runs is the figure to quote; every run's ratio is listed too.

usage: tools/signal_ratios.py [RUNS] [--bench PATH] [--json FILE]
  RUNS     number of bench_signal runs (default 7)
  --bench  the bench_signal binary (default build-bench/benchmarks/bench_signal, built by
           tools/run_benchmarks.sh with PCL installed)
  --json   write per-run times and ratios and the medians as JSON
"""
import json, os, statistics, subprocess, sys

args = sys.argv[1:]
runs, bench, out = 7, "build-bench/benchmarks/bench_signal", None
i = 0
while i < len(args):
    if args[i] == "--bench":
        bench = args[i + 1]; i += 2
    elif args[i] == "--json":
        out = args[i + 1]; i += 2
    elif args[i] in ("-h", "--help"):
        print(__doc__); sys.exit(0)
    else:
        runs = int(args[i]); i += 1
if runs < 1:
    sys.exit("RUNS must be >= 1")
if not os.path.exists(bench):
    sys.exit(f"{bench} not found: build it with tools/run_benchmarks.sh (needs libpcl-dev for the peer)")

flags = ["--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true",
         "--benchmark_enable_random_interleaving=true", "--benchmark_min_warmup_time=0.2",
         "--benchmark_filter=normals_cluster|iine_omps", "--benchmark_format=json"]
per_run = []
for r in range(runs):
    res = subprocess.run([bench] + flags, check=True, capture_output=True, text=True)
    d = json.loads(res.stdout)
    med = {b["run_name"]: b["real_time"] * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b.get("time_unit", "ns")]
           for b in d["benchmarks"] if b.get("aggregate_name") == "median"}
    row = {}
    for name, g in med.items():
        if not name.startswith("BM_gestalt_normals_cluster/"):
            continue
        frame = name.split("/", 1)[1]
        p = med.get("BM_pcl_iine_omps/" + frame)
        if p is None:
            sys.exit("no BM_pcl_iine_omps in the output: bench_signal was built without PCL")
        row[frame] = {"gestalt_ms": g, "pcl_ms": p, "ratio": p / g}
    per_run.append(row)
    print(f"run {r + 1}: " + "  ".join(f"{f} {v['gestalt_ms']:.2f} / {v['pcl_ms']:.2f} ms = {v['ratio']:.2f}x"
                                       for f, v in sorted(row.items())), flush=True)

frames = sorted(per_run[0])
medians = {f: statistics.median(r[f]["ratio"] for r in per_run) for f in frames}
print(f"median speed-up over {runs} runs: " + "  ".join(f"{f} {medians[f]:.2f}x" for f in frames))
if out:
    with open(out, "w") as fh:
        json.dump({"runs": per_run, "median_ratio": medians}, fh, indent=1)
