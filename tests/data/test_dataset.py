import numpy as np
import pytest

import convexterrain as ct
from convexterrain.data.synthetic import make_tral_instance


def _ds(**over):
    args = dict(
        X=np.arange(24, dtype=float).reshape(6, 4),
        Y=np.ones((6, 2)),
        terrain=np.array([0, 1, 2, 0, 1, 2]),
        terrain_names=("grass", "mud", "rock"),
        modalities=(("hog", 3), ("imu", 1)),
        run_ids=np.array([0, 0, 1, 1, 2, 2]),
    )
    args.update(over)
    return ct.TerrainDataset(**args)


def test_roundtrip_is_exact(tmp_path):
    ds = make_tral_instance(n=50, seed=3)
    path = ds.save(tmp_path / "d.npz")
    back = ct.load_dataset(path)
    assert back.X.tobytes() == ds.X.tobytes() and back.Y.tobytes() == ds.Y.tobytes()
    assert np.array_equal(back.terrain, ds.terrain) and np.array_equal(back.run_ids, ds.run_ids)
    assert back.terrain_names == ds.terrain_names and back.modalities == ds.modalities
    assert back.control_names == ds.control_names and back.meta == ds.meta
    # No pickled objects inside: every member loads with allow_pickle=False.
    with np.load(path, allow_pickle=False) as f:
        assert all(f[k].dtype != object for k in f.files)


def test_save_adds_suffix_and_writes_atomically(tmp_path):
    p = _ds().save(tmp_path / "sub" / "data")
    assert p.name == "data.npz" and p.exists()
    assert [q.name for q in p.parent.iterdir()] == ["data.npz"]


@pytest.mark.parametrize(
    "over, match",
    [
        ({"X": np.full((6, 4), np.inf)}, "NaN or Inf"),
        ({"Y": np.ones((5, 2))}, "Y has 5 rows"),
        ({"modalities": (("hog", 2), ("imu", 1))}, "sum to 3"),
        ({"modalities": (("hog", 4), ("imu", 0))}, "at least one feature"),
        ({"terrain_names": ("grass", "mud", "rock", "snow")}, "'snow' .* no samples"),
        ({"terrain": np.array([0, 1, 2, 0, 1, 7])}, "labels must lie"),
        ({"terrain": np.array([0, 1, 2, 0])}, "terrain must have shape"),
        ({"terrain": np.array([0.0, 1, 2, 0, 1, 2])}, "integers"),
        ({"X": np.ones((6, 4, 1))}, "2-D"),
        ({"X": np.zeros((0, 4))}, "empty"),
        ({"run_ids": np.zeros(3, dtype=int)}, "run_ids"),
        ({"modalities": (("a", 2), ("a", 2))}, "unique"),
        ({"control_names": ("v",)}, "control_names"),
    ],
)
def test_validation_errors_are_clear(over, match):
    with pytest.raises(ct.DataError, match=match):
        _ds(**over)


def test_load_rejects_foreign_files(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, a=np.ones(3))
    with pytest.raises(ct.DataError, match="not a convexterrain dataset"):
        ct.load_dataset(p)
    with pytest.raises(ct.DataError, match="no dataset"):
        ct.load_dataset(tmp_path / "missing.npz")
    q = tmp_path / "junk.npz"
    q.write_bytes(b"not a zip")
    with pytest.raises(ct.DataError, match="cannot read"):
        ct.load_dataset(q)


def test_object_arrays_are_refused(tmp_path):
    p = tmp_path / "evil.npz"
    np.savez(
        p,
        format=np.array("convexterrain.TerrainDataset/1"),
        X=np.array([{"a": 1}], dtype=object),
        Y=np.ones(1),
        terrain=np.zeros(1, int),
        terrain_names=np.array(["a"]),
        modality_names=np.array(["m"]),
        modality_sizes=np.array([1]),
        run_ids=np.zeros(1, int),
    )
    with pytest.raises(ct.DataError, match="cannot read"):
        ct.load_dataset(p)


def test_subset_renumbers_labels():
    sub = _ds().subset(np.array([0, 2, 3, 5]))
    assert sub.terrain_names == ("grass", "rock") and list(sub.terrain) == [0, 1, 0, 1]
    with pytest.raises(ct.DataError, match="no samples"):
        _ds().subset(np.zeros(6, bool))


def test_saved_file_gets_ordinary_permissions(tmp_path):
    import os
    import stat

    umask = os.umask(0o022)
    try:
        p = _ds().save(tmp_path / "perm.npz")
    finally:
        os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644
