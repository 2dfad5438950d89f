"""The Python module: frames from numpy view the caller's buffer, segment as the same frame read
from a file does, bad input raises gestalt.Error naming what was wrong, evaluate() gives the
figures of `gestalt eval`, threads segment one Segmenter at once with the sequential result, and
Segmenter.threads spreads one call over threads with the same result."""
import json
import os
import subprocess
import threading

import numpy as np
import pytest

import gestalt

# As the C++ tests: GESTALT_DATA, else the folder CMake was given, else ../shared/data.
DATA = os.environ.get("GESTALT_DATA") or os.environ.get("GESTALT_TEST_DATA_DIR") or \
    os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data")
LEARN30 = os.path.join(DATA, "mOSD", "learn", "learn30.pcd")


@pytest.fixture(scope="module")
def seg():
    return gestalt.Segmenter.from_model()


@pytest.fixture(scope="module")
def scene():
    """A real mOSD frame when the data is there, else a synthetic scene (both have labels)."""
    return gestalt.read_pcd(LEARN30) if os.path.exists(LEARN30) else gestalt.synth(5)


def test_frame_views_the_numpy_buffer():
    pts = np.zeros((4, 5, 3), np.float32)
    pts[..., 2] = 1.0
    f = gestalt.Frame(pts)
    assert f.is_view and (f.width, f.height) == (5, 4) and f.valid_count == 20
    assert f.points_address == pts.ctypes.data
    # x y z w points (as PCL and Open3D keep them): the first three channels are viewed in place.
    xyzw = np.ones((4, 5, 4), np.float32)
    g = gestalt.Frame(xyzw[..., :3])
    assert g.points_address == xyzw.ctypes.data
    # float64 cannot be viewed as float32: it is converted, the frame still valid.
    h = gestalt.Frame(pts.astype(np.float64))
    assert h.points_address != pts.ctypes.data and h.valid_count == 20
    # NaN and z <= 0 are no return.
    pts[0, 0, 2] = np.nan
    pts[0, 1, 2] = 0.0
    assert gestalt.Frame(pts).valid_count == 18


def test_numpy_frame_segments_as_the_file_does(seg, scene):
    direct = seg.segment(scene)
    frame = gestalt.Frame(scene.points(), scene.color_image(), scene.intrinsics)
    via_numpy = seg.segment(frame)
    assert np.array_equal(direct["labels"], via_numpy["labels"])
    assert len(direct["objects"]) == len(via_numpy["objects"]) >= 1
    # BGR colour (OpenCV's order) reads the same with bgr=True.
    bgr = np.ascontiguousarray(scene.color_image()[..., ::-1])
    assert np.array_equal(seg.segment(gestalt.Frame(scene.points(), bgr, scene.intrinsics, bgr=True))["labels"], direct["labels"])
    o = direct["objects"][0]
    assert o["pixels"] == int((direct["labels"] == 1).sum())
    assert o["centroid"].shape == (3,) and o["box"].axes.shape == (3, 3)
    kinds = {s["kind"] for obj in direct["objects"] for s in obj["surfaces"]}
    assert kinds <= {"plane", "bspline"}
    for obj in direct["objects"]:
        for s in obj["surfaces"]:
            assert s["plane"].shape == (4,)
            if s["kind"] == "bspline":
                gu, gv = s["grid"]
                assert s["control_points"].shape == (gu * gv, 3)


def test_bad_input_names_what_is_wrong(seg, scene):
    with pytest.raises(gestalt.Error, match="H x W x 3"):
        gestalt.Frame(np.zeros((4, 5), np.float32))
    with pytest.raises(gestalt.Error, match="same size|points' size"):
        gestalt.Frame(np.zeros((4, 5, 3), np.float32), np.zeros((4, 6, 3), np.uint8))
    with pytest.raises(gestalt.Error, match="uint8"):
        gestalt.Frame(np.zeros((4, 5, 3), np.float32), np.zeros((4, 5, 3), np.float32))
    with pytest.raises(gestalt.Error, match="fx and fy must be > 0"):
        gestalt.Intrinsics(0, 525, 319.5, 239.5)
    with pytest.raises(gestalt.IoError, match="nonexistent"):
        gestalt.read_pcd("/nonexistent.pcd")
    with pytest.raises(gestalt.Error, match="no ground-truth labels"):
        gestalt.evaluate(np.zeros((4, 5), np.uint32), gestalt.Frame(np.ones((4, 5, 3), np.float32)))
    with pytest.raises(gestalt.Error, match="differ in size"):
        gestalt.evaluate(np.zeros((4, 5), np.uint32), scene)
    with pytest.raises(gestalt.IoError):
        gestalt.Segmenter.from_model("/nonexistent-model")


@pytest.mark.skipif(not os.environ.get("GESTALT_CLI"), reason="GESTALT_CLI (the gestalt executable) not set")
def test_evaluate_gives_the_figures_of_gestalt_eval(seg, scene, tmp_path):
    path = LEARN30 if os.path.exists(LEARN30) else None
    if path is None:
        pytest.skip("mOSD learn30 not found")
    out = tmp_path / "eval.json"
    subprocess.run([os.environ["GESTALT_CLI"], "eval", "--data", path, "--model", gestalt.default_model_dir(), "--json", str(out)],
                   check=True, stdout=subprocess.DEVNULL)
    cli = json.loads(out.read_text())["per_frame"][0]
    mine = gestalt.evaluate(seg.segment(scene)["labels"], scene)
    for key in ("precision", "recall", "overlap_f", "boundary_f"):
        assert mine[key] == pytest.approx(cli[key], abs=5e-7), key  # the JSON holds six digits


def test_threads_segment_one_segmenter_at_once(seg, scene):
    other = gestalt.synth(7)
    expect = [seg.segment(scene)["labels"], seg.segment(other)["labels"]]
    got = [None, None]

    def run(i, frame):
        for _ in range(2):
            got[i] = seg.segment(frame)["labels"]

    threads = [threading.Thread(target=run, args=(0, scene)), threading.Thread(target=run, args=(1, other))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(got[0], expect[0]) and np.array_equal(got[1], expect[1])


def test_threads_inside_one_call_give_the_same_result(seg, scene):
    two = gestalt.Segmenter.from_model()
    assert two.threads == 1
    two.threads = 2
    a, b = seg.segment(scene), two.segment(scene)
    assert np.array_equal(a["labels"], b["labels"])
    assert [o["centroid"].tolist() for o in a["objects"]] == [o["centroid"].tolist() for o in b["objects"]]
    with pytest.raises(gestalt.Error, match="threads"):
        two.threads = -1


def test_assembly_level_can_be_turned_off(seg, scene):
    assert seg.assembly
    structural = gestalt.Segmenter.from_model()
    structural.assembly = False
    r = structural.segment(scene)
    assert r["timings_ms"]["assembly"] == 0 and seg.segment(scene)["timings_ms"]["assembly"] > 0


def test_detect_shapes_with_a_step_budget():
    f = gestalt.synth(1)
    a = gestalt.detect_shapes(f, steps=4000)
    b = gestalt.detect_shapes(f, steps=4000)
    assert len(a) >= 1 and [s["kind"] for s in a] == [s["kind"] for s in b]
    assert all(s["kind"] in ("cuboid", "cylinder", "cone", "sphere") for s in a)
    assert any("centroid" in s for s in a)
    with pytest.raises(gestalt.Error, match="budget_ms"):
        gestalt.detect_shapes(f, budget_ms=-1)
