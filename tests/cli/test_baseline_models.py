"""The TRAL paper's baselines and the PU learners as model files; baselines in fit, predict and sweep."""

from __future__ import annotations

import csv
import io
import json
import zipfile

import numpy as np
import pytest

from convexterrain import DataError
from convexterrain.baselines import pu
from convexterrain.baselines.lfd import LfD
from convexterrain.baselines.nochar import NoChar
from convexterrain.baselines.smal import SMAL
from convexterrain.cli import main
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.model_io import load_model, save_model
from convexterrain.sweep import Grid, read_results, run_sweep


@pytest.fixture(scope="module")
def ds():
    return make_tral_instance(n=160, modality_sizes=(4, 3, 5), n_classes=3, n_controls=2, seed=2)


def _words():
    rng = np.random.default_rng(3)
    return rng.integers(-1, 30, size=(240, 5)), rng.random(240) < 0.3, np.repeat(np.arange(6), 40)


TRAL_BASELINES = {
    "NoChar": lambda: NoChar(C=0.5),
    "NoChar-expected": lambda: NoChar(output="expected"),
    "LfD": lambda: LfD(n_components=3, n_pca=4, random_state=1),
    "SMAL": lambda: SMAL(window=4, lam=0.3),
}


@pytest.mark.parametrize("name", sorted(TRAL_BASELINES))
def test_baseline_model_file_predicts_what_the_fit_predicts(name, ds, tmp_path):
    est = TRAL_BASELINES[name]()
    fit_kw = {"run_ids": ds.run_ids} if isinstance(est, SMAL) else {}
    est.fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes, **fit_kw)
    m = load_model(save_model(est, tmp_path / "m.npz", modality_names=ds.modality_names))
    assert type(m.estimator) is type(est) and m.metadata["params"] == json.loads(json.dumps(est.get_params()))
    assert m.metadata["estimator"] == type(est).__name__ and m.modality_names == list(ds.modality_names)
    assert np.array_equal(m.estimator.predict(ds.X, **fit_kw), est.predict(ds.X, **fit_kw))
    if hasattr(est, "predict_terrain"):
        assert np.array_equal(m.estimator.predict_terrain(ds.X, **fit_kw), est.predict_terrain(ds.X, **fit_kw))
    with np.load(tmp_path / "m.npz", allow_pickle=False) as z:  # every member is a plain array
        assert all(z[k].dtype != object for k in z.files)


@pytest.mark.parametrize("cls", [pu.PositiveNaiveBayes, pu.ElkanNoto])
def test_pu_learner_model_file(cls, tmp_path):
    words, labelled, maps = _words()
    est = cls(n_words=30, alpha=0.2).fit(words, labelled, local_map=maps)
    m = load_model(save_model(est, tmp_path / "pu.npz"))
    assert m.estimator.assignments_ == est.assignments_ and m.estimator.n_models_ == est.n_models_
    assert np.array_equal(m.estimator.predict_proba(words), est.predict_proba(words))
    m.estimator.partial_fit(words[:40], labelled[:40])  # a loaded learner goes on learning (Sec. IV-E)
    assert m.estimator.n_models_ >= est.n_models_


def _rewrite(path, **members):
    """Replace members of a model .npz (numpy arrays) and write it back."""
    with zipfile.ZipFile(path) as z:
        files = {i.filename: z.read(i) for i in z.infolist()}
    for name, value in members.items():
        buf = io.BytesIO()
        np.save(buf, value, allow_pickle=False)
        files[name + ".npy"] = buf.getvalue()
    with zipfile.ZipFile(path, "w") as z:
        for name, data in files.items():
            z.writestr(name, data)


