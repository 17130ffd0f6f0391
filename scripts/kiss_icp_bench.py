#!/usr/bin/env python3
"""Runs KISS-ICP on sweeps dumped by bench_odometry and prints BENCH lines.

usage: kiss_icp_bench.py SWEEPS TRUTH.tum PREFIX SENSOR_Z
SWEEPS: per sweep uint32 n, float64 stamp, then n x (float32 x, y, z, t).
TRUTH.tum: base_link poses in the frame the error is measured in.
SENSOR_Z: height of the sensor above base_link (the mount is a pure offset).
"""
import struct
import sys
import time

import numpy as np
from kiss_icp.config import load_config
from kiss_icp.kiss_icp import KissICP


def read_sweeps(path):
    with open(path, "rb") as f:
        data = f.read()
    pos = 0
    while pos < len(data):
        n, stamp = struct.unpack_from("<Id", data, pos)
        pos += 12
        pts = np.frombuffer(data, dtype="<f4", count=4 * n, offset=pos).reshape(n, 4)
        pos += 16 * n
        yield stamp, pts[:, :3].astype(np.float64), pts[:, 3].astype(np.float64)


def read_tum(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    return np.array([[float(v) for v in r[:4]] for r in rows])


def ate(est, ref):
    # Umeyama without scale: R, t minimising |R est + t - ref|.
    mu_e, mu_r = est.mean(0), ref.mean(0)
    cov = (ref - mu_r).T @ (est - mu_e) / len(est)
    u, _, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    t = mu_r - r @ mu_e
    err = np.linalg.norm((r @ est.T).T + t - ref, axis=1)
    return float(np.sqrt((err ** 2).mean())), float(np.linalg.norm(np.diff(ref, axis=0), axis=1).sum())


def main():
    sweeps, truth_path, prefix, sensor_z = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    config = load_config(None)
    config.data.max_range = 80.0
    config.data.min_range = 0.55
    config.mapping.voxel_size = 0.8
    config.registration.max_num_threads = 1
    odom = KissICP(config=config)
    stamps, positions, times = [], [], []
    for stamp, xyz, t in read_sweeps(sweeps):
        t0 = time.process_time()
        odom.register_frame(xyz, t)
        times.append(time.process_time() - t0)
        pose = odom.last_pose  # sensor pose in the first sensor frame
        base = pose[:3, 3] - pose[:3, :3] @ np.array([0.0, 0.0, sensor_z])
        stamps.append(stamp)
        positions.append(base)
    truth = read_tum(truth_path)
    ref = np.stack([np.interp(stamps, truth[:, 0], truth[:, k]) for k in (1, 2, 3)], axis=1)
    rmse, length = ate(np.array(positions), ref)
    times = np.array(times) * 1e3
    print("BENCH %skiss_icp.ate_rmse %.6g m" % (prefix, rmse))
    print("BENCH %skiss_icp.ate_percent %.6g %%" % (prefix, 100.0 * rmse / max(length, 1e-9)))
    print("BENCH %skiss_icp.median_ms %.6g ms" % (prefix, np.median(times)))
    print("BENCH %skiss_icp.p95_ms %.6g ms" % (prefix, np.percentile(times, 95)))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
