"""Determinism and independence (issue 14, deliverable 5).

The same inputs and seed give the same outputs bit for bit for the simulators, the
generated instances and the ``paper`` and ``mm`` solvers; the conic (``alternating``)
solvers agree within their tolerance (docs/reliability.md). Different runs, terrains and
seeds give different streams: a simulator that repeated one run twenty times, or a
dataset builder that gave every run the same seed, fails here (every split by run would
then leak).
"""

from __future__ import annotations

import numpy as np
import pytest

import convexterrain as ct
from convexterrain import features
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.repro import simulate_dataset
from convexterrain.repro import terrain_dataset as td
from convexterrain.sim.run import run_duration, run_seed, simulate_run

SHORT = {"duration": 2.0, "width": 64, "height": 64, "keep_frames": [10]}


def streams_of(run) -> dict[str, np.ndarray]:
    out = {f"{k}.t": t for k, (t, _) in run.streams.items()} | {k: v for k, (_, v) in run.streams.items()}
    return out | {"controls": run.controls, "rgb": run.frames[0].rgb, "depth": run.frames[0].depth}


@pytest.fixture(scope="module")
def grass0():
    return simulate_run("grass", run_seed(0, "grass", 0), **SHORT)


def test_same_terrain_and_seed_give_the_same_run_bit_for_bit(grass0):
    again = simulate_run("grass", run_seed(0, "grass", 0), **SHORT)
    a, b = streams_of(grass0), streams_of(again)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize(("terrain", "seed", "j"), [("grass", 0, 1), ("grass", 1, 0), ("mud", 0, 0)],
                         ids=["other run", "other seed", "other terrain"])
def test_other_runs_seeds_and_terrains_give_different_streams(grass0, terrain, seed, j):
    other = simulate_run(terrain, run_seed(seed, terrain, j), **SHORT)
    a, b = streams_of(grass0), streams_of(other)
    # Same duration, so the clocks could coincide; the measurements must not.
    for k in ("imu", "odometry", "power", "rgb"):
        assert a[k].shape == b[k].shape
        assert not np.allclose(a[k], b[k]), k


def test_twenty_runs_of_a_terrain_have_distinct_seeds_and_durations():
    seeds = [run_seed(0, "rock", j) for j in range(20)]
    assert len({(s.entropy, tuple(s.spawn_key)) for s in seeds}) == 20
    assert len({run_duration(s) for s in seeds}) == 20
    assert run_seed(0, "rock", 3).spawn_key != run_seed(0, "mud", 3).spawn_key


def test_dataset_builder_gives_every_run_its_own_seed(monkeypatch):
    # The builder's wiring, without rendering: each task's rows are a fingerprint of its seed.
    def fingerprint(task):
        terrain, ss, _, _, keep = task
        value = float(np.random.default_rng(ss).random())
        X = np.full((len(keep), len(features.MODALITIES)), value)
        summary = {"terrain": terrain.name, "modalities": tuple((m, 1) for m in features.MODALITIES)}
        return X, np.zeros((len(keep), 2)), summary

    monkeypatch.setattr(td, "_features_for_run", fingerprint)
    ds = simulate_dataset(runs_per_terrain=20, seed=0, n_instances=200, progress=False, width=64, height=64)
    per_run = {int(r): ds.X[ds.run_ids == r, 0] for r in np.unique(ds.run_ids)}
    assert len(per_run) == 100  # 5 terrains x 20 runs, each with rows
    assert all(np.all(v == v[0]) for v in per_run.values())  # one run, one seed
    assert len({float(v[0]) for v in per_run.values()}) == 100  # no two runs share a seed
    again = simulate_dataset(runs_per_terrain=20, seed=0, n_instances=200, progress=False, width=64, height=64)
    other = simulate_dataset(runs_per_terrain=20, seed=1, n_instances=200, progress=False, width=64, height=64)
    assert np.array_equal(again.X, ds.X) and not np.allclose(other.X, ds.X)


def test_generated_instances_are_seeded():
    a, b = make_tral_instance(seed=3), make_tral_instance(seed=3)
    c = make_tral_instance(seed=4)
    assert np.array_equal(a.X, b.X) and np.array_equal(a.Y, b.Y) and np.array_equal(a.terrain, b.terrain)
    assert not np.allclose(a.X, c.X)


