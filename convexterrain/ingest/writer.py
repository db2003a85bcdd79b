"""Simulated runs written as ROS bags, with their ``LABELS.csv``.

Used to try :func:`~convexterrain.ingest.import_bag` without a robot, and by the tests to
check that a bag written from simulated runs imports to the same dataset as the direct
pipeline. Runs are laid end to end on the bag's clock, ``gap`` seconds apart, starting at
``start_ns``; each run is one labelled segment. Messages carry the topics and types that
:mod:`.rosbag` reads (rgb8 colour, 32FC1 or 16UC1 depth, float32 xyz clouds, Imu, wheel and
visual odometry, Twist or TwistStamped commands), written with ``rosbags``' own writers.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..errors import DataError
from .labels import Segment
from .rosbag import Topics

_NS = 1_000_000_000


class _Messages:
    """Builds ROS messages of one type store (ROS 1 Noetic or ROS 2 Humble)."""

    def __init__(self, ros: int):
        from rosbags.typesys import Stores, get_typestore

        self.store = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
        self.t = self.store.types
        self.ros = ros

    def header(self, ns: int, frame: str):
        stamp = self.t["builtin_interfaces/msg/Time"](sec=ns // _NS, nanosec=ns % _NS)
        if self.ros == 1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vector(self, x: float, y: float, z: float):
        return self.t["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def image(self, ns: int, pixels: np.ndarray, encoding: str, frame: str = "camera"):
        h, w = pixels.shape[:2]
        data = np.ascontiguousarray(pixels).view(np.uint8).reshape(-1)
        return self.t["sensor_msgs/msg/Image"](header=self.header(ns, frame), height=h, width=w, encoding=encoding,
                                               is_bigendian=0, step=data.size // h, data=data)

    def cloud(self, ns: int, points: np.ndarray, frame: str = "base_link"):
        field = self.t["sensor_msgs/msg/PointField"]
        pts = np.ascontiguousarray(points, dtype=np.float32)
        fields = [field(name=a, offset=4 * k, datatype=field.FLOAT32, count=1) for k, a in enumerate("xyz")]
        return self.t["sensor_msgs/msg/PointCloud2"](
            header=self.header(ns, frame), height=1, width=pts.shape[0], fields=fields, is_bigendian=False,
            point_step=12, row_step=12 * pts.shape[0], data=pts.view(np.uint8).reshape(-1), is_dense=True)

    def imu(self, ns: int, accel: np.ndarray, gyro: np.ndarray):
        q = self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
        unknown = np.zeros(9)
        unknown[0] = -1.0  # REP 145: no orientation estimate
        return self.t["sensor_msgs/msg/Imu"](
            header=self.header(ns, "imu"), orientation=q, orientation_covariance=unknown,
            angular_velocity=self.vector(*gyro), angular_velocity_covariance=np.zeros(9),
            linear_acceleration=self.vector(*accel), linear_acceleration_covariance=np.zeros(9))

    def odometry(self, ns: int, speed: float):
        t = self.t
        pose = t["geometry_msgs/msg/PoseWithCovariance"](
            pose=t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                             orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36))
        twist = t["geometry_msgs/msg/TwistWithCovariance"](twist=self.twist(speed, 0.0), covariance=np.zeros(36))
        return t["nav_msgs/msg/Odometry"](header=self.header(ns, "odom"), child_frame_id="base_link", pose=pose,
                                          twist=twist)

    def twist(self, v: float, w: float):
        return self.t["geometry_msgs/msg/Twist"](linear=self.vector(v, 0, 0), angular=self.vector(0, 0, w))

    def twist_stamped(self, ns: int, v: float, w: float):
        return self.t["geometry_msgs/msg/TwistStamped"](header=self.header(ns, "base_link"), twist=self.twist(v, w))

    def serialize(self, msg, msgtype: str) -> bytes:
        ser = self.store.serialize_ros1 if self.ros == 1 else self.store.serialize_cdr
        return bytes(ser(msg, msgtype))


def write_runs_bag(path: str | os.PathLike, runs: Iterable[tuple[object, np.ndarray]], *, ros: int = 1,
                   topics: Topics | None = None, start_ns: int = 1_700_000_000 * _NS, gap: float = 1.0,
                   depth_encoding: str = "32FC1", cmd_stamped: bool = False,
                   omit: Iterable[str] = ()) -> list[Segment]:
    """Write simulated runs to a ROS 1 ``.bag`` (``ros=1``) or a ROS 2 bag folder (``ros=2``).

    Parameters
    ----------
    path : the bag file or folder to create (must not exist).
    runs : ``(run, keep)`` pairs: a :class:`convexterrain.sim.run.Run` and the frame indices
        whose colour, depth and cloud are written (all proprioception is written).
    ros : 1 or 2.
    topics : topic names (:class:`~convexterrain.ingest.rosbag.Topics`).
    start_ns, gap : where the first run starts on the bag clock, and the pause between runs.
    depth_encoding : ``"32FC1"`` (metres) or ``"16UC1"`` (millimetres, rounded).
    cmd_stamped : commands as ``TwistStamped`` instead of ``Twist``.
    omit : stream keys (``"depth"``, ``"cloud"``, ``"odom"``, ``"vo"``, ...) not to write.

    Returns
    -------
    list of Segment
        One per run, ``[start, start + duration + gap / 2)`` in bag-clock seconds; write them
        with :func:`~convexterrain.ingest.labels.write_labels`.
    """
    if ros not in (1, 2):
        raise DataError(f"ros must be 1 or 2, got {ros!r}")
    if depth_encoding not in ("32FC1", "16UC1"):
        raise DataError(f"depth_encoding must be '32FC1' or '16UC1', got {depth_encoding!r}")
    path = Path(path)
    if path.exists():
        raise DataError(f"{path} exists already; a bag is never overwritten")
    mk = _Messages(ros)
    names = asdict(Topics() if topics is None else topics)
    types = {"rgb": "sensor_msgs/msg/Image", "depth": "sensor_msgs/msg/Image", "cloud": "sensor_msgs/msg/PointCloud2",
             "imu": "sensor_msgs/msg/Imu", "odom": "nav_msgs/msg/Odometry", "vo": "nav_msgs/msg/Odometry",
             "cmd": "geometry_msgs/msg/TwistStamped" if cmd_stamped else "geometry_msgs/msg/Twist"}
    keys = [k for k in types if k not in set(omit)]
    if ros == 1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=Writer.VERSION_LATEST)
    segments = []
    with writer:
        conns = {k: writer.add_connection(names[k], types[k], typestore=mk.store) for k in keys}

        def put(key: str, ns: int, msg) -> None:
            if key in conns:
                writer.write(conns[key], ns, mk.serialize(msg, types[key]))

        offset_ns = start_ns
        for run, keep in runs:
            def at(t: float, base: int = offset_ns) -> int:
                return base + int(round(float(t) * _NS))

            t_imu, imu = run.streams["imu"]
            for t, row in zip(t_imu, imu):
                put("imu", at(t), mk.imu(at(t), row[:3], row[3:]))
            t_od, od = run.streams["odometry"]
            wheel = od[:, :2].mean(axis=1)  # the encoders' mean, as the simulated dataset's features use
            for t, w, b in zip(t_od, wheel, od[:, 2]):
                put("odom", at(t), mk.odometry(at(t), w))
                put("vo", at(t), mk.odometry(at(t), b))
            t_cmd, cmd = run.streams["command"]
            for t, (v, w) in zip(t_cmd, cmd):
                put("cmd", at(t), mk.twist_stamped(at(t), v, w) if cmd_stamped else mk.twist(v, w))
            for i in np.asarray(keep, dtype=np.int64):
                fr = run.render(int(i))
                ns = at(run.frame_times[i])
                put("rgb", ns, mk.image(ns, fr.rgb, "rgb8"))
                if depth_encoding == "32FC1":
                    depth = fr.depth.astype(np.float32)
                else:
                    depth = np.clip(np.round(fr.depth * 1000.0), 0, 65535).astype(np.uint16)
                put("depth", ns, mk.image(ns, depth, depth_encoding))
                put("cloud", ns, mk.cloud(ns, fr.points))
            start = offset_ns / _NS
            segments.append(Segment(start, start + run.duration + gap / 2, run.terrain))
            offset_ns = at(run.duration + gap)
    return segments
