#!/usr/bin/env python3
"""gestalt.batch on a LocalCluster of two single-threaded workers against one, on mOSD learn:
medians of interleaved runs (cluster start-up and model loading left out of each run's time, as
gestalt.batch times it), and whether the two write identical outputs.

    PYTHONPATH=build/python python3 benchmarks/dask_bench.py --data ../shared/data/mOSD/learn --json out.json
"""
import argparse
import json
import os
import shutil
import statistics
import tempfile

from gestalt import batch


def outputs(folder):
    out = {}
    for n in sorted(os.listdir(folder)):
        if n == "summary.json":
            continue
        with open(os.path.join(folder, n), "rb") as fh:
            data = fh.read()
        if n.endswith("_objects.json"):
            j = json.loads(data)
            j.pop("timings_ms")
            data = json.dumps(j, sort_keys=True).encode()
        out[n] = data
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(os.environ.get("GESTALT_DATA", "../shared/data"), "mOSD", "learn"))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    frames = batch.list_frames(a.data)
    secs = {1: [], 2: []}
    same = True
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.reps):
            got = {}
            for w in (1, 2):
                out = os.path.join(tmp, f"w{w}")
                shutil.rmtree(out, ignore_errors=True)
                s = batch.run(frames, out, workers=w, progress=None)
                secs[w].append(s["seconds"])
                got[w] = outputs(out)
            same = same and got[1] == got[2]
            print(f"rep {r + 1}: 1 worker {secs[1][-1]:.2f} s, 2 workers {secs[2][-1]:.2f} s")
    one, two = statistics.median(secs[1]), statistics.median(secs[2])
    report = {"frames": len(frames), "reps": a.reps, "one_worker_s": one, "two_workers_s": two, "speedup": one / two,
              "identical_outputs": same, "runs_s": secs}
    print(f"{len(frames)} frames: 1 worker {one:.2f} s, 2 workers {two:.2f} s, {one / two:.2f}x; outputs identical: {same}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(report, fh, indent=1)


if __name__ == "__main__":
    main()