@pytest.mark.parametrize("solver", ["mm", "paper"])
def test_iterative_solvers_are_bit_for_bit_reproducible(solver):
    ds = make_tral_instance(n=300, modality_sizes=(5, 5, 5, 5), n_classes=3, seed=9)

    def fit(data):
        return ct.TRAL(solver=solver, max_iter=60).fit(data.X, data.Y, data.terrain, data.modality_sizes)

    a, b = fit(ds), fit(ds)
    assert np.array_equal(a.V_, b.V_) and np.array_equal(a.U_, b.U_) and a.history_ == b.history_
    c = fit(make_tral_instance(n=300, modality_sizes=(5, 5, 5, 5), n_classes=3, seed=10))
    assert not np.allclose(a.V_, c.V_)


def test_conic_solver_is_reproducible_within_its_tolerance():
    ds = make_tral_instance(n=120, modality_sizes=(3, 3, 3), n_classes=3, seed=9)

    def fit():
        return ct.TRAL(solver="alternating", max_iter=15, tol=1e-7).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)

    a, b = fit(), fit()
    # Documented guarantee: within the conic solver's tolerance (1e-8 gap), not bit for bit.
    assert a.objective_ == pytest.approx(b.objective_, rel=1e-8)
    assert np.allclose(a.V_ @ a.U_, b.V_ @ b.U_, rtol=1e-5, atol=1e-7)


# ---------------------------------------------------------------- the RTILE rover and the PU lidar
def _rover_run(world_seed: int, rover_seed: int) -> dict[str, np.ndarray]:
    from convexterrain.sim.rover import Rover
    from convexterrain.sim.rover_world import RoverWorld

    world = RoverWorld("concrete", [("grass_carpet", (0.5, 2.0, -1.0, 1.0))], seed=world_seed)
    rover = Rover(world, (0.0, 0.0, 0.0), seed=rover_seed)
    rover.drive(0.1, 0.05, 3.0)
    img, pts = rover.take_image()
    return {**rover.streams.arrays(), "image": img, "ground": world.ground(pts[np.isfinite(pts[:, 0])][:500])[0]}


def test_rover_world_and_rover_are_bit_for_bit_reproducible_and_seeds_matter():
    a, b = _rover_run(1, 2), _rover_run(1, 2)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    other_world, other_noise = _rover_run(3, 2), _rover_run(1, 4)
    assert not np.array_equal(a["ground"], other_world["ground"])  # texture and asperities from the world seed
    assert not np.array_equal(a["euler"], other_noise["euler"]) and not np.array_equal(a["image"], other_noise["image"])
    assert np.array_equal(a["pose"], other_noise["pose"])  # the commanded drive itself has no noise


def test_lidar_scenes_scans_and_tracks_are_bit_for_bit_reproducible_and_seeds_matter():
    from dataclasses import fields

    from convexterrain.sim.lidar import Lidar
    from convexterrain.sim.lidar_robot import ROBOTS
    from convexterrain.sim.lidar_track import record_track
    from convexterrain.sim.lidar_worlds import campus_scene

    s0, s0b, s1 = campus_scene(0, res=0.5), campus_scene(0, res=0.5), campus_scene(1, res=0.5)
    layers = [f.name for f in fields(s0) if isinstance(getattr(s0, f.name), np.ndarray)]
    assert layers and all(np.array_equal(getattr(s0, k), getattr(s0b, k)) for k in layers)
    assert any(not np.array_equal(getattr(s0, k), getattr(s1, k)) for k in layers)
    lidar = Lidar(n_beams=8, n_azimuth=64)
    origin = np.array([5.0, 5.0, 1.0])
    p, r = lidar.scan(s0, origin, np.random.default_rng(7))
    q, t = lidar.scan(s0b, origin, np.random.default_rng(7))
    u, _ = lidar.scan(s0, origin, np.random.default_rng(8))
    assert np.array_equal(p, q) and np.array_equal(r, t) and len(p) > 0
    assert not (p.shape == u.shape and np.array_equal(p, u))

    def track(seed):
        tr = record_track(s0, ROBOTS["robot1"], "robot1_train", lidar, max_length=1.5, seed=seed, cell=0.5)
        return np.concatenate(tr.points), np.concatenate(tr.remission)

    (pa, ra), (pb, rb), (pc, _) = track(3), track(3), track(4)
    assert np.array_equal(pa, pb) and np.array_equal(ra, rb)
    assert not (pa.shape == pc.shape and np.array_equal(pa, pc))


