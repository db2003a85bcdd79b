"""Decoders of image and cloud messages: encodings, padding, byte order, bad buffers."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.ingest import messages as m
from convexterrain.ingest.writer import _Messages

MK = _Messages(2)


def test_bgr_with_padded_rows_gives_rgb():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    bgr = rgb[:, :, ::-1]
    padded = np.zeros((5, 7 * 3 + 3), np.uint8)  # 3 bytes of padding per row
    padded[:, :21] = bgr.reshape(5, 21)
    msg = MK.image(0, rgb, "bgr8")
    msg.data, msg.step = padded.reshape(-1), 24
    assert np.array_equal(m.image_to_rgb(msg, "/c"), rgb)


def test_depth_encodings():
    mm = np.array([[0, 1000], [2500, 65535]], dtype=np.uint16)
    assert np.allclose(m.image_to_depth(MK.image(0, mm, "16UC1"), "/d"), mm / 1000.0)
    big = MK.image(0, np.array([[1.5, 2.0]], dtype=">f4").view(np.uint8).reshape(1, 8), "32FC1")
    big.width, big.step, big.is_bigendian = 2, 8, 1
    assert np.array_equal(m.image_to_depth(big, "/d"), [[1.5, 2.0]])


def test_short_buffer_and_bad_encoding_name_the_topic():
    msg = MK.image(0, np.zeros((4, 4, 3), np.uint8), "rgb8")
    msg.height = 8
    with pytest.raises(DataError, match="/cam: image buffer"):
        m.image_to_rgb(msg, "/cam")
    with pytest.raises(DataError, match="/cam: unsupported depth image encoding 'rgb8'"):
        m.image_to_depth(MK.image(0, np.zeros((4, 4, 3), np.uint8), "rgb8"), "/cam")


def test_cloud_drops_non_finite_points_and_checks_fields():
    pts = np.array([[1, 2, 3], [np.nan, 0, 0], [4, 5, 6]], np.float32)
    assert np.array_equal(m.cloud_to_points(MK.cloud(0, pts), "/p"), pts[[0, 2]])
    msg = MK.cloud(0, pts)
    msg.fields = msg.fields[:2]
    with pytest.raises(DataError, match="/p: point cloud has no field"):
        m.cloud_to_points(msg, "/p")
