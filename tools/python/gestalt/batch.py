"""Segment (and, where there is ground truth, evaluate) a folder or list of frames on a Dask cluster.

    python3 -m gestalt.batch --data ../shared/data/mOSD/learn --out runs/learn            # LocalCluster, 2 workers
    python3 -m gestalt.batch --data frames.txt --out runs/x --scheduler tcp://host:8786   # an existing cluster
    python3 -m gestalt.batch --data DIR --out DIR --workers 0                             # in this process, no Dask

Per frame, as it finishes (written by the worker): OUT/<name>_labels.png (16-bit object labels), OUT/<name>_objects.json
(objects, timings, and the metrics of `gestalt eval` when the frame has labels). A frame whose
objects JSON exists is done and is skipped, so a run that crashed resumes where it stopped; a
frame that fails is reported in OUT/<name>_error.txt and in the summary without stopping the run.
OUT/summary.json holds the totals (pixel-weighted precision and recall over the frames, as
`gestalt eval --stage objects` reports them) and the wall-clock seconds of the run.

The workers read the frames by path and write each frame's outputs themselves (the client only
tracks them and writes the summary), so the input paths and OUT must be reachable from the
workers: on one machine they are; on a cluster, a shared file system.
"""
import argparse
import json
import os
import sys
import time

import gestalt

_SEGMENTERS = {}


def _segmenter(model):
    """One Segmenter per process and model folder (a worker keeps it across its tasks)."""
    key = model or ""
    if key not in _SEGMENTERS:
        _SEGMENTERS[key] = gestalt.Segmenter.from_model(model)
    return _SEGMENTERS[key]


def _load_model(model):
    """Prepares a worker: its Segmenter, and freed frame buffers kept in the process
    (gestalt.keep_freed_memory). Returns nothing: a Segmenter does not travel between processes."""
    gestalt.keep_freed_memory()
    _segmenter(model)


def list_frames(data):
    """The .pcd files of a folder (numbers in numeric order, as the CLI lists them), one .pcd file,
    or the paths listed one per line in a text file."""
    if os.path.isdir(data):
        names = [n for n in os.listdir(data) if n.endswith(".pcd")]

        def key(n):
            stem = n[:-4]
            i = len(stem)
            while i > 0 and stem[i - 1].isdigit():
                i -= 1
            return (stem[:i], int(stem[i:]) if i < len(stem) else -1)

        return [os.path.join(data, n) for n in sorted(names, key=key)]
    if data.endswith(".pcd"):
        return [data]
    with open(data) as fh:
        return [line.strip() for line in fh if line.strip() and not line.startswith("#")]


def frame_name(path):
    return os.path.splitext(os.path.basename(path))[0]


def process_frame(path, out, model=None):
    """Segments one frame (and scores it when it has labels) and writes its outputs into out.
    Runs on a worker; returns {"frame", "error"?}, never raises."""
    res = _segment_frame(path, model)
    _store(out, res)
    return {"frame": path, "error": res["error"]} if "error" in res else {"frame": path}


def process_frames(paths, out, model=None):
    """process_frame over several frames in one task; each frame's outputs are written as it
    finishes."""
    return [process_frame(p, out, model) for p in paths]


