#!/usr/bin/env python3
"""Data-set loops with and without gestalt's keep_freed_memory (GESTALT_KEEP_FREED_MEMORY=0 turns
it off): `gestalt eval` over mOSD learn and `python3 -m gestalt.batch --workers 0` over the same
frames, each a fresh process, the two settings interleaved; medians of the runs' wall-clock
seconds (the batch's own figure leaves out start-up and model loading).

    PYTHONPATH=build/python python3 benchmarks/freed_memory_bench.py --cli build/tools/gestalt --data ../shared/data/mOSD/learn
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time


def run_cli(cli, data, keep):
    env = dict(os.environ, GESTALT_KEEP_FREED_MEMORY="1" if keep else "0")
    t = time.perf_counter()
    subprocess.run([cli, "eval", "--data", data], env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def run_batch(data, keep, tmp):
    env = dict(os.environ, GESTALT_KEEP_FREED_MEMORY="1" if keep else "0")
    out = os.path.join(tmp, "keep" if keep else "free")
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([sys.executable, "-m", "gestalt.batch", "--data", data, "--out", out, "--workers", "0", "--quiet"], env=env, check=True,
                   stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as fh:
        return json.load(fh)["seconds"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    runs = {k: [] for k in ("cli_free", "cli_keep", "batch_free", "batch_keep")}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.reps):
            for keep in (False, True):
                runs["cli_keep" if keep else "cli_free"].append(run_cli(a.cli, a.data, keep))
                runs["batch_keep" if keep else "batch_free"].append(run_batch(a.data, keep, tmp))
    med = {k: statistics.median(v) for k, v in runs.items()}
    report = {"reps": a.reps, "median_s": med, "runs_s": runs,
              "cli_speedup": med["cli_free"] / med["cli_keep"], "batch_speedup": med["batch_free"] / med["batch_keep"]}
    print(json.dumps(report["median_s"]), f"cli {report['cli_speedup']:.2f}x, batch {report['batch_speedup']:.2f}x")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(report, fh, indent=1)


if __name__ == "__main__":
    main()
