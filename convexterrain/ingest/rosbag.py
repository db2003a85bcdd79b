"""ROS 1 ``.bag`` files and ROS 2 bag folders to a :class:`~convexterrain.TerrainDataset`.

Read with the pure-Python ``rosbags`` library (no ROS install). A bag becomes rows exactly as
a simulated run does (:func:`convexterrain.features.frames.frame_features`, the path
:mod:`convexterrain.repro` uses): one row per colour frame, the IMU and odometry samples of
the ``WINDOW_S`` seconds before it (resampled by the extractors), and as Y the command
stream linearly interpolated at the frame's stamp (:func:`convexterrain.timeseries.resample_linear`,
TRAL paper Sec. V-A).

Topics and what is read from them:

========  ==========================  ==================================================
option    message type                used as
========  ==========================  ==================================================
rgb       sensor_msgs/Image           colour image (rgb8, bgr8, rgba8, bgra8); required
depth     sensor_msgs/Image           registered depth (32FC1 / 64FC1 metres, 16UC1 / mono16 mm)
cloud     sensor_msgs/PointCloud2     point cloud in the robot frame (x forward, y left, z up)
imu       sensor_msgs/Imu             linear acceleration, angular velocity; required
odom      nav_msgs/Odometry           wheel-encoder speed, ``twist.twist.linear.x``
vo        nav_msgs/Odometry           body speed from an independent estimate (visual odometry)
cmd       geometry_msgs/Twist(Stamped)  demonstrations: ``linear.x``, ``angular.z``; required
========  ==========================  ==================================================

Choices the bag formats leave open, made here:

* Time is the ``header.stamp`` of each message (when it was measured), except for a plain
  ``Twist``, which has no header and is timed by the bag's receive time.
* A depth image or cloud belongs to the colour frame with the nearest stamp within
  ``sync_tol`` seconds; a colour frame without one is skipped (counted in ``meta``).
* Slip needs both speeds, so the ``odometry`` modality needs both ``odom`` and ``vo``; the
  body speed is interpolated at the wheel-odometry stamps.
* A frame is used when it lies in a labelled segment ``[start, end)`` and at least
  ``WINDOW_S`` after the segment's start (so its window holds only that segment's data),
  like the simulator's usable frames.
* Stamps within a topic must be strictly increasing: a duplicate or out-of-order stamp is a
  recording fault, refused with the topic's name rather than silently reordered.

An absent optional topic (depth, cloud, odom / vo) leaves its modalities out, with a warning.
"""

from __future__ import annotations

import os
import struct
import sys
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .. import __version__
from ..data import TerrainDataset
from ..errors import DataError
from ..features import FeatureConfig
from ..features.config import resolve
from ..features.frames import CLOUD_MODALITIES, DEPTH_MODALITIES, ODOMETRY_MODALITIES, WINDOW_S, frame_features
from ..timeseries import check_timestamps, resample_linear
from . import messages as m
from .labels import Segment, read_labels

CONTROL_NAMES = ("linear_velocity", "angular_velocity")  # Twist linear.x, angular.z

EXPECTED_TYPES = {
    "rgb": ("sensor_msgs/msg/Image",),
    "depth": ("sensor_msgs/msg/Image",),
    "cloud": ("sensor_msgs/msg/PointCloud2",),
    "imu": ("sensor_msgs/msg/Imu",),
    "odom": ("nav_msgs/msg/Odometry",),
    "vo": ("nav_msgs/msg/Odometry",),
    "cmd": ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped"),
}
REQUIRED = ("rgb", "imu", "cmd")


@dataclass(frozen=True)
class Topics:
    """Topic names of the streams (defaults: the usual driver names)."""

    rgb: str = "/camera/color/image_raw"
    depth: str = "/camera/depth/image_raw"
    imu: str = "/imu/data"
    odom: str = "/odom"
    vo: str = "/vo"
    cmd: str = "/cmd_vel"
    cloud: str = "/points"


