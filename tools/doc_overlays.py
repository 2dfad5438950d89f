#!/usr/bin/env python3
"""Regenerates docs/images/overlay_*.png: gestalt segment's overlays of the frames without ground
truth (pcl-samples, tum-sample), at half size, and prints what each frame gave (support plane,
objects) for docs/robustness.md.
    python3 tools/doc_overlays.py [GESTALT=build/tools/gestalt] [DATA=../shared/data]"""
import json, os, struct, subprocess, sys, tempfile, zlib

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
gestalt = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "build/tools/gestalt")
data = sys.argv[2] if len(sys.argv) > 2 else os.path.join(root, "../shared/data")
frames = [
    ("pcl_kinect", [os.path.join(data, "pcl-samples/frame_20121214T142255.814212.pcd")]),
    ("pcl_milk", [os.path.join(data, "pcl-samples/milk_cartoon_all_small_clorox.pcd")]),
    ("pcl_stereo_mug", [os.path.join(data, "pcl-samples/table_scene_mug_stereo_textured.pcd")]),
    ("tum_desk", [os.path.join(data, "tum-sample/TUM_color.png"), "--depth", os.path.join(data, "tum-sample/TUM_depth.png"),
                  "--fx", "525", "--fy", "525", "--cx", "319.5", "--cy", "239.5", "--depth-scale", "5000"]),
]


def read_png_rgb(path):
    """An 8-bit RGB, non-interlaced PNG (what gestalt writes) as (width, height, rows of bytes)."""
    raw = open(path, "rb").read()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w = 8, b"", 0
    while pos < len(raw):
        n, kind = struct.unpack(">I4s", raw[pos:pos + 8])
        body = raw[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype == 2, "expected 8-bit RGB"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    data, stride, rows, prev = zlib.decompress(idat), 3 * w, [], bytearray(3 * w)
    for y in range(h):
        f, line = data[y * (stride + 1)], bytearray(data[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - 3] if i >= 3 else 0
            b, c = prev[i], prev[i - 3] if i >= 3 else 0
            if f == 1: line[i] = (line[i] + a) & 255
            elif f == 2: line[i] = (line[i] + b) & 255
            elif f == 3: line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, rows


def write_half_png(path, w, h, rows):
    """2 × 2 box-averaged, written with zlib at level 9 and no row filters."""
    w2, h2 = w // 2, h // 2
    out = bytearray()
    for y in range(h2):
        out.append(0)
        r0, r1 = rows[2 * y], rows[2 * y + 1]
        for x in range(w2):
            for ch in range(3):
                i, j = 6 * x + ch, 6 * x + 3 + ch
                out.append((r0[i] + r0[j] + r1[i] + r1[j] + 2) // 4)
    chunk = lambda k, b: struct.pack(">I", len(b)) + k + b + struct.pack(">I", zlib.crc32(k + b) & 0xffffffff)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w2, h2, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(out), 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)


with tempfile.TemporaryDirectory() as tmp:
    for name, args in frames:
        if not os.path.exists(args[0]):
            print(f"{name}: {args[0]} not found, skipped")
            continue
        subprocess.run([gestalt, "segment", *args, "--out", tmp], check=True, stdout=subprocess.DEVNULL)
        stem = os.path.splitext(os.path.basename(args[0]))[0]
        report = json.load(open(os.path.join(tmp, stem + "_objects.json")))
        w, h, rows = read_png_rgb(os.path.join(tmp, stem + "_overlay.png"))
        out = os.path.join(root, "docs/images", f"overlay_{name}.png")
        write_half_png(out, w, h, rows)
        support = report["support"]
        print(f"{name}: {w} x {h}, support plane {'found' if support.get('found') else 'NOT found'}, "
              f"{len(report['objects'])} objects, {report['ms']['total']:.1f} ms -> {os.path.relpath(out, root)} ({os.path.getsize(out)} B)")
