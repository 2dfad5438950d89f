#!/usr/bin/env python3
"""Compares two label_digest JSON files (benchmarks/label_digest.cpp): the frames whose labels
differ, and per relation the largest absolute and relative difference over all edges (the
structural edges, and the assembly level's candidate pairs where both digests hold them).
    python3 tools/compare_digests.py A.json B.json [--tolerance T]
Exit status 1 when a frame's labels differ, its edges differ, or a relation differs by more than
T relative (default 0: bit-identical)."""
import argparse
import json
import sys

NAMES = ["r_co", "r_rs", "r_tr", "r_ga", "r_fo", "r_co3", "r_cu3", "r_cv3", "r_di2", "r_vd2", "r_3d2"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--tolerance", type=float, default=0.0)
    args = ap.parse_args()
    A = json.load(open(args.a))["frames"]
    B = json.load(open(args.b))["frames"]
    if set(A) != set(B):
        print("the two digests hold different frames")
        return 1
    bad = False
    labels = [f for f in sorted(A) if A[f]["labels"] != B[f]["labels"]]
    dims = len(NAMES)
    worst_abs = [0.0] * dims
    worst_rel = [0.0] * dims
    edges = 0
    for f in sorted(A):
        ra, rb = A[f]["relations"], B[f]["relations"]
        if [e[:2] for e in ra] != [e[:2] for e in rb]:
            print(f"{f}: different edges")
            bad = True
            continue
        for ea, eb in zip(ra, rb):
            edges += 1
            for d in range(len(ea) - 2):
                x, y = ea[d + 2], eb[d + 2]
                diff = abs(x - y)
                worst_abs[d] = max(worst_abs[d], diff)
                worst_rel[d] = max(worst_rel[d], diff / max(abs(x), abs(y), 1e-12))
    # The assembly pairs (digests written before they were added hold none).
    pairs = 0
    as_abs = as_rel = 0.0
    for f in sorted(A):
        if "assembly" not in A[f] or "assembly" not in B[f]:
            continue
        pa, pb = A[f]["assembly"], B[f]["assembly"]
        if [e[:2] for e in pa] != [e[:2] for e in pb]:
            print(f"{f}: different assembly pairs")
            bad = True
            continue
        for ea, eb in zip(pa, pb):
            pairs += 1
            for x, y in zip(ea[2:], eb[2:]):
                diff = abs(x - y)
                as_abs = max(as_abs, diff)
                as_rel = max(as_rel, diff / max(abs(x), abs(y), 1e-12))
    print(f"{len(A)} frames, {edges} edges, {pairs} assembly pairs; labels differ on {len(labels)} frames" + (f": {', '.join(labels)}" if labels else ""))
    for d in range(dims):
        print(f"  {NAMES[d]:6s} max |diff| {worst_abs[d]:.3g}  max relative {worst_rel[d]:.3g}")
    print(f"  assembly relations: max |diff| {as_abs:.3g}  max relative {as_rel:.3g}")
    if labels or bad or max(worst_rel + [as_rel]) > args.tolerance:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