def _open(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not path.exists():
        raise DataError(f"no bag at {path}")
    # Bags that carry no message definitions (some ROS 2 bags) are read with the Humble types.
    reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
    try:
        reader.open()
    except Exception as exc:  # rosbags raises several unrelated types (reader, storage, yaml) for a bad file
        raise DataError(f"{path} is not a readable ROS 1 bag or ROS 2 bag folder: {exc}") from None
    return reader


def _connections(reader, topics: Topics) -> tuple[dict, list[str]]:
    """The connection of each stream present in the bag; a warning for each optional one absent."""
    found, absent = {}, []
    available = sorted({c.topic for c in reader.connections})
    for key, topic in asdict(topics).items():
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            if key in REQUIRED:
                raise DataError(f"required topic {topic} ({key}) is not in the bag; topics: {', '.join(available)}")
            absent.append(key)
            continue
        types = {c.msgtype for c in conns}
        if not types <= set(EXPECTED_TYPES[key]):
            raise DataError(f"topic {topic} ({key}) has type {', '.join(sorted(types))}; expected "
                            f"{' or '.join(EXPECTED_TYPES[key])}")
        found[key] = conns
    return found, absent


def _read_stream(reader, conns, topic: str, decode) -> tuple[np.ndarray, np.ndarray]:
    """All messages of a topic as integer-ns stamps and decoded rows, in recorded order."""
    stamps, rows = [], []
    for conn, t_log, raw in reader.messages(connections=conns):
        msg = reader.deserialize(raw, conn.msgtype)
        stamps.append(m.stamp_ns(msg) if hasattr(msg, "header") else int(t_log))  # Twist: receive time
        rows.append(decode(msg))
    if not stamps:
        raise DataError(f"topic {topic} has no messages")
    return np.asarray(stamps, dtype=np.int64), np.asarray(rows, dtype=np.float64).reshape(len(rows), -1)


def _check_order(stamps_ns: np.ndarray, topic: str) -> None:
    # Not timeseries.check_timestamps: that works on float seconds, whose spacing at epoch-scale
    # stamps (~1.7e9 s) is ~2e-7 s, so nanosecond duplicates or inversions would be lost.
    d = np.diff(stamps_ns)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        kind = "duplicate" if d[i] == 0 else "out-of-order"
        raise DataError(f"topic {topic}: {kind} header stamps at messages {i} and {i + 1} "
                        f"({stamps_ns[i] * 1e-9:.9f} s, {stamps_ns[i + 1] * 1e-9:.9f} s)")


def _nearest(src: np.ndarray, targets: np.ndarray, tol_ns: int) -> np.ndarray:
    """Index into ``src`` (sorted) of the stamp nearest each target, -1 when none is within ``tol_ns``."""
    j = np.clip(np.searchsorted(src, targets), 1, max(1, src.size - 1))
    lo = np.clip(j - 1, 0, src.size - 1)
    hi = np.clip(j, 0, src.size - 1)
    pick = np.where(np.abs(src[hi] - targets) < np.abs(src[lo] - targets), hi, lo)
    return np.where(np.abs(src[pick] - targets) <= tol_ns, pick, -1)


def import_bag(path: str | os.PathLike, labels: str | os.PathLike | Sequence[Segment],
               topics: Topics | None = None, *, stride: int = 1, sync_tol: float = 0.02,
               config: FeatureConfig | None = None,
               progress: bool = False) -> TerrainDataset:
    """Build a dataset from a ROS 1 ``.bag`` or a ROS 2 bag folder (see the module docstring).

    Parameters
    ----------
    path : the bag file (ROS 1) or folder (ROS 2).
    labels : a ``LABELS.csv`` path (:mod:`.labels`) or its segments.
    topics : topic names (default :class:`Topics`).
    stride : keep every ``stride``-th usable colour frame of each segment.
    sync_tol : seconds within which a depth image or cloud is matched to a colour frame.
    config : feature configuration (default :class:`~convexterrain.features.FeatureConfig`).
    progress : a tqdm bar over frames on stderr.

    Returns
    -------
    TerrainDataset
        Rows in time order; ``terrain_names`` in order of first appearance in the labels;
        ``run_ids`` the segment index; ``control_names`` ``linear_velocity``, ``angular_velocity``;
        ``meta`` the topics, message types, modalities left out and skipped frames.

    Raises
    ------
    DataError
        Unreadable bag, missing required topic, wrong message type, unsupported encoding,
        duplicate or out-of-order stamps (naming the topic), bad labels, or no usable frame.
    """
    path = Path(path)
    segments = list(labels) if not isinstance(labels, str | os.PathLike) else read_labels(labels)
    if not isinstance(stride, int) or stride < 1:
        raise DataError(f"stride must be a positive integer, got {stride!r}")
    if not (isinstance(sync_tol, int | float) and sync_tol >= 0):
        raise DataError(f"sync_tol must be a non-negative number of seconds, got {sync_tol!r}")
    cfg = resolve(config)
    topics = Topics() if topics is None else topics
    reader = _open(path)
    try:
        return _import(reader, path, segments, topics, stride, sync_tol, cfg, progress)
    except DataError as exc:  # every refusal names the bag (the contract; found by fuzzing)
        if str(path) in str(exc):
            raise
        raise DataError(f"{path}: {exc}") from None
    except Exception as exc:
        # A bag damaged after its index fails while rosbags reads or deserialises its messages,
        # with rosbags' own errors and also bare AssertionError / KeyError raised inside
        # rosbags (found by fuzzing, tests/reliability): what failed inside the reader is the
        # file, not this code. Errors raised here are left alone.
        if _raised_in_rosbags(exc) or isinstance(exc, struct.error | EOFError | UnicodeError):
            raise DataError(f"{path} is damaged: {type(exc).__name__} while reading it: {exc}") from None
        raise
    finally:
        reader.close()


def _raised_in_rosbags(exc: BaseException) -> bool:
    """Whether ``exc`` is rosbags' own or was raised in a frame of the rosbags package."""
    import rosbags

    if type(exc).__module__.split(".")[0] == "rosbags":
        return True
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    roots = tuple(str(Path(p).resolve()) for p in rosbags.__path__)  # a namespace package: no __file__
    return tb is not None and str(Path(tb.tb_frame.f_code.co_filename).resolve()).startswith(roots)


def _import(reader, path, segments, topics, stride, sync_tol, cfg, progress) -> TerrainDataset:
    conns, absent = _connections(reader, topics)
    names = asdict(topics)
    if "odom" in absent or "vo" in absent:
        # Slip (the odometry block) compares the wheel speed with an independent body speed.
        absent = sorted(set(absent) | {"odom", "vo"})
    dropped = {"depth": DEPTH_MODALITIES, "cloud": CLOUD_MODALITIES, "odom": ODOMETRY_MODALITIES}
    for key in ("depth", "cloud", "odom"):
        if key in absent:
            which = names[key] if key != "odom" else f"{names['odom']} and {names['vo']}"
            warnings.warn(f"topic {which} not in the bag: leaving out the modalities {', '.join(dropped[key])}",
                          stacklevel=3)

    # Pass 1: the proprioceptive streams, and the stamps of the image and cloud messages.
    streams = {"imu": _read_stream(reader, conns["imu"], names["imu"], m.imu_sample),
               "cmd": _read_stream(reader, conns["cmd"], names["cmd"], m.twist_command)}
    if "odom" not in absent:
        streams["odom"] = _read_stream(reader, conns["odom"], names["odom"], m.odometry_speed)
        streams["vo"] = _read_stream(reader, conns["vo"], names["vo"], m.odometry_speed)
    stamps = {k: _read_stream(reader, conns[k], names[k], lambda msg: 0.0)[0]
              for k in ("rgb", "depth", "cloud") if k in conns and k not in absent}
    for key, t in [*((k, v[0]) for k, v in streams.items()), *stamps.items()]:
        _check_order(t, names[key])

    # Seconds relative to an integer-ns origin keep float64 precision (epoch stamps are ~1.7e9 s).
    t0 = int(min(v.min() for v in stamps.values()) // 1_000_000_000) * 1_000_000_000

    def sec(ns: np.ndarray) -> np.ndarray:
        return (ns - t0) * 1e-9

    frames_t = sec(stamps["rgb"])
    terrain_names: list[str] = []
    label_of = np.full(frames_t.size, -1)
    segment_of = np.full(frames_t.size, -1)
    for k, s in enumerate(segments):
        if s.terrain not in terrain_names:
            terrain_names.append(s.terrain)
        lo, hi = s.start - t0 * 1e-9, s.end - t0 * 1e-9
        inside = np.flatnonzero((frames_t >= lo + WINDOW_S) & (frames_t < hi))[::stride]
        segment_of[inside] = k
        label_of[inside] = terrain_names.index(s.terrain)
    selected = np.flatnonzero(segment_of >= 0)
    tol_ns = int(round(sync_tol * 1e9))
    match = {k: _nearest(stamps[k], stamps["rgb"][selected], tol_ns) for k in ("depth", "cloud") if k in stamps}
    complete = np.ones(selected.size, dtype=bool)
    for k in match:
        complete &= match[k] >= 0
    skipped = int(selected.size - complete.sum())
    if skipped:
        warnings.warn(f"{skipped} labelled colour frame(s) have no depth image or cloud within {sync_tol} s; "
                      "skipped", stacklevel=3)
    selected = selected[complete]
    match = {k: v[complete] for k, v in match.items()}
    if selected.size == 0:
        span = f"{stamps['rgb'][0] * 1e-9:.3f} to {stamps['rgb'][-1] * 1e-9:.3f} s"
        raise DataError(f"no colour frame of {names['rgb']} lies in a labelled segment at least {WINDOW_S} s after "
                        f"its start; the frames span {span} on the bag's clock, which LABELS.csv must use")

    t_imu, imu = streams["imu"]
    imu_stream = (sec(t_imu), imu[:, :3], imu[:, 3:])
    odom_stream = None
    if "odom" in streams:
        (t_w, wheel), (t_v, body) = streams["odom"], streams["vo"]
        tw, tv = sec(t_w), check_timestamps(sec(t_v), f"stamps of {names['vo']}")
        ok = (tw >= tv[0]) & (tw <= tv[-1])  # no extrapolation of the body speed
        odom_stream = (tw[ok], wheel[ok, 0], resample_linear(tv, body[:, 0], tw[ok]))
    t_cmd, cmd = streams["cmd"]
    try:
        Y = resample_linear(sec(t_cmd), cmd, frames_t[selected])
    except DataError as exc:
        raise DataError(f"topic {names['cmd']}: the commands do not cover every labelled frame ({exc})") from None

    # Pass 2: decode the images and clouds of the selected frames only, in recorded order.
    # stamp -> the selected frames that need that message (one depth image may serve two frames).
    want = {"rgb": {int(stamps["rgb"][i]): [n] for n, i in enumerate(selected)}}
    for k, idx in match.items():
        want[k] = {}
        for n, i in enumerate(idx):
            want[k].setdefault(int(stamps[k][i]), []).append(n)
    decode = {"rgb": m.image_to_rgb, "depth": m.image_to_depth, "cloud": m.cloud_to_points}
    by_conn = {id(c): k for k in want for c in conns[k]}
    pending: dict[int, dict] = {}
    rows: list[np.ndarray | None] = [None] * selected.size
    modalities, cloud_frame = None, None
    bar = tqdm(total=selected.size, desc="importing frames", unit="frame", file=sys.stderr, disable=not progress)
    try:
        for conn, _, raw in reader.messages(connections=[c for k in want for c in conns[k]]):
            key = by_conn[id(conn)]
            msg = reader.deserialize(raw, conn.msgtype)
            targets = want[key].get(m.stamp_ns(msg))
            if not targets:
                continue
            value = decode[key](msg, names[key])
            if key == "cloud":
                cloud_frame = str(msg.header.frame_id)
            for n in targets:
                parts = pending.setdefault(n, {})
                parts[key] = value
                if len(parts) == len(want):
                    del pending[n]
                    t = float(frames_t[selected[n]])
                    try:
                        blocks = frame_features(t, parts["rgb"], parts.get("depth"), parts.get("cloud"), imu_stream,
                                                odom_stream, WINDOW_S, cfg)
                    except DataError as exc:
                        raise DataError(f"frame of {names['rgb']} at {(t0 * 1e-9 + t):.6f} s: {exc}") from None
                    rows[n] = np.concatenate([b for _, b in blocks])
                    modalities = tuple((name, int(b.size)) for name, b in blocks)
                    bar.update(1)
    finally:
        bar.close()
    if pending or any(r is None for r in rows):
        raise DataError(f"{path}: some selected frames could not be assembled (messages missing on the second read)")

    meta = {
        "generator": "convexterrain.ingest.import_bag",
        "package_version": __version__,
        "source": path.name,
        "topics": {k: v for k, v in names.items() if k in conns and k not in absent},
        "message_types": {k: sorted({c.msgtype for c in conns[k]}) for k in conns if k not in absent},
        "absent_topics": [names[k] for k in absent],
        "cloud_frame_id": cloud_frame,
        "window_s": WINDOW_S,
        "stride": stride,
        "sync_tol_s": sync_tol,
        "skipped_frames": skipped,
        "clock_origin_ns": t0,
        "segments": [asdict(s) for s in segments],
        "feature_config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
    }
    used = np.unique(label_of[selected])
    if used.size != len(terrain_names):
        missing = [n for i, n in enumerate(terrain_names) if i not in set(used.tolist())]
        raise DataError(f"no usable frame for the terrain(s) {', '.join(missing)} (segments shorter than "
                        f"{WINDOW_S} s, or outside the recording)")
    return TerrainDataset(X=np.vstack(rows), Y=Y, terrain=label_of[selected].astype(np.int64),
                          terrain_names=tuple(terrain_names), modalities=modalities,
                          run_ids=segment_of[selected].astype(np.int64), control_names=CONTROL_NAMES, meta=meta)
