"""Frames per second of the feature pipeline at 640 x 480 on one core.

Run: ``python benchmarks/bench_features.py [--repeats 200] [--width 640 --height 480]``.

One core: OpenCV is limited with ``cv2.setNumThreads(1)`` and the OpenMP / BLAS thread
pools through environment variables that must be set before numpy is imported (done at
the top of this script; when timing from elsewhere, export ``OMP_NUM_THREADS=1``
``OPENBLAS_NUM_THREADS=1`` ``MKL_NUM_THREADS=1`` before starting Python).

The synthetic frame is a textured colour image, a tilted noisy ground plane as depth image
and as point cloud (one point per pixel, 307 200 at 640 x 480, so the ``max_points``
thinning is exercised), a 1 s IMU window at 200 Hz and a 1 s odometry window at 50 Hz.
Printed: the median time of the full ``extract_frame_features`` call and its rate, and the
median time of each stage with its share of the sum of stages. The TRAL paper reports
20 Hz for feature extraction plus TRAL on an i5 2.5 GHz (Sec. V-E).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
from collections.abc import Callable  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from convexterrain import features  # noqa: E402
from convexterrain.features.colour import colour_features  # noqa: E402
from convexterrain.features.config import FeatureConfig  # noqa: E402
from convexterrain.features.hog import hog_features  # noqa: E402
from convexterrain.features.image import check_depth, check_rgb, depth_to_working_uint8, to_working  # noqa: E402
from convexterrain.features.lbp import lbp_histogram  # noqa: E402
from convexterrain.timing import median_time  # noqa: E402


def synthetic_frame(width: int, height: int, seed: int = 0) -> dict:
    """A deterministic frame with texture, depth holes, a rough tilted ground and vibration."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:height, 0:width]
    base = np.stack([90 + 40 * np.sin(xx / 7.0), 110 + 30 * np.cos(yy / 5.0), 70 + 20 * np.sin((xx + yy) / 11.0)], -1)
    rgb = np.clip(base + rng.normal(0, 25, base.shape), 0, 255).astype(np.uint8)
    depth = (0.8 + 3.0 * (1 - yy / height) + rng.normal(0, 0.01, (height, width))).astype(np.float32)
    depth[rng.random(depth.shape) < 0.05] = np.nan  # structured-light holes
    u = 0.4 + 2.4 * rng.random(width * height)
    v = -1.2 + 2.4 * rng.random(width * height)
    points = np.stack([u, v, 0.1 * u + rng.normal(0, 0.02, u.size)], axis=1)
    t_imu = np.arange(200) / 200.0
    accel = np.column_stack([np.sin(2 * np.pi * 12 * t_imu), np.zeros(200), 9.81 + rng.normal(0, 0.3, 200)])
    gyro = rng.normal(0, 0.05, (200, 3))
    t_odo = np.arange(50) / 50.0
    wheel = 1.0 + 0.05 * rng.standard_normal(50)
    body = 0.85 * wheel
    return {"rgb": rgb, "depth": depth, "points": points, "imu": (t_imu, accel, gyro), "odom": (t_odo, wheel, body)}



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()

    cv2.setNumThreads(1)
    cfg = FeatureConfig()
    f = synthetic_frame(args.width, args.height)
    rgb, depth = check_rgb(f["rgb"]), check_depth(f["depth"], f["rgb"].shape[:2])
    small = to_working(rgb, cfg)
    grey = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)
    d8 = depth_to_working_uint8(depth, cfg)

    stages: dict[str, Callable[[], object]] = {
        "resize rgb + grey": lambda: cv2.cvtColor(to_working(rgb, cfg), cv2.COLOR_RGB2GRAY),
        "depth -> working uint8": lambda: depth_to_working_uint8(depth, cfg),
        "hog_color": lambda: hog_features(small, cfg),
        "hog_depth": lambda: hog_features(d8, cfg),
        "color": lambda: colour_features(small, cfg),
        "lbp_color": lambda: lbp_histogram(grey, cfg.lbp_points, cfg.lbp_radius),
        "lbp_depth": lambda: lbp_histogram(d8, cfg.lbp_points, cfg.lbp_radius),
        "elevation+normal+variance": lambda: features.extract_geometry_features(f["points"], cfg),
        "imu": lambda: features.extract_imu_features(*f["imu"], config=cfg),
        "odometry": lambda: features.extract_odometry_features(*f["odom"], config=cfg),
    }

    full = median_time(lambda: features.extract_frame_features(f["rgb"], f["depth"], f["points"], f["imu"], f["odom"],
                                                               cfg), args.repeats, warmup=3)
    per = {name: median_time(fn, args.repeats, warmup=3) for name, fn in stages.items()}
    all_points = median_time(lambda: features.extract_geometry_features(f["points"], FeatureConfig(max_points=None)),
                             max(5, args.repeats // 10), warmup=3)
    total = sum(per.values())
    d = sum(features.modality_sizes(cfg).values())

    print(f"convexterrain feature pipeline, {args.width} x {args.height}, {len(f['points'])} points, d = {d}")
    print(f"{platform.processor() or platform.machine()}, numpy {np.__version__}, OpenCV {cv2.__version__}, "
          f"cv2 threads {cv2.getNumThreads()}, median of {args.repeats} runs")
    print(f"full extract_frame_features: {1e3 * full:7.2f} ms  -> {1.0 / full:6.1f} frames/s")
    print(f"{'stage':28s} {'ms':>7s} {'share':>6s}")
    for name, t in per.items():
        print(f"{name:28s} {1e3 * t:7.3f} {100 * t / total:5.1f}%")
    print(f"{'sum of stages':28s} {1e3 * total:7.3f}")
    print(f"(geometry without thinning, max_points=None: {1e3 * all_points:.3f} ms)")


if __name__ == "__main__":
    main()