def test_damaged_baseline_files_are_refused(ds, tmp_path):
    nochar = save_model(NoChar().fit(ds.X, ds.Y, ds.terrain), tmp_path / "n.npz")
    _rewrite(nochar, coef=np.zeros((3, 5)))
    with pytest.raises(DataError, match="coef has shape"):
        load_model(nochar)
    lfd = save_model(LfD(n_components=2, n_pca=3).fit(ds.X, ds.Y, ds.terrain), tmp_path / "l.npz")
    with np.load(lfd) as z:
        cov = z["covariances"].copy()
    cov[0] = -np.eye(cov.shape[1])
    _rewrite(lfd, covariances=cov)
    with pytest.raises(DataError, match="positive definite"):
        load_model(lfd)
    smal = save_model(SMAL(window=2).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes), tmp_path / "s.npz")
    _rewrite(smal, transition_=np.full((3, 3), 0.5))
    with pytest.raises(DataError, match="transition_ must hold positive probabilities"):
        load_model(smal)
    words, labelled, maps = _words()
    p = save_model(pu.PositiveNaiveBayes(n_words=30).fit(words, labelled, local_map=maps), tmp_path / "p.npz")
    _rewrite(p, positive=-np.ones((1, 30)), unlabelled=np.ones((1, 30)))
    with pytest.raises(DataError, match="non-negative"):
        load_model(p)


def test_fit_and_predict_cli_with_a_baseline(ds, tmp_path, capsys):
    data = ds.save(tmp_path / "d.npz")
    assert main(["fit", "--data", str(data), "--method", "smal", "--lam1", "0.3", "--save",
                 str(tmp_path / "smal.npz"), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["method"] == "smal" and rep["params"]["lam"] == 0.3
    assert main(["predict", str(tmp_path / "smal.npz"), "--data", str(data), "--out", str(tmp_path / "p.csv"),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    est = SMAL(lam=0.3).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes, run_ids=ds.run_ids)
    expected = est.predict(ds.X, run_ids=ds.run_ids)  # the CLI follows each run, as the fit did
    with open(tmp_path / "p.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    got = np.array([[float(r[c]) for c in ds.control_names] for r in rows])
    assert np.array_equal(got, expected)
    assert summary["rmse"][ds.control_names[0]] == pytest.approx(np.sqrt(np.mean((expected[:, 0] - ds.Y[:, 0]) ** 2)))
    assert summary["terrain_accuracy"] == pytest.approx(np.mean(est.predict_terrain(ds.X, ds.run_ids) == ds.terrain))
    # LfD has no terrain output: the CSV leaves the column empty and no accuracy is claimed.
    assert main(["fit", "--data", str(data), "--method", "lfd", "--save", str(tmp_path / "lfd.npz")]) == 0
    assert "saved to" in capsys.readouterr().out
    assert main(["predict", str(tmp_path / "lfd.npz"), "--data", str(data), "--json"]) == 0
    assert "terrain_accuracy" not in json.loads(capsys.readouterr().out)
    assert main(["plot", str(tmp_path / "lfd.npz")]) == 2
    assert "no modality importance" in capsys.readouterr().err


def test_sweep_runs_baselines_and_sweeps_only_their_lambdas(ds, tmp_path):
    grid = Grid(methods=("nochar", "smal"), lam1=(0.1, 1.0), lam2=(0.0, 0.1), folds=2, seeds=(0,), max_iter=10)
    tasks = grid.tasks()
    assert sorted({(t.method, t.lam1, t.lam2) for t in tasks}) == [
        ("nochar", 0.0, 0.0), ("smal", 0.1, 0.0), ("smal", 1.0, 0.0)]
    run_sweep(ds, grid, tmp_path / "b.csv", progress=False)
    rows = {r["task_id"]: r for r in read_results(tmp_path / "b.csv")}
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows.values())
    # The smal row is SMAL fitted on the fold's training runs with their run ids.
    from convexterrain.sweep import fold_runs

    test = np.isin(ds.run_ids, fold_runs(ds.run_ids, 2, 0)[1])
    est = SMAL(lam=1.0).fit(ds.X[~test], ds.Y[~test], ds.terrain[~test], ds.modality_sizes,
                            run_ids=ds.run_ids[~test])
    err = est.predict(ds.X[test], run_ids=ds.run_ids[test]) - ds.Y[test]
    assert rows["smal|lam1=1.0|lam2=0.0|fold=1|seed=0"]["rmse"] == pytest.approx(np.sqrt(np.mean(err ** 2)))
