"""Native-rate streams and their linear resampling to the 30 Hz camera clock (Sec. V-A)."""

from __future__ import annotations

import numpy as np
import pytest

from convexterrain.sim.run import CAMERA_RATE
from convexterrain.sim.sensors import RATES


def test_run_streams_native_rates_and_resampled(runs):
    run = runs["rock"][0]
    for name, rate in RATES.items():
        t, v = run.streams[name]
        assert v.shape[0] == t.shape[0]
        assert np.median(np.diff(t)) == pytest.approx(1.0 / rate, rel=0.02), name
        assert t[0] <= run.frame_times[0] and t[-1] >= run.frame_times[-1]
        res = run.resampled[name]
        vv = v if v.ndim == 2 else v[:, None]
        for j in range(vv.shape[1]):
            assert np.allclose(res[:, j], np.interp(run.frame_times, t, vv[:, j])), name
    assert np.allclose(np.diff(run.frame_times), 1.0 / CAMERA_RATE)
    assert run.streams["imu"][1].shape[1] == 6 and run.streams["odometry"][1].shape[1] == 3
    # Demonstrations are the command stream at the frame times.
    assert np.allclose(run.controls, run.resampled["command"])


def test_window_is_the_last_second(runs):
    run = runs["concrete"][0]
    i = 100
    t, v = run.window("imu", i, 1.0)
    assert t[-1] <= run.frame_times[i] and t[0] > run.frame_times[i] - 1.0
    assert 95 <= t.size <= 101 and v.shape == (t.size, 6)
