"""``convexterrain predict MODEL --data D [--out PRED.csv]``: a saved model's predictions on a dataset."""

from __future__ import annotations

import argparse
import csv
import json

import numpy as np

from ..errors import DataError


def check_columns(model, ds) -> None:
    """Refuse a dataset whose feature blocks are not those the model was fitted on."""
    est = model.estimator
    sizes = tuple(getattr(est, "modality_sizes_", ()))
    if ds.X.shape[1] != est.n_features_in_:
        raise DataError(f"the dataset has {ds.X.shape[1]} features but the model was fitted on {est.n_features_in_}")
    names = model.modality_names
    # NoChar and LfD ignore the modality blocks (no modality_sizes_): their names are still checked.
    if names is not None and (tuple(names), sizes or ds.modality_sizes) != (ds.modality_names, ds.modality_sizes):
        raise DataError(f"the dataset's modalities {list(zip(ds.modality_names, ds.modality_sizes))} differ from "
                        f"the model's {list(zip(names, sizes))}")


def predictions(model, ds) -> tuple[list[str], np.ndarray, list[str], np.ndarray | None]:
    """Predicted terrain names and controls of every row, with their column names.

    A model without ``predict_terrain`` (LfD learns from demonstrations only) gives empty terrain
    names and ``None`` labels. SMAL's belief follows each run, so it is given the rows' run ids.
    """
    from ..sweep import call_with_runs

    est = model.estimator
    controls = call_with_runs(est.predict, ds.run_ids, ds.X)
    control_names = model.control_names or [f"y{k}" for k in range(controls.shape[1])]
    if not hasattr(est, "predict_terrain"):
        return [""] * ds.n_samples, controls, control_names, None
    labels = call_with_runs(est.predict_terrain, ds.run_ids, ds.X)
    terrain_names = model.terrain_names or [str(k) for k in est.classes_]
    by_class = {int(k): terrain_names[i] for i, k in enumerate(est.classes_)}
    return [by_class[int(k)] for k in labels], controls, control_names, labels


def summary(model, ds, terrain: list[str], controls: np.ndarray, control_names: list[str]) -> dict:
    """RMSE of each control against the dataset's Y and the terrain accuracy against its labels."""
    est = model.estimator
    # TRAL has a repr of its parameters; the baselines show their class and parameters.
    name = repr(est) if type(est).__repr__ is not object.__repr__ else f"{type(est).__name__}({est.get_params()})"
    out = {"n": ds.n_samples, "model": name,
           "rmse": {name: float(np.sqrt(np.mean((controls[:, k] - ds.Y[:, k]) ** 2)))
                    for k, name in enumerate(control_names)}}
    truth = [ds.terrain_names[k] for k in ds.terrain]
    model_terrains = set(model.terrain_names or [])
    known = [t in model_terrains for t in truth]
    if any(known) and any(terrain):
        hits = [p == t for p, t, k in zip(terrain, truth, known) if k]
        out["terrain_accuracy"] = float(np.mean(hits))
        out["terrain_rows_scored"] = int(sum(known))
    return out


def write_csv(path: str, ds, terrain: list[str], controls: np.ndarray, control_names: list[str]) -> None:
    from .._io import atomic_write

    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["row", "run_id", "terrain", *control_names])
        for i in range(ds.n_samples):
            w.writerow([i, int(ds.run_ids[i]), terrain[i], *(repr(float(v)) for v in controls[i])])

    atomic_write(path, write, binary=False)


def _cmd_predict(args: argparse.Namespace) -> int:
    from ..data import load_dataset
    from ..model_io import load_model

    model = load_model(args.model)
    ds = load_dataset(args.data)
    check_columns(model, ds)
    terrain, controls, control_names, _ = predictions(model, ds)
    if args.out:
        write_csv(args.out, ds, terrain, controls, control_names)
    rep = summary(model, ds, terrain, controls, control_names)
    if args.out:
        rep["out"] = args.out
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        rmse = ", ".join(f"{k} {v:.4g}" for k, v in rep["rmse"].items())
        print(f"{rep['model']} on {ds.n_samples} rows: RMSE {rmse}"
              + (f"; terrain accuracy {rep['terrain_accuracy']:.4f}" if "terrain_accuracy" in rep else ""))
        if args.out:
            print(f"wrote {args.out}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("predict", help="predict terrain and controls with a saved model",
                       description="Predict each row's terrain and controls (Eq. 6) with a model saved by "
                                   "'fit --save',\nand report the RMSE and terrain accuracy against the dataset's "
                                   "own labels.",
                       epilog="examples:\n  convexterrain predict model.npz --data runs.npz --out pred.csv\n"
                              "  convexterrain predict nochar.npz --data runs.npz --json\n\n"
                              "pred.csv columns: row, run_id, terrain, then one column per control")
    p.add_argument("model", help="model file written by 'convexterrain fit --save' (TRAL or a baseline)")
    p.add_argument("--data", required=True, help="a TerrainDataset .npz with the model's feature modalities")
    p.add_argument("--out", help="write the predictions to this CSV file")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd_predict)
