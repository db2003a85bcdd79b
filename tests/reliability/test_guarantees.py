"""Every guarantee has a test that fails when it breaks (issue 14, deliverable 6), and the contract.

The three gaps found by planting bugs: ``convexterrain verify``'s exit codes (a run that
must fail next to one that must pass), HOG with cell ≠ stride, and distinct runs (in
test_determinism.py). Then the contract of issue 14: bad data raises ``DataError`` from
every ``fit`` / ``predict`` and every public solver entry point, and labels follow one rule
(scikit-learn's).
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import scipy.sparse

import convexterrain as ct
from convexterrain import solvers
from convexterrain.cli import main
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.features.config import FeatureConfig
from convexterrain.features.hog import hog_features, hog_size

# --------------------------------------------------------------------------- verify exit codes


@pytest.fixture(scope="module")
def small_path(tmp_path_factory):
    ds = make_tral_instance(n=80, modality_sizes=(3, 3, 2), n_classes=3, seed=0)
    return str(ds.save(tmp_path_factory.mktemp("verify") / "small.npz"))


def test_verify_passes_with_exit_0_on_correct_solvers(small_path, capsys):
    assert main(["verify", "--data", small_path, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True
    assert {c["check"] for c in report["checks"]} >= {"partial_optimum[mm]", "crosscheck[v_step]"}


def test_verify_fails_with_exit_1_when_a_solver_returns_a_wrong_answer(small_path, monkeypatch, capsys):
    # A plausible bug: mm stops after one iteration but reports convergence. Its point is not a
    # partial optimum, so the certificate check must fail and the command exit 1.
    class ClaimsConvergenceEarly(solvers.MM):
        def stop(self, problem, V, U, history):
            return True  # after one iteration, whatever F did

    monkeypatch.setitem(solvers.SOLVERS, "mm", ClaimsConvergenceEarly)
    assert main(["verify", "--data", small_path, "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    verdicts = {c["check"]: c["verdict"] for c in report["checks"]}
    assert report["ok"] is False and verdicts["partial_optimum[mm]"] == "FAIL"


def test_verify_on_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a dataset")
    assert main(["verify", "--data", str(bad)]) == 2
    assert "bad.npz" in capsys.readouterr().err


# ------------------------------------------------------------------------------ HOG at cell ≠ stride


def hog_reference(image: np.ndarray, cfg: FeatureConfig) -> np.ndarray:
    """OpenCV's HOG configured by keyword (no positional order to get wrong), pooled with plain loops."""
    hog = cv2.HOGDescriptor(_winSize=tuple(cfg.work_size), _blockSize=(cfg.hog_block,) * 2,
                            _blockStride=(cfg.hog_stride,) * 2, _cellSize=(cfg.hog_cell,) * 2, _nbins=cfg.hog_bins)
    w, h = cfg.work_size
    nbx, nby = (w - cfg.hog_block) // cfg.hog_stride + 1, (h - cfg.hog_block) // cfg.hog_stride + 1
    blen = (cfg.hog_block // cfg.hog_cell) ** 2 * cfg.hog_bins
    flat = hog.compute(image).astype(np.float64)
    assert flat.size == nbx * nby * blen
    px, py = cfg.hog_pool
    sums, counts = np.zeros((py, px, blen)), np.zeros((py, px))
    for bx in range(nbx):  # OpenCV: blocks column by column
        for by in range(nby):
            k = bx * nby + by
            sums[by * py // nby, bx * px // nbx] += flat[k * blen:(k + 1) * blen]
            counts[by * py // nby, bx * px // nbx] += 1
    return (sums / counts[..., None]).ravel()


@pytest.mark.parametrize(("cell", "stride"), [(4, 8), (8, 4), (16, 8)])
def test_hog_with_unequal_cell_and_stride_matches_opencv_configured_by_name(cell, stride):
    cfg = FeatureConfig(hog_cell=cell, hog_stride=stride, hog_block=16)
    rng = np.random.default_rng(cell * 100 + stride)
    image = rng.integers(0, 256, (cfg.work_size[1], cfg.work_size[0], 3), dtype=np.uint8)
    out = hog_features(image, cfg)
    assert out.shape == (hog_size(cfg),) == ((16 // cell) ** 2 * 9 * 4,)
    np.testing.assert_allclose(out, hog_reference(image, cfg), rtol=1e-6, atol=1e-7)


def test_hog_cell_and_stride_are_not_interchangeable():
    image = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    a = hog_features(image, FeatureConfig(hog_cell=4, hog_stride=8))
    b = hog_features(image, FeatureConfig(hog_cell=8, hog_stride=4))
    assert a.shape != b.shape  # (16/4)² · 9 = 144 vs (16/8)² · 9 = 36 values per region
    assert FeatureConfig(hog_cell=4, hog_stride=8).hog_blocks == (19, 14)
    assert FeatureConfig(hog_cell=8, hog_stride=4).hog_blocks == (37, 27)


# ----------------------------------------------------------------------- one label rule (scikit-learn's)


@pytest.fixture(scope="module")
def inst():
    return make_tral_instance(n=90, modality_sizes=(3, 3, 2), n_classes=3, seed=2)


@pytest.mark.parametrize("kind", ["int", "shifted int", "str", "object str", "float int", "bool"])
def test_any_discrete_labels_give_the_same_fit(inst, kind):
    codes = inst.terrain
    labels = {
        "int": codes,
        "shifted int": np.array([-3, 7, 42])[codes],  # order-preserving, so V_ keeps its columns
        "str": np.array(["concrete", "grass", "mud"])[codes],
        "object str": np.array(["concrete", "grass", "mud"], dtype=object)[codes],
        "float int": codes.astype(float),
        "bool": None,
    }[kind]
    if kind == "bool":
        labels, codes = codes > 0, (codes > 0).astype(int)
    ref = ct.TRAL(max_iter=40).fit(inst.X, inst.Y, codes, inst.modality_sizes)
    est = ct.TRAL(max_iter=40).fit(inst.X, inst.Y, labels, inst.modality_sizes)
    assert np.array_equal(est.classes_, np.unique(labels))
    assert np.array_equal(est.V_, ref.V_)  # the labels' values never change the fit, only their order
    assert np.array_equal(est.predict_terrain(inst.X), np.unique(labels)[ref.predict_terrain(inst.X)])


@pytest.mark.parametrize(("labels", "message"), [
    (lambda n: ["a" if i % 2 else i for i in range(n)], "mix"),
    (lambda n: np.linspace(0, 1, n), "continuous"),
    (lambda n: np.r_[np.nan, np.zeros(n - 2), 1.0], "NaN"),
    (lambda n: np.array([None] + [1] * (n - 1), dtype=object), "missing"),
    (lambda n: np.zeros((n, 2, 2)), "must be 1-D|one-hot"),
    (lambda n: np.arange(n - 1), "labels but X has"),
    (lambda n: np.arange(n) + 1j, "unsupported dtype"),
])
def test_non_discrete_or_malformed_labels_are_refused(inst, labels, message):
    with pytest.raises(ct.DataError, match=message):
        ct.TRAL().fit(inst.X, inst.Y, labels(inst.n_samples), inst.modality_sizes)


def test_dataset_accepts_terrain_names_as_labels(inst):
    names = np.array(inst.terrain_names)[inst.terrain]
    ds = ct.TerrainDataset(X=inst.X, Y=inst.Y, terrain=names, terrain_names=inst.terrain_names,
                           modalities=inst.modalities)
    assert np.array_equal(ds.terrain, inst.terrain)
    with pytest.raises(ct.DataError, match="not in terrain_names"):
        ct.TerrainDataset(X=inst.X, Y=inst.Y, terrain=np.where(names == "class0", "lava", names),
                          terrain_names=inst.terrain_names, modalities=inst.modalities)


def test_solver_steps_follow_the_same_label_rule(inst):
    U = np.ones((3, 2))
    names = np.array(["x", "y", "z"])[inst.terrain]
    a = ct.solve_v_step(inst.X, inst.Y, names, U, inst.modality_sizes, 0.1, 0.1)
    b = ct.solve_v_step(inst.X, inst.Y, inst.Z, U, inst.modality_sizes, 0.1, 0.1)
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-8)


# ----------------------------------------------------------------------- hostile features and controls


def _hostile_matrices(X: np.ndarray) -> dict[str, object]:
    return {
        "numeric strings": X.astype(str),
        "object strings": X.astype(str).astype(object),
        "complex": X + 1j,
        "NaN": np.where(np.arange(X.size).reshape(X.shape) == 5, np.nan, X),
        "inf": np.where(np.arange(X.size).reshape(X.shape) == 5, np.inf, X),
        "ragged": [list(r) for r in X[:-1]] + [list(X[-1, :-1])],
        "3-D": X[:, :, None],
        "empty": X[:0],
        "datetime": np.zeros(X.shape, dtype="datetime64[s]"),
        "sparse": scipy.sparse.csr_matrix(X),
        "overflowing scale": X * 1e150,
        "underflowing scale": X * 1e-150,
    }


@pytest.mark.parametrize("case", list(_hostile_matrices(np.zeros((2, 2)))))
def test_hostile_features_are_refused_by_fit_predict_and_the_solver_steps(inst, case):
    bad = _hostile_matrices(inst.X)[case]
    with pytest.raises(ct.DataError):
        ct.TRAL().fit(bad, inst.Y, inst.terrain, inst.modality_sizes)
    with pytest.raises(ct.DataError):
        ct.solve_v_step(bad, inst.Y, inst.Z, np.ones((3, 2)), inst.modality_sizes, 0.1, 0.1)
    with pytest.raises(ct.DataError):
        ct.representation_learning(bad, inst.Z, inst.modality_sizes, 0.1, "mm")
    if case not in ("overflowing scale", "underflowing scale", "empty"):  # predict takes any finite X
        est = ct.TRAL(max_iter=5).fit(inst.X, inst.Y, inst.terrain, inst.modality_sizes)
        for method in (est.predict, est.predict_terrain, est.decision_function):
            with pytest.raises(ct.DataError):
                method(bad)


@pytest.mark.parametrize("case", ["numeric strings", "complex", "NaN", "3-D"])
def test_hostile_controls_are_refused(inst, case):
    bad = _hostile_matrices(inst.Y)[case]
    with pytest.raises(ct.DataError):
        ct.TRAL().fit(inst.X, bad, inst.terrain, inst.modality_sizes)
    with pytest.raises(ct.DataError):
        ct.TerrainDataset(X=inst.X, Y=bad, terrain=inst.terrain, terrain_names=inst.terrain_names,
                          modalities=inst.modalities)


@pytest.mark.parametrize(("sizes", "message"), [
    ((3, 3), "sum to 6"), ((3, 3, 2, 0), "at least one feature"), ((), "empty"), ((3, 3, 2.5), "integers"),
    ("abc", "integers"),
])
def test_bad_modality_partitions_are_refused(inst, sizes, message):
    with pytest.raises(ct.DataError, match=message):
        ct.TRAL().fit(inst.X, inst.Y, inst.terrain, sizes)


@pytest.mark.parametrize("lam", [-0.1, float("nan"), float("inf"), "0.1"])
def test_bad_lambdas_are_refused(inst, lam):
    with pytest.raises(ct.DataError, match="lam1"):
        ct.TRAL(lam1=lam).fit(inst.X, inst.Y, inst.terrain, inst.modality_sizes)


def _ragged(n: int) -> np.ndarray:
    a = np.empty(n, dtype=object)
    a[:] = [[1], [2]] + [0] * (n - 2)
    return a


@pytest.mark.parametrize("terrain", [
    lambda n: _ragged(n), lambda n: np.zeros(n) + 0.5, lambda n: np.arange(n)[:, None], lambda n: ["lava"] * n,
    lambda n: np.array([None] * n, dtype=object), lambda n: np.arange(n) - 1,
], ids=["ragged", "fractional", "2-D", "unknown name", "None", "negative"])
def test_hostile_terrain_arguments_of_a_dataset_are_refused(inst, terrain):
    with pytest.raises(ct.DataError, match="terrain"):
        ct.TerrainDataset(X=inst.X, Y=inst.Y, terrain=terrain(inst.n_samples), terrain_names=inst.terrain_names,
                          modalities=inst.modalities)
