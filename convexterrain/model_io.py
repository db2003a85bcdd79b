"""Fitted models as files: one pickle-free ``.npz`` with JSON metadata.

Format ``convexterrain.model/1``. A model file is a NumPy ``.npz`` archive (a zip of
``.npy`` arrays, readable with ``numpy.load(path, allow_pickle=False)`` or any zip + npy
reader) holding

``metadata``
    A 0-d unicode array: UTF-8 JSON text with the keys

    * ``format``: ``"convexterrain.model/1"``;
    * ``estimator``: the registered estimator name (``"TRAL"``);
    * ``package_version``, ``numpy_version``: versions that wrote the file;
    * ``params``: the estimator's ``get_params()`` (rebuilds an unfitted copy);
    * ``fitted``: the fitted scalars and lists (for TRAL ``modality_sizes_``,
      ``n_features_in_``, ``objective_``, ``n_iter_``, ``converged_``, ``history_``);
    * ``modality_names``, ``terrain_names``, ``control_names``: names of the column blocks of
      X, of the terrain classes (in the order of ``classes_``) and of the columns of Y, or
      ``null`` when not given;
    * ``certificate``: the optimality certificate of the fit (for TRAL the partial-optimality
      report of :func:`convexterrain.verification.certify_partial`, its bounds on
      F − min F for V given U and U given V), or ``null``.

one array per fitted array attribute
    for TRAL ``V_`` (d, c), ``U_`` (c, r), ``intercept_`` (c,), ``x_mean_`` (d,), ``y_mean_`` (r,), ``z_mean_`` (c,),
    ``classes_`` (c,), all numeric.

Loading never unpickles (``allow_pickle=False``); a file that is not such an archive, lacks
a key, has JSON that does not parse, or arrays whose shapes disagree raises
:class:`~convexterrain.DataError` naming the file. The solver's full ``result_`` (iterates,
timings) is not stored; everything ``predict`` and ``modality_importance_`` need is.

Other estimators join with :func:`register_model` (their fitted array and scalar attribute
names, and a shape check), and ``save_model`` / ``load_model`` then serve them unchanged. The
TRAL paper's baselines (NoChar, LfD, SMAL) and the PU learners (PositiveNaiveBayes,
ElkanNoto) are registered in :mod:`convexterrain.baseline_models`, which says what their files
hold. RTILE is not a model file: it is an online agent whose state is the rover's growing
class maps and planner, learnt while it drives (``reproduce rtile``), not a fit of (X, Y).
"""

from __future__ import annotations

import importlib
import json
import os
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import atomic_write
from ._validation import MAX_MAGNITUDE
from .data.dataset import LOAD_ERRORS, MAX_LOAD_BYTES, _check_uncompressed_size
from .errors import DataError

FORMAT = "convexterrain.model/1"


@dataclass(frozen=True)
class ModelSpec:
    """What of a fitted estimator a model file holds.

    Attributes
    ----------
    cls : the estimator class (constructed as ``cls(**params)``).
    arrays : names of fitted ndarray attributes, stored as arrays.
    scalars : names of fitted JSON-serialisable attributes, stored in ``metadata["fitted"]``.
    check : ``check(estimator) -> str | None``: a message when the loaded attributes are
        inconsistent (shapes), else None.
    restore : ``restore(estimator)``: recompute derived attributes after loading.
    pack : ``pack(estimator) -> {name: ndarray}`` with exactly the names of ``arrays``, for an
        estimator whose fitted state is not plain array attributes (e.g. a scikit-learn
        object inside it); without it each array is ``getattr(estimator, name)``.
    unpack : ``unpack(estimator, arrays) -> str | None``, the inverse of ``pack``: check the
        arrays (a message when inconsistent) and set the fitted state from them.
    """

    cls: type
    arrays: tuple[str, ...]
    scalars: tuple[str, ...]
    check: Callable[[object], str | None] | None = None
    restore: Callable[[object], None] | None = None
    pack: Callable[[object], dict[str, np.ndarray]] | None = None
    unpack: Callable[[object, dict[str, np.ndarray]], str | None] | None = None


_REGISTRY: dict[str, ModelSpec] = {}
#: Estimator name -> module that registers it on import (so a file can be loaded before
#: that module was imported by hand).
_MODULES: dict[str, str] = {"TRAL": "convexterrain.model_io",
                            **{name: "convexterrain.baseline_models" for name in
                               ("NoChar", "LfD", "SMAL", "PositiveNaiveBayes", "ElkanNoto")}}


def register_model(name: str, spec: ModelSpec, module: str | None = None) -> None:
    """Make estimators of class ``spec.cls`` savable under ``name``.

    ``module`` is the module whose import performs this registration, recorded so that
    :func:`load_model` can import it on demand.
    """
    _REGISTRY[name] = spec
    if module is not None:
        _MODULES[name] = module


