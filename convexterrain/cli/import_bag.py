"""``convexterrain import-bag BAG --labels LABELS.csv --out DATASET.npz``: a ROS bag to a dataset."""

from __future__ import annotations

import argparse
import json


def _cmd_import_bag(args: argparse.Namespace) -> int:
    from ..ingest import Topics, import_bag

    topics = Topics(rgb=args.rgb, depth=args.depth, imu=args.imu, odom=args.odom, vo=args.vo, cmd=args.cmd,
                    cloud=args.cloud)
    ds = import_bag(args.bag, args.labels, topics, stride=args.stride, sync_tol=args.sync_tol,
                    progress=not args.quiet)
    path = ds.save(args.out)
    if args.json:
        print(json.dumps({"out": str(path), "n": ds.n_samples, "d": ds.X.shape[1],
                          "terrains": list(ds.terrain_names), "modalities": dict(ds.modalities),
                          "absent_topics": ds.meta["absent_topics"], "skipped_frames": ds.meta["skipped_frames"]},
                         indent=2))
    else:
        print(f"wrote {path}: {ds!r}")
    return 0


def register(sub) -> None:
    from ..ingest.rosbag import Topics

    d = Topics()
    p = sub.add_parser(
        "import-bag", help="turn a ROS 1 .bag or ROS 2 bag folder into a dataset",
        description="Read a ROS 1 .bag file or a ROS 2 bag folder (pure Python, no ROS install), cut it into the\n"
                    "terrain segments of LABELS.csv (columns start,end,terrain; seconds on the bag's clock) and\n"
                    "write one feature row per colour frame, with the command interpolated at its stamp as Y.\n"
                    "Colour, IMU and commands are required; a missing depth, cloud or odometry topic leaves\n"
                    "its modalities out with a warning.",
        epilog="examples:\n"
               "  convexterrain simulate --out sim.npz --runs 1 --width 96 --height 72 --bag sim.bag\n"
               "  convexterrain import-bag sim.bag --labels sim.labels.csv --out imported.npz\n"
               "  convexterrain import-bag run_2024_05_01/ --labels labels.csv --out d.npz --rgb /zed/left/image")
    p.add_argument("bag", help="a ROS 1 .bag file or a ROS 2 bag folder")
    p.add_argument("--labels", required=True, help="LABELS.csv with columns start,end,terrain")
    p.add_argument("--out", required=True, help="output dataset .npz")
    p.add_argument("--rgb", default=d.rgb, help=f"colour sensor_msgs/Image (default {d.rgb})")
    p.add_argument("--depth", default=d.depth, help=f"depth sensor_msgs/Image (default {d.depth})")
    p.add_argument("--imu", default=d.imu, help=f"sensor_msgs/Imu (default {d.imu})")
    p.add_argument("--odom", default=d.odom, help=f"wheel odometry, nav_msgs/Odometry (default {d.odom})")
    p.add_argument("--vo", default=d.vo, help=f"body-speed (visual) odometry, nav_msgs/Odometry (default {d.vo})")
    p.add_argument("--cmd", default=d.cmd, help=f"demonstrations, geometry_msgs/Twist(Stamped) (default {d.cmd})")
    p.add_argument("--cloud", default=d.cloud, help=f"sensor_msgs/PointCloud2 in the robot frame (default {d.cloud})")
    p.add_argument("--stride", type=int, default=1, help="keep every N-th usable colour frame (default 1)")
    p.add_argument("--sync-tol", type=float, default=0.02,
                   help="seconds within which depth and cloud are matched to a colour frame (default 0.02)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_import_bag)
