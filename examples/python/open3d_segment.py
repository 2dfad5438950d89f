#!/usr/bin/env python3
"""Open3D in, Open3D out: an RGB-D image pair read by Open3D is segmented by gestalt and written
back as an Open3D point cloud coloured by object.

    PYTHONPATH=build/python python3 examples/python/open3d_segment.py \\
        ../shared/data/tum-sample/TUM_color.png ../shared/data/tum-sample/TUM_depth.png out.ply

The depth image is TUM's (value / 5000 = metres); the intrinsics are TUM's ROS defaults.
"""
import sys

import numpy as np
import open3d as o3d

import gestalt


def organized_points(depth_m, K):
    """H x W x 3 float32 camera-frame points of a depth image in metres (NaN where it is 0)."""
    h, w = depth_m.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    z = np.where(depth_m > 0, depth_m, np.nan).astype(np.float32)
    return np.dstack(((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z)).astype(np.float32)


def main(color_path, depth_path, out_path):
    rgbd = o3d.geometry.RGBDImage.create_from_tum_format(
        o3d.io.read_image(color_path), o3d.io.read_image(depth_path), convert_rgb_to_intensity=False)
    color = np.asarray(rgbd.color)                       # H x W x 3 uint8
    depth = np.asarray(rgbd.depth)                       # H x W float32 metres (Open3D applied the 5000)
    K = gestalt.Intrinsics(525.0, 525.0, 319.5, 239.5)
    frame = gestalt.Frame(organized_points(depth, K), color, K)   # views both arrays
    result = gestalt.Segmenter.from_model().segment(frame)
    labels = result["labels"]
    print(f"{len(result['objects'])} objects, support plane {'found' if result['has_support'] else 'not found'}, "
          f"{result['timings_ms']['total']:.1f} ms")

    # Coloured cloud: each object one colour, the rest grey.
    valid = np.isfinite(frame.points()[..., 2])
    rng = np.random.default_rng(1)
    palette = np.vstack(([0.6, 0.6, 0.6], rng.uniform(0.2, 1.0, (max(int(labels.max()), 1), 3))))
    cloud = o3d.geometry.PointCloud()
    cloud.points = o3d.utility.Vector3dVector(frame.points()[valid].astype(np.float64))
    cloud.colors = o3d.utility.Vector3dVector(palette[labels[valid]])
    o3d.io.write_point_cloud(out_path, cloud)
    print(f"{out_path}: {len(cloud.points)} points, {int(labels.max())} objects coloured")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