def _spec_for(estimator: object) -> tuple[str, ModelSpec]:
    module = _MODULES.get(type(estimator).__name__)
    if type(estimator).__name__ not in _REGISTRY and module is not None:
        importlib.import_module(module)  # registers the formats of that module's estimators
    for name, spec in _REGISTRY.items():
        if type(estimator) is spec.cls:
            return name, spec
    raise DataError(f"cannot save a {type(estimator).__name__}: no model format is registered for it "
                    f"(registered: {', '.join(_REGISTRY)})")


def _names(value: Sequence[str] | None, what: str, n: int | None) -> list[str] | None:
    if value is None:
        return None
    names = [str(v) for v in value]
    if n is not None and len(names) != n:
        raise DataError(f"{what} has {len(names)} names but the model has {n}")
    return names


def _jsonable(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if hasattr(value, "to_spec"):  # a solver object (convexterrain.solvers.base.Solver): its shorthand
        return value.to_spec()
    return value


def save_model(estimator: object, path: str | os.PathLike, *, modality_names: Sequence[str] | None = None,
               terrain_names: Sequence[str] | None = None, control_names: Sequence[str] | None = None,
               certificate: dict | None = None) -> Path:
    """Write a fitted estimator to ``path`` (format ``convexterrain.model/1``, module docstring), atomically.

    Parameters
    ----------
    estimator : a fitted, registered estimator (``TRAL``).
    path : destination; ``.npz`` is appended when missing.
    modality_names, terrain_names, control_names : optional names stored with the model so that
        ``predict`` can check a dataset's columns and label its output.
    certificate : optional JSON-serialisable optimality certificate of the fit.

    Raises
    ------
    DataError
        Unfitted or unregistered estimator, names of the wrong length, metadata that is not JSON.
    """
    name, spec = _spec_for(estimator)
    missing = [a for a in (spec.scalars if spec.pack else spec.arrays + spec.scalars) if not hasattr(estimator, a)]
    if missing:
        raise DataError(f"this {name} is not fitted (no {', '.join(missing)}); call fit first")
    arrays = ({a: np.asarray(v) for a, v in spec.pack(estimator).items()} if spec.pack
              else {a: np.asarray(getattr(estimator, a)) for a in spec.arrays})
    for a, arr in arrays.items():
        if arr.dtype.kind not in "biuf":
            raise DataError(f"{name}.{a} has dtype {arr.dtype}; only numeric arrays are stored")
    sizes = getattr(estimator, "modality_sizes_", None)
    classes = getattr(estimator, "classes_", None)
    meta = {
        "format": FORMAT,
        "estimator": name,
        "package_version": _package_version(),
        "numpy_version": np.__version__,
        "params": _jsonable(estimator.get_params()),
        "fitted": {a: _jsonable(getattr(estimator, a)) for a in spec.scalars},
        "modality_names": _names(modality_names, "modality_names", None if sizes is None else len(sizes)),
        "terrain_names": _names(terrain_names, "terrain_names", None if classes is None else len(classes)),
        "control_names": _names(control_names, "control_names", None),
        "certificate": _jsonable(certificate),
    }
    try:
        text = json.dumps(meta, sort_keys=True)
    except TypeError as exc:
        raise DataError(f"model metadata is not JSON-serialisable: {exc}") from None
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    return atomic_write(path, lambda fh: np.savez_compressed(fh, metadata=np.array(text), **arrays), binary=True)


@dataclass(frozen=True)
class LoadedModel:
    """A model read from a file: the estimator and the metadata stored with it."""

    estimator: object
    metadata: dict

    @property
    def modality_names(self) -> list[str] | None:
        return self.metadata.get("modality_names")

    @property
    def terrain_names(self) -> list[str] | None:
        return self.metadata.get("terrain_names")

    @property
    def control_names(self) -> list[str] | None:
        return self.metadata.get("control_names")

    @property
    def certificate(self) -> dict | None:
        return self.metadata.get("certificate")


def load_model(path: str | os.PathLike) -> LoadedModel:
    """Read a model file written by :func:`save_model` (never unpickles).

    Raises
    ------
    DataError
        Missing file, not a model archive, unknown format or estimator, bad JSON, missing or
        inconsistent arrays; the message names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no model file at {path}")
    try:
        return _load_model(path)
    except DataError:
        raise
    except LOAD_ERRORS as exc:  # a damaged file: never a bare traceback (fuzzed in tests/reliability)
        raise DataError(f"cannot read model file {path}: {type(exc).__name__}: {exc}") from None


def _load_model(path: Path) -> LoadedModel:
    # A small compressed file can declare terabytes: refuse before numpy allocates them.
    _check_uncompressed_size(path, MAX_LOAD_BYTES)
    try:
        with np.load(path, allow_pickle=False) as z:
            contents = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DataError(f"{path} is not a convexterrain model file (a pickle-free .npz): {exc}") from None
    # np.load hands back raw bytes for a member that is not a .npy array.
    raw = sorted(k for k, v in contents.items() if not isinstance(v, np.ndarray))
    if raw:
        raise DataError(f"{path}: member(s) {raw} are not numpy arrays")
    if "metadata" not in contents or contents["metadata"].dtype.kind != "U" or contents["metadata"].ndim != 0:
        raise DataError(f"{path} is not a convexterrain model file: no JSON 'metadata' entry")
    try:
        meta = json.loads(str(contents.pop("metadata")))
    except json.JSONDecodeError as exc:
        raise DataError(f"{path}: the model metadata is not valid JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise DataError(f"{path}: unsupported model format {found!r} (this version reads {FORMAT!r})")
    name = meta.get("estimator")
    if name not in _REGISTRY and name in _MODULES:
        importlib.import_module(_MODULES[name])
    if name not in _REGISTRY:
        raise DataError(f"{path}: unknown estimator {name!r} (known: {', '.join(_REGISTRY)})")
    spec = _REGISTRY[name]
    fitted, params = meta.get("fitted"), meta.get("params")
    if not isinstance(fitted, dict) or not isinstance(params, dict):
        raise DataError(f"{path}: metadata lacks 'params' or 'fitted'")
    missing = [a for a in spec.arrays if a not in contents] + [a for a in spec.scalars if a not in fitted]
    if missing:
        raise DataError(f"{path}: the {name} model lacks {', '.join(missing)}")
    try:
        est = spec.cls(**params)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{path}: stored parameters do not build a {name}: {exc}") from None
    for a in spec.arrays:
        arr = contents[a]
        if arr.dtype.kind not in "biuf" or (arr.dtype.kind == "f" and not np.all(np.isfinite(arr))):
            raise DataError(f"{path}: array {a} is not finite numeric data")
        if arr.dtype.kind == "f" and arr.size and float(np.max(np.abs(arr))) > MAX_MAGNITUDE:
            raise DataError(f"{path}: array {a} has entries above {MAX_MAGNITUDE:g} in magnitude")
        if not spec.unpack:
            setattr(est, a, arr)
    for a in spec.scalars:
        setattr(est, a, fitted[a])
    problem = spec.unpack(est, {a: contents[a] for a in spec.arrays}) if spec.unpack else None
    if problem is None and spec.check:
        problem = spec.check(est)
    if problem:
        raise DataError(f"{path}: inconsistent {name} model: {problem}")
    if spec.restore:
        spec.restore(est)
    return LoadedModel(estimator=est, metadata=meta)


def _package_version() -> str:
    from . import __version__

    return __version__


# ---------------------------------------------------------------------- TRAL
def _check_tral(est) -> str | None:
    try:
        sizes = tuple(int(s) for s in est.modality_sizes_)
        d = int(est.n_features_in_)
    except (TypeError, ValueError):
        return "modality_sizes_ and n_features_in_ must be integers"
    V, U = est.V_, est.U_
    if V.ndim != 2 or U.ndim != 2:
        return f"V_ and U_ must be matrices, got shapes {V.shape} and {U.shape}"
    c, r = V.shape[1], U.shape[1]
    expected = {"V_": (d, c), "U_": (c, r), "intercept_": (c,), "x_mean_": (d,), "y_mean_": (r,), "z_mean_": (c,),
                "classes_": (c,)}
    for a, shape in expected.items():
        if getattr(est, a).shape != shape:
            return f"{a} has shape {getattr(est, a).shape}, expected {shape}"
    for a in ("V_", "U_", "intercept_", "x_mean_", "y_mean_", "z_mean_"):
        arr = getattr(est, a)
        if arr.dtype.kind != "f" or not np.all(np.isfinite(arr)):
            return f"{a} must hold finite floats (dtype {arr.dtype})"
        if arr.size and float(np.max(np.abs(arr))) > MAX_MAGNITUDE:  # a fit never gets there; a damaged file can
            return f"{a} has entries above {MAX_MAGNITUDE:g} in magnitude"
    if sum(sizes) != d or min(sizes, default=0) < 1:
        return f"modality_sizes_ {sizes} do not partition d = {d} features"
    return None


def _restore_tral(est) -> None:
    from .estimators import modality_importance

    est.modality_sizes_ = tuple(int(s) for s in est.modality_sizes_)
    est.n_features_in_ = int(est.n_features_in_)
    est.history_ = [float(h) for h in est.history_]
    est.modality_importance_ = modality_importance(est.V_, est.U_, est.modality_sizes_)


def _register_tral() -> None:
    from .estimators import TRAL

    register_model("TRAL", ModelSpec(
        cls=TRAL,
        arrays=("V_", "U_", "intercept_", "x_mean_", "y_mean_", "z_mean_", "classes_"),
        scalars=("modality_sizes_", "n_features_in_", "objective_", "n_iter_", "converged_", "history_"),
        check=_check_tral, restore=_restore_tral))


_register_tral()

__all__ = ["FORMAT", "LoadedModel", "ModelSpec", "load_model", "register_model", "save_model"]
