"""Decoding ROS messages into the arrays the feature pipeline takes.

Each decoder takes a message as deserialised by ``rosbags`` (ROS 1 and ROS 2 give the same
field names) and the topic it came from, and raises :class:`~convexterrain.DataError`
naming that topic for anything it cannot read faithfully: an unsupported image encoding, a
point cloud without float ``x, y, z`` fields, a data buffer shorter than its header says.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError

#: sensor_msgs/Image encodings accepted for colour, with the channel order to reach RGB.
COLOUR_ENCODINGS = {"rgb8": (3, (0, 1, 2)), "bgr8": (3, (2, 1, 0)), "rgba8": (4, (0, 1, 2)), "bgra8": (4, (2, 1, 0))}
#: sensor_msgs/Image encodings accepted for depth: dtype, and the factor to metres.
#: 16UC1 / mono16 is the millimetre convention of OpenNI / RealSense drivers (REP 118).
DEPTH_ENCODINGS = {"32FC1": (np.float32, 1.0), "64FC1": (np.float64, 1.0), "16UC1": (np.uint16, 1e-3),
                   "mono16": (np.uint16, 1e-3)}
#: sensor_msgs/PointField datatypes of the coordinates that are read.
_POINTFIELD = {7: np.float32, 8: np.float64}


def stamp_ns(msg: object) -> int:
    """``header.stamp`` of a message in integer nanoseconds."""
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def _pixels(msg: object, topic: str, dtype: np.dtype, channels: int) -> np.ndarray:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    row = w * channels * dt.itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if h < 1 or w < 1 or step < row or data.size < h * step:
        raise DataError(f"topic {topic}: image buffer of {data.size} bytes does not hold {h} rows of step {step} "
                        f"for a {w}-pixel-wide {msg.encoding} image")
    # Rows may be padded to `step` bytes: cut each row to its pixels before reinterpreting.
    rows = data[: h * step].reshape(h, step)[:, :row]
    return np.ascontiguousarray(rows).view(dt).reshape(h, w, channels).astype(dt.newbyteorder("="))


def image_to_rgb(msg: object, topic: str) -> np.ndarray:
    """A colour ``sensor_msgs/Image`` as (H, W, 3) uint8 RGB."""
    enc = str(msg.encoding)
    if enc not in COLOUR_ENCODINGS:
        raise DataError(f"topic {topic}: unsupported colour image encoding {enc!r} "
                        f"(supported: {', '.join(COLOUR_ENCODINGS)})")
    channels, order = COLOUR_ENCODINGS[enc]
    return np.ascontiguousarray(_pixels(msg, topic, np.uint8, channels)[:, :, list(order)])


def image_to_depth(msg: object, topic: str) -> np.ndarray:
    """A depth ``sensor_msgs/Image`` as (H, W) float32 metres; 0 (no return) stays 0, an invalid pixel."""
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        raise DataError(f"topic {topic}: unsupported depth image encoding {enc!r} "
                        f"(supported: {', '.join(DEPTH_ENCODINGS)})")
    dtype, scale = DEPTH_ENCODINGS[enc]
    px = _pixels(msg, topic, dtype, 1)[:, :, 0]
    return (px * scale).astype(np.float32) if scale != 1.0 else px.astype(np.float32)


def cloud_to_points(msg: object, topic: str) -> np.ndarray:
    """A ``sensor_msgs/PointCloud2`` as (N, 3) float32 x, y, z; non-finite points are dropped.

    The cloud is taken to be in the robot frame (x forward, y left, z up), as the feature
    pipeline expects; no TF transform is applied (the frame id is recorded in the dataset's meta).
    """
    fields = {f.name: f for f in msg.fields}
    missing = [a for a in "xyz" if a not in fields]
    if missing:
        raise DataError(f"topic {topic}: point cloud has no field(s) {', '.join(missing)} "
                        f"(fields: {', '.join(fields) or 'none'})")
    for a in "xyz":
        if int(fields[a].datatype) not in _POINTFIELD:
            raise DataError(f"topic {topic}: point field {a} has datatype {int(fields[a].datatype)}; only FLOAT32 (7) "
                            "and FLOAT64 (8) are supported")
    n = int(msg.width) * int(msg.height)
    step = int(msg.point_step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if n == 0:
        return np.zeros((0, 3), dtype=np.float32)
    if int(msg.height) > 1 and int(msg.row_step) != int(msg.width) * step:
        raise DataError(f"topic {topic}: organised cloud with padded rows (row_step {msg.row_step} != width x "
                        f"point_step) is not supported")
    if data.size < n * step:
        raise DataError(f"topic {topic}: cloud buffer of {data.size} bytes is shorter than {n} points of "
                        f"{step} bytes")
    order = ">" if msg.is_bigendian else "<"
    dtype = np.dtype({"names": list("xyz"),
                      "formats": [np.dtype(_POINTFIELD[int(fields[a].datatype)]).newbyteorder(order) for a in "xyz"],
                      "offsets": [int(fields[a].offset) for a in "xyz"], "itemsize": step})
    rec = np.frombuffer(data[: n * step].tobytes(), dtype=dtype, count=n)
    pts = np.column_stack([rec[a].astype(np.float32) for a in "xyz"])
    return pts[np.all(np.isfinite(pts), axis=1)]


def imu_sample(msg: object) -> tuple[float, float, float, float, float, float]:
    """Linear acceleration (m/s²) and angular velocity (rad/s) of a ``sensor_msgs/Imu``."""
    a, g = msg.linear_acceleration, msg.angular_velocity
    return (a.x, a.y, a.z, g.x, g.y, g.z)


def odometry_speed(msg: object) -> float:
    """Forward speed ``twist.twist.linear.x`` (m/s, child frame) of a ``nav_msgs/Odometry``."""
    return float(msg.twist.twist.linear.x)


def twist_command(msg: object) -> tuple[float, float]:
    """Linear (m/s) and angular (rad/s) velocity of a ``geometry_msgs/Twist`` or ``TwistStamped``."""
    tw = msg.twist if hasattr(msg, "twist") else msg
    return (float(tw.linear.x), float(tw.angular.z))
