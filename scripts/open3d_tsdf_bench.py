#!/usr/bin/env python3
"""Integrates sweeps dumped by bench_tsdf with Open3D's VoxelBlockGrid (CPU) and
prints BENCH lines comparable with ours.

usage: open3d_tsdf_bench.py SWEEPS TRUTH.ply SEEN.ply PREFIX VOXEL

SWEEPS: per sweep uint32 n, 16 float64 (hull_T_sensor at the stamp, row-major),
        then n x 3 float32 points in the sensor frame, deskewed to the stamp.
TRUTH.ply: the true structure (mesh). SEEN.ply: samples of the structure surface
the LiDAR saw. The VoxelBlockGrid takes pinhole depth images, so each sweep is
projected into four virtual cameras (90 degrees each) around the sensor.
"""
import struct
import sys
import time

import numpy as np
import open3d as o3d
import open3d.core as o3c

# 90 degrees across 768 columns, 0.17 degrees per row: three pixels per LiDAR
# column and beam. Open3D reads the depth of a voxel from the pixel it projects
# to, so a return is used along its pixel's centre ray; at one pixel per column
# that shift blurs the surface (0.09 m mean error here), at three it costs
# coverage (views leave more voxels on empty pixels).
WIDTH, HEIGHT = 768, 216
FX, FY = 384.0, 330.0
CX, CY = (WIDTH - 1) / 2.0, (HEIGHT - 1) / 2.0
INTRINSIC = o3c.Tensor(np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]], dtype=np.float64))
MAX_RANGE = 50.0
TRUNCATION_VOXELS = 3.5


def read_sweeps(path):
    with open(path, "rb") as f:
        data = f.read()
    pos = 0
    while pos < len(data):
        (n,) = struct.unpack_from("<I", data, pos)
        pos += 4
        pose = np.frombuffer(data, dtype="<f8", count=16, offset=pos).reshape(4, 4)
        pos += 128
        pts = np.frombuffer(data, dtype="<f4", count=3 * n, offset=pos).reshape(n, 3)
        pos += 12 * n
        yield pose, pts


def camera_rotations():
    # sensor_R_camera for cameras looking along +x, +y, -x, -y (optical: z forward,
    # x right, y down).
    out = []
    for yaw in (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi):
        z = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        x = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
        y = np.array([0.0, 0.0, -1.0])
        out.append(np.stack([x, y, z], axis=1))
    return out


def depth_image(points_cam):
    z = points_cam[:, 2]
    keep = z > 0.05
    p = points_cam[keep]
    z = z[keep]
    u = np.round(FX * p[:, 0] / z + CX).astype(np.int64)
    v = np.round(FY * p[:, 1] / z + CY).astype(np.int64)
    inside = (u >= 0) & (u < WIDTH) & (v >= 0) & (v < HEIGHT)
    u, v, z = u[inside], v[inside], z[inside]
    depth = np.full((HEIGHT, WIDTH), np.inf, dtype=np.float32)
    np.minimum.at(depth, (v, u), z.astype(np.float32))
    depth[~np.isfinite(depth)] = 0.0
    return depth


def main():
    sweeps_path, truth_path, seen_path, prefix, voxel = sys.argv[1:6]
    voxel = float(voxel)
    device = o3c.Device("CPU:0")
    vbg = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight"),
        attr_dtypes=(o3c.float32, o3c.float32),
        attr_channels=((1), (1)),
        voxel_size=voxel,
        block_resolution=16,
        block_count=20000,
        device=device,
    )
    rotations = camera_rotations()
    times = []
    skipped_views = 0
    for hull_T_sensor, pts in read_sweeps(sweeps_path):
        t0 = time.perf_counter()
        for sensor_R_cam in rotations:
            depth = depth_image(pts.astype(np.float64) @ sensor_R_cam)
            if not depth.any():
                continue
            hull_T_cam = hull_T_sensor.copy()
            hull_T_cam[:3, :3] = hull_T_sensor[:3, :3] @ sensor_R_cam
            extrinsic = o3c.Tensor(np.linalg.inv(hull_T_cam))
            image = o3d.t.geometry.Image(o3c.Tensor(depth))
            try:
                blocks = vbg.compute_unique_block_coordinates(
                    image, INTRINSIC, extrinsic, 1.0, MAX_RANGE, TRUNCATION_VOXELS)
            except RuntimeError:  # no block touched (nothing in this view's range)
                skipped_views += 1
                continue
            vbg.integrate(blocks, image, INTRINSIC, extrinsic, 1.0, MAX_RANGE,
                          TRUNCATION_VOXELS)
        times.append(1000.0 * (time.perf_counter() - t0))
    mesh = vbg.extract_triangle_mesh()
    vertices = mesh.vertex.positions.numpy().astype(np.float32)

    truth = o3d.t.geometry.TriangleMesh.from_legacy(o3d.io.read_triangle_mesh(truth_path))
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(truth)
    d = scene.compute_distance(o3c.Tensor(vertices)).numpy()
    d = d[d <= 0.5]

    seen = np.asarray(o3d.io.read_point_cloud(seen_path).points, dtype=np.float32)
    model = o3d.t.geometry.RaycastingScene()
    coverage = 0.0
    if len(mesh.triangle.indices) > 0 and len(seen) > 0:
        model.add_triangles(mesh)
        to_mesh = model.compute_distance(o3c.Tensor(seen)).numpy()
        coverage = float(np.mean(to_mesh <= voxel))

    def bench(name, value, unit):
        print(f"BENCH {prefix}{name} {value:.6g} {unit}")

    bench("sweeps_integrated", len(times), "sweeps")
    bench("views_without_blocks", skipped_views, "views")
    bench("median_ms", float(np.median(times)) if times else 0.0, "ms")
    bench("p95_ms", float(np.percentile(times, 95)) if times else 0.0, "ms")
    bench("mesh_triangles", len(mesh.triangle.indices), "triangles")
    bench("mesh_vertices_on_structure", len(d), "vertices")
    bench("mesh_mean_distance", float(d.mean()) if len(d) else 0.0, "m")
    bench("mesh_p95_distance", float(np.percentile(d, 95)) if len(d) else 0.0, "m")
    bench("coverage", coverage, "fraction")


if __name__ == "__main__":
    main()