def test_rtile_repetitions_differ():
    # Same arguments, same results bit for bit: tests/reliability/test_resume.py compares two whole runs.
    from convexterrain.repro.rtile import run_test3

    a, other_rep = run_test3(0, 0, rtile=False), run_test3(1, 0, rtile=False)
    assert a["path"] != other_rep["path"] and a["sections"] != other_rep["sections"]


def test_rtile_streams_are_distinct_across_seeds_tests_repetitions_and_roles(monkeypatch):
    """Every world and rover of the RTILE reproduction draws its own stream, for base seeds 0–9."""
    from convexterrain.repro import rtile

    class Seen(Exception):
        pass

    first_draws: dict[float, tuple] = {}

    def record(kind, name, stop):
        def make(*args, seed, **kw):
            draw = float(np.random.default_rng(seed).random())
            assert first_draws.setdefault(draw, (kind, name)) == (kind, name), f"{name} shares a stream"
            if stop:
                raise Seen
            return real_world(*args, seed=seed, **kw)
        return make

    real_world = rtile.RoverWorld
    for seed in range(10):
        for rep in range(5):
            for test, fn in (("test3", rtile.run_test3), ("test4", rtile.run_test4)):
                for role, prior in (("prior", True), ("rover", False)):
                    monkeypatch.setattr(rtile, "RoverWorld", record("world", (seed, test), stop=False))
                    monkeypatch.setattr(rtile, "Rover", record("rover", (seed, test, rep, role), stop=True))
                    first_draws = {k: v for k, v in first_draws.items() if v != ("world", (seed, test))}
                    with pytest.raises(Seen):
                        fn(rep, seed, prior)
        for sequence in rtile.SEQUENCES[:4]:  # first run of each order: A, D, C (twice: same stream, same run)
            monkeypatch.setattr(rtile, "RoverWorld", record("world", (seed, "test1", sequence[0]), stop=False))
            monkeypatch.setattr(rtile, "Rover", record("rover", (seed, "test1", sequence[0]), stop=True))
            first_draws = {k: v for k, v in first_draws.items() if v[1] != (seed, "test1", sequence[0])}
            with pytest.raises(Seen):
                rtile.run_test1(sequence, seed)
    assert len(first_draws) == 10 * (2 * 5 * 2 + 2 + 2 * 3)


def test_pu_streams_are_distinct_across_seeds_scenes_and_tracks(monkeypatch):
    """Every scene and track of the PU reproduction draws its own stream, for base seeds 0–2."""
    from types import SimpleNamespace

    from convexterrain.features.lidar_cells import ABLATIONS, LocalMap
    from convexterrain.repro import pu
    from convexterrain.repro.pu_data import TrackMaps
    from convexterrain.sim import lidar_worlds

    class Trained(Exception):
        pass

    first_draws: dict[float, str] = {}

    def seen(seed, name):
        draw = float(np.random.default_rng(seed).random())
        assert first_draws.setdefault(draw, name) == name, f"{name} shares the stream of {first_draws[draw]}"

    def scene(kind):
        def make(seed):
            seen(seed, f"{kind} scene {base}")
            return getattr(lidar_worlds, f"{kind}_scene")(seed, res=0.5)
        return make

    def track(scene, robot, route, lidar, *, seed, **kw):  # the seed is all that matters here
        seen(seed, f"track {route} {base}")
        return SimpleNamespace(s=np.array([0.5]), points=[np.zeros((6, 3))])

    def maps(track, name, *args):
        cell = LocalMap(np.zeros((1, 2), dtype=np.int64), np.zeros((1, 1), dtype=np.int64), np.ones(1, bool))
        return TrackMaps(name, {a: [cell] for a in ABLATIONS}, [np.ones(1, bool)])

    def stop(*args, **kw):  # every track is recorded before the classifiers are trained
        raise Trained

    monkeypatch.setattr(pu, "campus_scene", scene("campus"))
    monkeypatch.setattr(pu, "forest_scene", scene("forest"))
    monkeypatch.setattr(pu, "record_track", track)
    monkeypatch.setattr(pu, "track_maps", maps)
    monkeypatch.setattr(pu, "stack_maps", stop)
    for base in range(3):
        with pytest.raises(Trained):
            pu.run_experiments({**pu.PARAMS, "n_beams": 4, "n_azimuth": 16}, base, progress=False)
    assert len(first_draws) == 3 * (2 + 5)
