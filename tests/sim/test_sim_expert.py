"""The expert reacts to what it sees: detours around a rock, slows down for it, noise is 1/f."""

from __future__ import annotations

import dataclasses

import numpy as np

from convexterrain import sim
from convexterrain.sim.expert import Expert, pink_noise
from convexterrain.sim.heightfield import make_heightfield
from convexterrain.sim.run import _closed_loop

FLAT = dataclasses.replace(sim.TERRAINS["concrete"], rms_height=1e-5, slope_deg=(0.0, 0.0), undulation=0.0)


def _drive(rock: bool):
    hf = make_heightfield(FLAT, np.random.default_rng(0), length=12.0)
    if rock:
        X = hf.x0 + hf.cell * np.arange(hf.shape[1])[None, :]
        Y = hf.y0 + hf.cell * np.arange(hf.shape[0])[:, None]
        bump = 0.10 * np.sqrt(np.clip(1 - ((X - 5.0) ** 2 + Y ** 2) / 0.15 ** 2, 0, None))
        hf = dataclasses.replace(hf, height=(hf.height + bump).astype(np.float32),
                                 support=(hf.support + bump).astype(np.float32))
    t, rec, cmd_t, cmd, _ = _closed_loop(hf, Expert(hf, np.random.default_rng(1), 9.0), 9.0)
    x, y = rec[:, 0], rec[:, 1]
    return x, y, np.interp(x, rec[:, 0], rec[:, 5]), t, rec


def test_detour_around_a_rock():
    x, y, _, _, _ = _drive(rock=True)
    assert x[-1] > 6.0  # got past it
    at_rock = np.interp(5.0, x, y)
    # Robot half width 0.215 m + rock radius 0.15 m: the robot must pass clear of the rock.
    assert abs(at_rock) > 0.36
    x0, y0, _, _, _ = _drive(rock=False)
    assert np.abs(y0).max() < 0.1  # straight line when nothing is in the way


def test_slows_down_for_a_rock():
    _, _, _, t, rec = _drive(rock=True)
    _, _, _, t0, rec0 = _drive(rock=False)
    near = (rec[:, 0] > 3.0) & (rec[:, 0] < 5.0)
    assert rec[near, 5].mean() < 0.8 * np.interp(rec[near, 0], rec0[:, 0], rec0[:, 5]).mean()


def test_pink_noise_spectrum():
    x = pink_noise(np.random.default_rng(0), 2 ** 14, 50.0)
    f = np.fft.rfftfreq(x.size, 1 / 50)
    p = np.abs(np.fft.rfft(x)) ** 2
    band = (f > 0.2) & (f < 20)
    slope = np.polyfit(np.log(f[band]), np.log(p[band]), 1)[0]
    assert abs(x.std() - 1) < 1e-9 and -1.2 < slope < -0.8