def chunks(paths, workers):
    """The frames cut into tasks of decreasing size (guided scheduling): each task takes the
    remaining frames divided by twice the workers, at least one. Fewer tasks than frames keep
    the cluster's per-task work (scheduling, messages, result transfer: on the workers' cores
    when the cluster is local) small beside the frames' own; the small last tasks keep the
    workers finishing together."""
    out, i = [], 0
    while i < len(paths):
        n = max(1, (len(paths) - i) // (2 * max(workers, 1)))
        out.append(paths[i:i + n])
        i += n
    return out


def _segment_frame(path, model):
    try:
        frame = gestalt.read_pcd(path)
        result = _segmenter(model).segment(frame)
        record = {
            "frame": path,
            "objects": [{
                "pixels": int(o["pixels"]),
                "centroid": [float(x) for x in o["centroid"]],
                "box": {"center": [float(x) for x in o["box"].center],
                        "axes": [[float(x) for x in row] for row in o["box"].axes],
                        "half_extents": [float(x) for x in o["box"].half_extents]},
                "surfaces": [{"kind": s["kind"], "plane": [float(x) for x in s["plane"]]} for s in o["surfaces"]],
            } for o in result["objects"]],
            "has_support": bool(result["has_support"]),
            "timings_ms": result["timings_ms"],
        }
        if frame.labels is not None:
            record["metrics"] = gestalt.evaluate(result["labels"], frame)
        return {"frame": path, "labels": result["labels"], "record": record}
    except Exception as e:  # a bad frame is reported, the run goes on
        return {"frame": path, "error": f"{type(e).__name__}: {e}"}


def _write_atomic(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _store(out, res):
    name = frame_name(res["frame"])
    if "error" in res:
        _write_atomic(os.path.join(out, name + "_error.txt"), res["error"] + "\n")
        return
    tmp = os.path.join(out, name + "_labels.tmp.png")
    gestalt.write_labels_png(tmp, res["labels"])
    os.replace(tmp, os.path.join(out, name + "_labels.png"))
    # Last: its presence marks the frame done.
    _write_atomic(os.path.join(out, name + "_objects.json"), json.dumps(res["record"], indent=1, sort_keys=True) + "\n")
    err = os.path.join(out, name + "_error.txt")
    if os.path.exists(err):
        os.remove(err)


def _progress(done, total, failed, stream):
    if stream is None:
        return
    width = 30
    filled = int(width * done / max(total, 1))
    stream.write(f"\r[{'#' * filled}{' ' * (width - filled)}] {done}/{total} frames" + (f", {failed} failed" if failed else ""))
    if done == total:
        stream.write("\n")
    stream.flush()


def summarize(out, frames):
    """Totals over the frames' objects JSON files: tp, fp, fn summed as `gestalt eval` sums them."""
    tp = fp = fn = 0.0
    overlap_f = boundary_f = 0.0
    scored = 0
    missing, failed = [], []
    for path in frames:
        name = frame_name(path)
        p = os.path.join(out, name + "_objects.json")
        if not os.path.exists(p):
            (failed if os.path.exists(os.path.join(out, name + "_error.txt")) else missing).append(path)
            continue
        with open(p) as fh:
            m = json.load(fh).get("metrics")
        if m:
            tp += m["tp"]
            fp += m["fp"]
            fn += m["fn"]
            overlap_f += m["overlap_f"]
            boundary_f += m["boundary_f"]
            scored += 1
    s = {"frames": len(frames), "done": len(frames) - len(missing) - len(failed), "failed": failed, "missing": missing,
         "scored": scored}
    if scored:
        s.update(precision=tp / (tp + fp) if tp + fp else 0.0, recall=tp / (tp + fn) if tp + fn else 0.0,
                 overlap_f=overlap_f / scored, boundary_f=boundary_f / scored)
    return s


def run(frames, out, model=None, workers=2, scheduler=None, progress=sys.stderr):
    """Processes the frames not yet done into out; returns the summary (also written to
    out/summary.json). workers = 0 runs in this process without Dask."""
    os.makedirs(out, exist_ok=True)
    todo = [f for f in frames if not os.path.exists(os.path.join(out, frame_name(f) + "_objects.json"))]
    failed = 0
    t0 = time.perf_counter()
    if workers == 0 and scheduler is None:
        _load_model(model)
        t0 = time.perf_counter()
        for i, f in enumerate(todo):
            failed += "error" in process_frame(f, out, model)
            _progress(i + 1, len(todo), failed, progress)
        seconds = time.perf_counter() - t0
    else:
        from distributed import Client, LocalCluster, as_completed
        cluster = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler)
        try:
            # Each worker loads the model once, before the clock starts.
            client.run(_load_model, model)
            t0 = time.perf_counter()
            n_workers = workers if scheduler is None else max(1, len(client.scheduler_info()["workers"]))
            futures = [client.submit(process_frames, c, os.path.abspath(out), model, pure=False) for c in chunks(todo, n_workers)]
            done = 0
            for fut in as_completed(futures):
                results = fut.result()
                fut.release()
                failed += sum("error" in r for r in results)
                done += len(results)
                _progress(done, len(todo), failed, progress)
            seconds = time.perf_counter() - t0
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    summary = summarize(out, frames)
    summary.update(processed=len(todo), seconds=seconds, workers=workers if scheduler is None else "scheduler " + scheduler)
    _write_atomic(os.path.join(out, "summary.json"), json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m gestalt.batch", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="folder of .pcd frames, one .pcd, or a text file with one path per line")
    ap.add_argument("--out", required=True, help="output folder (created; frames already in it are skipped)")
    ap.add_argument("--model", default=None, help="model folder (default: gestalt.default_model_dir())")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster workers, one thread each (0: this process, no Dask)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    if a.workers < 0:
        ap.error("--workers must be >= 0")
    frames = list_frames(a.data)
    if not frames:
        ap.error(f"--data {a.data}: no frames")
    s = run(frames, a.out, a.model, a.workers, a.scheduler, None if a.quiet else sys.stderr)
    line = f"{s['done']}/{s['frames']} frames done ({s['processed']} this run, {s['seconds']:.2f} s)"
    if s.get("scored"):
        line += f"; precision {100 * s['precision']:.2f} recall {100 * s['recall']:.2f} overlap F {s['overlap_f']:.3f}"
    print(line)
    for f in s["failed"]:
        print(f"failed: {f}", file=sys.stderr)
    return 1 if s["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
