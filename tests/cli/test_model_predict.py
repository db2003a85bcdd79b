"""Model files (pickle-free npz + JSON), ``fit --save`` and ``predict``."""

from __future__ import annotations

import csv
import io
import json
import zipfile

import numpy as np
import pytest

import convexterrain as ct
from convexterrain import DataError
from convexterrain.cli import main
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.model_io import load_model, save_model


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    ds = make_tral_instance(n=120, modality_sizes=(4, 3, 5, 2), n_classes=3, n_controls=2, seed=1)
    path = ds.save(tmp_path_factory.mktemp("d") / "ds.npz")
    return ds, path


@pytest.fixture(scope="module")
def fitted(data):
    ds, _ = data
    return ct.TRAL(lam1=0.1, lam2=0.1, solver="mm", max_iter=50).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)


def test_round_trip_predicts_the_same(tmp_path, data, fitted):
    ds, _ = data
    path = save_model(fitted, tmp_path / "m", modality_names=ds.modality_names, terrain_names=ds.terrain_names,
                      control_names=ds.control_names, certificate={"ok": True})
    assert path.suffix == ".npz"
    m = load_model(path)
    est = m.estimator
    assert est.get_params() == fitted.get_params()
    assert np.array_equal(est.predict(ds.X), fitted.predict(ds.X))
    assert np.array_equal(est.predict_terrain(ds.X), fitted.predict_terrain(ds.X))
    for k in ("terrain", "behavior"):
        assert np.array_equal(est.modality_importance_[k], fitted.modality_importance_[k])
    assert est.objective_ == fitted.objective_ and est.history_ == fitted.history_
    assert m.modality_names == list(ds.modality_names) and m.certificate == {"ok": True}
    meta = json.loads(str(np.load(path, allow_pickle=False)["metadata"]))
    assert meta["format"] == "convexterrain.model/1" and meta["package_version"] == ct.__version__


def test_unfitted_and_bad_names_are_refused(tmp_path, fitted):
    with pytest.raises(DataError, match="not fitted"):
        save_model(ct.TRAL(), tmp_path / "m.npz")
    with pytest.raises(DataError, match="modality_names has 2 names"):
        save_model(fitted, tmp_path / "m.npz", modality_names=["a", "b"])


def _corrupt(path, out, **replace):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(replace)
    np.savez(out, **{k: v for k, v in arrays.items() if v is not None})
    return out


def test_malformed_files_name_the_file(tmp_path, fitted):
    good = save_model(fitted, tmp_path / "good.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x00not a zip")
    with pytest.raises(DataError, match="junk.npz"):
        load_model(junk)
    with pytest.raises(DataError, match="no model file"):
        load_model(tmp_path / "absent.npz")
    with pytest.raises(DataError, match="nometa.npz.*metadata"):
        load_model(_corrupt(good, tmp_path / "nometa.npz", metadata=None))
    with pytest.raises(DataError, match="badjson.npz.*JSON"):
        load_model(_corrupt(good, tmp_path / "badjson.npz", metadata=np.array("{oops")))
    with pytest.raises(DataError, match="shape.npz.*U_ has shape"):
        load_model(_corrupt(good, tmp_path / "shape.npz", U_=np.zeros((7, 2))))
    with pytest.raises(DataError, match="lacks V_"):
        load_model(_corrupt(good, tmp_path / "nov.npz", V_=None))


def test_pickled_content_is_refused(tmp_path, fitted):
    good = save_model(fitted, tmp_path / "good.npz")
    bad = tmp_path / "pickled.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.namelist():
            if item != "classes_.npy":
                zout.writestr(item, zin.read(item))
        buf = io.BytesIO()
        np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)
        zout.writestr("classes_.npy", buf.getvalue())
    with pytest.raises(DataError, match="pickled.npz"):
        load_model(bad)


def test_fit_save_then_predict_cli(tmp_path, data, capsys):
    ds, dpath = data
    model = tmp_path / "model.npz"
    assert main(["fit", "--data", str(dpath), "--solvers", "mm", "--max-iter", "50", "--save", str(model),
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["saved"]["solver"] == "mm"
    m = load_model(model)
    cert = m.certificate
    assert cert["kind"] == "partial_optimality" and cert["v_step_bound"] >= 0 and cert["u_step_bound"] >= 0
    out = tmp_path / "pred.csv"
    assert main(["predict", str(model), "--data", str(dpath), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == ds.n_samples and list(rows[0]) == ["row", "run_id", "terrain", *ds.control_names]
    pred = np.array([[float(r[c]) for c in ds.control_names] for r in rows])
    assert np.array_equal(pred, m.estimator.predict(ds.X))
    terr = [r["terrain"] for r in rows]
    expected = [ds.terrain_names[k] for k in m.estimator.predict_terrain(ds.X)]
    assert terr == expected
    acc = np.mean([t == ds.terrain_names[k] for t, k in zip(terr, ds.terrain)])
    assert summary["terrain_accuracy"] == pytest.approx(acc)
    rmse = np.sqrt(np.mean((pred[:, 0] - ds.Y[:, 0]) ** 2))
    assert summary["rmse"][ds.control_names[0]] == pytest.approx(rmse)


def test_predict_refuses_other_modalities(tmp_path, data, fitted, capsys):
    ds, _ = data
    model = save_model(fitted, tmp_path / "m.npz", modality_names=ds.modality_names)
    other = make_tral_instance(n=60, modality_sizes=(4, 3, 2, 5), n_classes=3, n_controls=2, seed=2)
    path = other.save(tmp_path / "other.npz")
    assert main(["predict", str(model), "--data", str(path)]) == 2
    assert "modalities" in capsys.readouterr().err
