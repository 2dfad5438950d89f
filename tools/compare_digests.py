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


def compare_rows(A, B, key, what, dims, slot):
    """Rows [a, b, values...] of every frame under `key`: how many, and the largest absolute and
    relative difference of the values, value d counted in slot(d) of `dims`; whether some frame's
    rows name different pairs (reported)."""
    count, bad = 0, False
    worst_abs, worst_rel = [0.0] * dims, [0.0] * dims
    for f in sorted(A):
        if key not in A[f] or key not in B[f]:
            continue
        ra, rb = A[f][key], B[f][key]
        if [e[:2] for e in ra] != [e[:2] for e in rb]:
            print(f"{f}: different {what}")
            bad = True
            continue
        for ea, eb in zip(ra, rb):
            count += 1
            for d, (x, y) in enumerate(zip(ea[2:], eb[2:])):
                diff = abs(x - y)
                k = slot(d)
                worst_abs[k] = max(worst_abs[k], diff)
                worst_rel[k] = max(worst_rel[k], diff / max(abs(x), abs(y), 1e-12))
    return count, worst_abs, worst_rel, bad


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
    labels = [f for f in sorted(A) if A[f]["labels"] != B[f]["labels"]]
    dims = len(NAMES)
    # The structural edges per relation; the assembly pairs (digests written before they were
    # added hold none) over all their relations at once.
    edges, worst_abs, worst_rel, bad_edges = compare_rows(A, B, "relations", "edges", dims, lambda d: d)
    pairs, as_abs, as_rel, bad_pairs = compare_rows(A, B, "assembly", "assembly pairs", 1, lambda d: 0)
    bad = bad_edges or bad_pairs
    as_abs, as_rel = as_abs[0], as_rel[0]
    print(f"{len(A)} frames, {edges} edges, {pairs} assembly pairs; labels differ on {len(labels)} frames" + (f": {', '.join(labels)}" if labels else ""))
    for d in range(dims):
        print(f"  {NAMES[d]:6s} max |diff| {worst_abs[d]:.3g}  max relative {worst_rel[d]:.3g}")
    print(f"  assembly relations: max |diff| {as_abs:.3g}  max relative {as_rel:.3g}")
    if labels or bad or max(worst_rel + [as_rel]) > args.tolerance:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
