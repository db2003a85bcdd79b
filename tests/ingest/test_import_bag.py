"""Bags written with rosbags' own writers from simulated runs import to the direct pipeline's dataset."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.ingest import Segment, import_bag, read_labels, write_labels, write_runs_bag
from convexterrain.ingest.writer import _Messages


def _bag(tmp_path, runs, ros=1, **kw):
    path = tmp_path / ("run.bag" if ros == 1 else "run")
    segments = write_runs_bag(path, runs, ros=ros, **kw)
    return path, write_labels(tmp_path / "LABELS.csv", segments)


def _same(got, ds, columns=None):
    X = ds.X if columns is None else ds.X[:, columns]
    # Bags store stamps in integer nanoseconds: the windows and weights move by < 1 ns.
    np.testing.assert_allclose(got.X, X, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got.Y, ds.Y, rtol=1e-7, atol=1e-8)
    assert np.array_equal(got.terrain, ds.terrain) and np.array_equal(got.run_ids, ds.run_ids)
    assert got.terrain_names == ds.terrain_names and got.control_names == ds.control_names


@pytest.mark.parametrize("ros, stamped", [(1, False), (2, True)])
def test_bag_imports_to_the_direct_dataset(tmp_path, direct, ros, stamped):
    ds, runs = direct
    bag, labels = _bag(tmp_path, runs, ros=ros, cmd_stamped=stamped)
    got = import_bag(bag, labels)
    _same(got, ds)
    assert got.modalities == ds.modalities
    assert got.meta["absent_topics"] == [] and got.meta["cloud_frame_id"] == "base_link"


def test_absent_cloud_leaves_out_geometry_with_a_warning(tmp_path, direct):
    ds, runs = direct
    bag, labels = _bag(tmp_path, runs, omit=("cloud",))
    with pytest.warns(UserWarning, match="/points"):
        got = import_bag(bag, labels)
    names = [m for m, _ in ds.modalities]
    assert [m for m, _ in got.modalities] == [m for m in names if m not in ("elevation", "normal", "variance")]
    offsets = np.cumsum([0, *ds.modality_sizes])
    keep = np.concatenate([np.arange(offsets[i], offsets[i + 1]) for i, m in enumerate(names)
                           if m not in ("elevation", "normal", "variance")])
    _same(got, ds, keep)


def test_absent_visual_odometry_drops_the_odometry_block(tmp_path, direct):
    _, runs = direct
    bag, labels = _bag(tmp_path, runs, omit=("vo",))
    with pytest.warns(UserWarning, match="odometry"):
        got = import_bag(bag, labels)
    assert "odometry" not in got.modality_names and "imu" in got.modality_names


def test_millimetre_depth_is_read_as_metres(tmp_path, direct):
    ds, runs = direct
    bag, labels = _bag(tmp_path, runs[:1], depth_encoding="16UC1")
    got = import_bag(bag, labels)
    assert got.modalities == ds.modalities
    # Depth features move by the 1 mm rounding only; the colour blocks are untouched.
    n = got.n_samples
    np.testing.assert_allclose(got.X[:, :144], ds.X[:n, :144], rtol=1e-6, atol=1e-6)


def test_missing_required_topic_is_named(tmp_path, direct):
    _, runs = direct
    bag, labels = _bag(tmp_path, runs[:1], omit=("imu",))
    with pytest.raises(DataError, match="/imu/data"):
        import_bag(bag, labels)


def _hand_bag(tmp_path, entries, ros=2):
    """A bag of hand-made messages: (key, msgtype, stamp_ns, message) entries."""
    from rosbags.rosbag2 import Writer

    mk = _Messages(ros)
    topics = {"rgb": "/camera/color/image_raw", "imu": "/imu/data", "cmd": "/cmd_vel"}
    path = tmp_path / "hand"
    with Writer(path, version=Writer.VERSION_LATEST) as w:
        conns = {}
        for key, typ, ns, msg in entries:
            if key not in conns:
                conns[key] = w.add_connection(topics[key], typ, typestore=mk.store)
            w.write(conns[key], ns, mk.serialize(msg, typ))
    return path


def _base_entries(mk, imu_stamps, encoding="rgb8"):
    s = 1_000_000_000
    px = np.zeros((64, 64, 3 if encoding != "mono8" else 1), np.uint8)
    out = [("imu", "sensor_msgs/msg/Imu", ns, mk.imu(ns, (0.0, 0.0, 9.8), (0.0, 0.0, 0.0))) for ns in imu_stamps]
    out += [("cmd", "geometry_msgs/msg/Twist", k * s // 10, mk.twist(1.0, 0.0)) for k in range(40)]
    out += [("rgb", "sensor_msgs/msg/Image", 2 * s, mk.image(2 * s, px, encoding))]
    return out


@pytest.mark.filterwarnings("ignore:topic:UserWarning")  # the hand-made bags have no optional topics
def test_unsupported_encoding_is_named(tmp_path):
    mk = _Messages(2)
    bag = _hand_bag(tmp_path, _base_entries(mk, range(0, 3_000_000_000, 10_000_000), encoding="mono8"))
    with pytest.raises(DataError, match=r"/camera/color/image_raw.*'mono8'"):
        import_bag(bag, [Segment(0.0, 3.0, "a"), Segment(3.0, 4.0, "b")])


@pytest.mark.filterwarnings("ignore:topic:UserWarning")
@pytest.mark.parametrize("kind", ["duplicate", "out-of-order"])
def test_bad_stamps_are_named(tmp_path, kind):
    mk = _Messages(2)
    stamps = list(range(0, 3_000_000_000, 10_000_000))
    stamps[50] = stamps[49] if kind == "duplicate" else stamps[49] - 1
    entries = _base_entries(mk, [])
    # Logged in order, stamped out of order: the header stamps are what the importer trusts.
    entries += [("imu", "sensor_msgs/msg/Imu", k * 10_000_000, mk.imu(ns, (0.0, 0.0, 9.8), (0.0, 0.0, 0.0)))
                for k, ns in enumerate(stamps)]
    with pytest.raises(DataError, match=rf"/imu/data: {kind}"):
        import_bag(_hand_bag(tmp_path, entries), [Segment(0.0, 3.0, "a")])


def test_not_a_bag(tmp_path):
    p = tmp_path / "x.bag"
    p.write_bytes(b"not a bag")
    with pytest.raises(DataError, match="x.bag"):
        import_bag(p, [Segment(0.0, 1.0, "a")])


@pytest.mark.parametrize("text, match", [
    ("begin,end,terrain\n0,1,a\n", "columns start,end,terrain"),
    ("start,end,terrain\n0,x,a\n", "line 2"),
    ("start,end,terrain\n2,1,a\n", "start < end"),
    ("start,end,terrain\n0,2,a\n1,3,b\n", "overlap"),
    ("start,end,terrain\n", "no labelled segments"),
])
def test_bad_labels(tmp_path, text, match):
    p = tmp_path / "LABELS.csv"
    p.write_text(text)
    with pytest.raises(DataError, match=match):
        read_labels(p)


def test_labels_round_trip(tmp_path):
    segs = [Segment(1700000000.0, 1700000011.5, "grass"), Segment(1700000012.0, 1700000020.25, "mud")]
    assert read_labels(write_labels(tmp_path / "L.csv", segs)) == segs


def test_labels_on_another_clock_are_explained(tmp_path, direct):
    _, runs = direct
    bag, _ = _bag(tmp_path, runs[:1])
    with pytest.raises(DataError, match="bag's clock"):
        import_bag(bag, [Segment(0.0, 20.0, "grass")])  # seconds from the start, not the bag's clock
