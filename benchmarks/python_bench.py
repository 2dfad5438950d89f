#!/usr/bin/env python3
"""The Python module against C++ in the same process, medians of interleaved repetitions.

overhead: Segmenter.segment(frame) called from Python (the result converted to numpy and Python
          objects included) against the same segment() call in a C++ loop over the same frame
          and Segmenter (Segmenter._segment_repeat), per frame.
threads:  two frames segmented by two Python threads at once against one thread doing both in
          a row, on one shared Segmenter: each frame with a second copy of itself (both threads
          have the same work, so 2x is the bound), and two different frames of about the same
          cost (the bound is then (a + b) / max(a, b)).

    PYTHONPATH=build/python python3 benchmarks/python_bench.py --data ../shared/data --json out.json
"""
import argparse
import json
import os
import statistics
import threading
import time

import gestalt


def frames(data):
    # mOSD learn frames and a PCL sample: frames of the learn side only (test/ is for the results script).
    names = [("learn1", "mOSD/learn/learn1.pcd"), ("learn30", "mOSD/learn/learn30.pcd"),
             ("milk", "pcl-samples/milk_cartoon_all_small_clorox.pcd")]
    out = []
    for name, rel in names:
        path = os.path.join(data, rel)
        if os.path.exists(path):
            out.append((name, gestalt.read_pcd(path)))
    if not out:
        out = [("synth1", gestalt.synth(1)), ("synth2", gestalt.synth(2))]
    return out


def overhead(seg, frame, reps):
    seg.segment(frame)  # warm: the pool's workspace has its buffers
    py, cpp = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        seg.segment(frame)
        py.append(time.perf_counter() - t0)
        cpp.extend(seg._segment_repeat(frame, 1))
    return statistics.median(py), statistics.median(cpp)


def threads(seg, a, b, reps):
    for f in (a, b):
        seg.segment(f)

    def both_in_a_row():
        seg.segment(a)
        seg.segment(b)

    def two_threads():
        ts = [threading.Thread(target=seg.segment, args=(f,)) for f in (a, b)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    # Two workspaces in the pool before timing (the first parallel call would make the second).
    two_threads()
    one, two = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        both_in_a_row()
        one.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        two_threads()
        two.append(time.perf_counter() - t0)
    return statistics.median(one), statistics.median(two)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.environ.get("GESTALT_DATA", "../shared/data"))
    ap.add_argument("--model", default=None)
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    seg = gestalt.Segmenter.from_model(args.model)
    fs = frames(args.data)
    report = {"reps": args.reps, "overhead": [], "threads": []}
    print(f"{'frame':10s} {'python ms':>10s} {'C++ ms':>8s} {'overhead':>9s}")
    for name, f in fs:
        p, c = overhead(seg, f, args.reps)
        report["overhead"].append({"frame": name, "python_ms": 1e3 * p, "cpp_ms": 1e3 * c, "ratio": p / c})
        print(f"{name:10s} {1e3 * p:10.2f} {1e3 * c:8.2f} {100 * (p / c - 1):+8.2f} %")
    # Each frame with a copy of itself (read again: two frames, the same work), then the two
    # frames whose C++ times are closest.
    copies = {name: (name + "'", gestalt.Frame(f.points(), f.color_image(), f.intrinsics)) for name, f in fs}
    pairs = [((name, f), copies[name]) for name, f in fs]
    if len(fs) >= 2:
        ms = {r["frame"]: r["cpp_ms"] for r in report["overhead"]}
        close = min(((a, b) for i, a in enumerate(fs) for b in fs[i + 1:]), key=lambda p: abs(ms[p[0][0]] - ms[p[1][0]]))
        pairs.append(close)
    print(f"{'frames':18s} {'1 thread ms':>12s} {'2 threads ms':>13s} {'speed-up':>9s}")
    for (na, a), (nb, b) in pairs:
        one, two = threads(seg, a, b, args.reps)
        report["threads"].append({"frames": [na, nb], "one_thread_ms": 1e3 * one, "two_threads_ms": 1e3 * two, "speedup": one / two})
        print(f"{na + ' + ' + nb:18s} {1e3 * one:12.2f} {1e3 * two:13.2f} {one / two:8.2f}x")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=1)


if __name__ == "__main__":
    main()
