"""gestalt.batch: a LocalCluster of two workers writes what a sequential run writes, a run resumes
where it stopped, and a frame that fails is reported without stopping the others."""
import json
import os

import pytest

import gestalt
from gestalt import batch

DATA = os.environ.get("GESTALT_DATA") or os.environ.get("GESTALT_TEST_DATA_DIR") or \
    os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data")
LEARN = os.path.join(DATA, "mOSD", "learn")


def outputs(folder):
    """Every output file's content, timings left out (they are wall-clock)."""
    out = {}
    for n in sorted(os.listdir(folder)):
        if n == "summary.json":
            continue
        p = os.path.join(folder, n)
        if n.endswith("_objects.json"):
            with open(p) as fh:
                j = json.load(fh)
            j.pop("timings_ms")
            out[n] = j
        else:
            with open(p, "rb") as fh:
                out[n] = fh.read()
    return out


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    if not os.path.isdir(LEARN):
        pytest.skip("mOSD learn not found")
    picked = [os.path.join(LEARN, f"learn{i}.pcd") for i in (0, 12, 30, 41)]
    bad = tmp_path_factory.mktemp("bad") / "broken.pcd"
    bad.write_text("VERSION .7\nFIELDS x y z\n")  # a header cut short
    lst = tmp_path_factory.mktemp("list") / "frames.txt"
    lst.write_text("# four learn frames and a broken one\n" + "\n".join(picked + [str(bad)]) + "\n")
    return str(lst), picked, str(bad)


def test_cluster_writes_what_a_sequential_run_writes(frames, tmp_path):
    pytest.importorskip("distributed")
    lst, picked, bad = frames
    seq, par = str(tmp_path / "seq"), str(tmp_path / "par")
    assert batch.main(["--data", lst, "--out", seq, "--workers", "0", "--quiet"]) == 1  # the broken frame fails
    s = batch.run(batch.list_frames(lst), par, workers=2, progress=None)
    assert s["failed"] == [bad] and s["done"] == len(picked)
    assert outputs(seq) == outputs(par)
    assert "broken_error.txt" in outputs(par) and b"IoError" in outputs(par)["broken_error.txt"]
    with open(os.path.join(par, "summary.json")) as fh:
        summary = json.load(fh)
    # The totals are gestalt eval's: pixel-weighted over the frames.
    tp = fp = 0.0
    for f in picked:
        m = gestalt.evaluate(gestalt.Segmenter.from_model().segment(gestalt.read_pcd(f))["labels"], gestalt.read_pcd(f))
        tp, fp = tp + m["tp"], fp + m["fp"]
    assert summary["precision"] == pytest.approx(tp / (tp + fp), abs=1e-12)


def test_a_run_resumes_where_it_stopped(frames, tmp_path):
    lst, picked, _ = frames
    out = str(tmp_path / "out")
    first = batch.run(picked, out, workers=0, progress=None)
    assert first["processed"] == len(picked)
    before = outputs(out)
    os.remove(os.path.join(out, "learn12_objects.json"))  # as if the run had crashed on it
    again = batch.run(picked, out, workers=0, progress=None)
    assert again["processed"] == 1 and again["done"] == len(picked)
    assert outputs(out) == before


def test_tasks_take_every_frame_once_in_shrinking_chunks():
    frames = [f"f{i}.pcd" for i in range(45)]
    for workers in (1, 2, 3, 8):
        cs = batch.chunks(frames, workers)
        assert [f for c in cs for f in c] == frames
        sizes = [len(c) for c in cs]
        assert all(s >= 1 for s in sizes)
        assert sizes == sorted(sizes, reverse=True)
        assert sizes[-1] == 1
        assert len(cs) < len(frames) or workers >= 8
    assert batch.chunks([], 2) == []
    assert [len(c) for c in batch.chunks(frames[:3], 2)] == [1, 1, 1]


def test_freed_memory_is_kept_on_glibc():
    import platform
    kept = gestalt.keep_freed_memory()
    assert kept == (platform.libc_ver()[0] == "glibc")
