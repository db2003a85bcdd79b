"""``TerrainDataset``: the data a TRAL fit consumes, with validation and npz IO.

Samples are rows (scikit-learn convention; the paper stores them as columns):
X is (n, d) with its columns grouped into named modalities, Y is (n, r) expert controls,
``terrain`` is (n,) integer labels into ``terrain_names``, ``run_ids`` (n,) say which
driving run a sample came from, so that train / test splits can be made by run.
"""

from __future__ import annotations

import json
import os
import struct
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import atomic_write
from .._validation import as_float_matrix, check_modality_sizes, check_rows
from ..errors import DataError

_FORMAT = "convexterrain.TerrainDataset/1"


@dataclass(frozen=True, eq=False)
class TerrainDataset:
    """A validated multi-modal terrain dataset.

    Parameters
    ----------
    X : ndarray of shape (n, d)
        Feature vectors, one per row; columns ordered by modality (the paper's Xᵀ).
    Y : ndarray of shape (n, r) or (n,)
        Expert controls (the demonstrations; the paper's Yᵀ).
    terrain : ndarray of shape (n,)
        Integer terrain labels in ``0..len(terrain_names)-1``, or the names themselves
        (stored as their indices); every terrain must occur.
    terrain_names : sequence of str
        Name of each terrain type.
    modalities : sequence of (str, int)
        ``(name, size)`` per modality, in column order; sizes sum to d.
    run_ids : ndarray of shape (n,), optional
        Integer id of the run each sample came from (default: all zeros).
    control_names : sequence of str, optional
        Name of each column of Y (default ``y0, y1, ...``).
    meta : dict, optional
        JSON-serialisable provenance (seed, simulator parameters, ...).

    Raises
    ------
    DataError
        On any inconsistency: shapes, NaN/Inf, modality sizes, an unused terrain name, ...
    """

    X: np.ndarray
    Y: np.ndarray
    terrain: np.ndarray
    terrain_names: tuple[str, ...]
    modalities: tuple[tuple[str, int], ...]
    run_ids: np.ndarray | None = None
    control_names: tuple[str, ...] | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        X = as_float_matrix(self.X, "X")
        n, d = X.shape
        Y = as_float_matrix(self.Y, "Y", allow_1d=True)
        check_rows(Y, n, "Y")
        try:
            terrain = np.asarray(self.terrain)
            if terrain.dtype.kind == "O" and not all(isinstance(t, str) for t in terrain.tolist()):
                terrain = np.asarray(terrain.tolist())  # e.g. an object array of ints; checked below
        except (TypeError, ValueError) as exc:
            raise DataError(f"terrain must be a 1-D array of labels: {exc}") from None
        if terrain.ndim != 1 or terrain.shape[0] != n:
            raise DataError(f"terrain must have shape ({n},), got {terrain.shape}")
        if isinstance(self.terrain_names, str | bytes):
            raise DataError("terrain_names must be a sequence of names, not a single string")
        names = tuple(str(s) for s in self.terrain_names)
        if len(set(names)) != len(names):
            raise DataError(f"terrain_names has duplicates: {names}")
        if terrain.dtype.kind in "UO":
            # Labels given by name are stored as indices into terrain_names (the one label
            # rule of the package: a name is a label, and its class is its position).
            index = {name: i for i, name in enumerate(names)}
            unknown = sorted({repr(t) for t in terrain.tolist() if not (isinstance(t, str) and t in index)})
            if unknown:
                raise DataError(f"terrain labels {unknown[:5]} are not in terrain_names {list(names)}")
            terrain = np.array([index[t] for t in terrain.tolist()], dtype=np.int64)
        if terrain.dtype.kind not in "iu":
            raise DataError(f"terrain labels must be integers (indices into terrain_names) or names, got dtype "
                            f"{terrain.dtype}")
        if terrain.min() < 0 or terrain.max() >= len(names):
            raise DataError(f"terrain labels must lie in 0..{len(names) - 1}, got {terrain.min()}..{terrain.max()}")
        counts = np.bincount(terrain, minlength=len(names))
        for i, k in enumerate(counts):
            if k == 0:
                raise DataError(f"terrain '{names[i]}' (label {i}) has no samples")
        try:
            mods = tuple((str(name), int(size)) for name, size in self.modalities)
        except (TypeError, ValueError):
            raise DataError("modalities must be a sequence of (name, size) pairs") from None
        check_modality_sizes([s for _, s in mods], d)
        if len({m for m, _ in mods}) != len(mods):
            raise DataError(f"modality names must be unique: {[m for m, _ in mods]}")
        run_ids = np.zeros(n, dtype=np.int64) if self.run_ids is None else np.asarray(self.run_ids)
        if run_ids.shape != (n,) or run_ids.dtype.kind not in "iu":
            raise DataError(f"run_ids must be integers of shape ({n},), got {run_ids.dtype} {run_ids.shape}")
        controls = (
            tuple(f"y{k}" for k in range(Y.shape[1]))
            if self.control_names is None
            else tuple(str(s) for s in self.control_names)
        )
        if len(controls) != Y.shape[1]:
            raise DataError(f"control_names has {len(controls)} names but Y has {Y.shape[1]} columns")
        try:
            json.dumps(self.meta)
        except TypeError as exc:
            raise DataError(f"meta must be JSON-serialisable: {exc}") from None
        for attr, value in [
            ("X", X),
            ("Y", Y),
            ("terrain", terrain.astype(np.int64)),
            ("terrain_names", names),
            ("modalities", mods),
            ("run_ids", run_ids.astype(np.int64)),
            ("control_names", controls),
            ("meta", dict(self.meta)),
        ]:
            object.__setattr__(self, attr, value)

    # ------------------------------------------------------------------ views
    @property
    def n_samples(self) -> int:
        return self.X.shape[0]

    @property
    def modality_sizes(self) -> tuple[int, ...]:
        return tuple(s for _, s in self.modalities)

    @property
    def modality_names(self) -> tuple[str, ...]:
        return tuple(m for m, _ in self.modalities)

    @property
    def Z(self) -> np.ndarray:
        """One-hot terrain matrix (n, c)."""
        Z = np.zeros((self.n_samples, len(self.terrain_names)))
        Z[np.arange(self.n_samples), self.terrain] = 1.0
        return Z

    def subset(self, mask: np.ndarray) -> TerrainDataset:
        """Rows selected by a boolean mask or index array; terrain names are kept only if used.

        Labels are re-numbered to ``0..c'-1`` over the terrains that remain (needed for the
        unfamiliar-terrain protocol, where one terrain is left out of training).
        """
        idx = np.arange(self.n_samples)[np.asarray(mask)]
        if idx.size == 0:
            raise DataError("subset selects no samples")
        used = np.unique(self.terrain[idx])
        remap = -np.ones(len(self.terrain_names), dtype=np.int64)
        remap[used] = np.arange(used.size)
        return TerrainDataset(
            X=self.X[idx],
            Y=self.Y[idx],
            terrain=remap[self.terrain[idx]],
            terrain_names=tuple(self.terrain_names[i] for i in used),
            modalities=self.modalities,
            run_ids=self.run_ids[idx],
            control_names=self.control_names,
            meta=self.meta,
        )

    def __repr__(self) -> str:
        mods = ", ".join(f"{m}:{s}" for m, s in self.modalities)
        return (
            f"TerrainDataset(n={self.n_samples}, d={self.X.shape[1]}, r={self.Y.shape[1]}, "
            f"terrains={list(self.terrain_names)}, modalities=[{mods}], runs={np.unique(self.run_ids).size})"
        )

    # --------------------------------------------------------------------- IO
    def save(self, path: str | os.PathLike) -> Path:
        """Write the dataset as a compressed ``.npz`` (no pickled objects), atomically.

        Strings are stored as fixed-width unicode arrays and ``meta`` as JSON text, so
        :func:`load_dataset` reads the file with ``allow_pickle=False``.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
        return atomic_write(path, self._write_npz, binary=True)

    def _write_npz(self, fh: object) -> None:
        arrays = {
            "format": np.array(_FORMAT),
            "X": self.X,
            "Y": self.Y,
            "terrain": self.terrain,
            "terrain_names": np.array(self.terrain_names, dtype=str),
            "modality_names": np.array(self.modality_names, dtype=str),
            "modality_sizes": np.array(self.modality_sizes, dtype=np.int64),
            "run_ids": self.run_ids,
            "control_names": np.array(self.control_names, dtype=str),
            "meta": np.array(json.dumps(self.meta, sort_keys=True)),
        }
        np.savez_compressed(fh, **arrays)


#: Exceptions that reading a hostile or damaged file can raise inside numpy, zipfile, zlib
#: and json; each is turned into a DataError naming the file. Anything else is a bug.
LOAD_ERRORS = (OSError, ValueError, KeyError, TypeError, EOFError, IndexError, OverflowError, MemoryError,
               RecursionError, UnicodeError, zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, struct.error,
               RuntimeError, SyntaxError, tokenize.TokenError)  # RuntimeError: zipfile, encrypted member


def _member(f: np.lib.npyio.NpzFile, key: str, kinds: str, ndim: int, path: Path) -> np.ndarray:
    """Array ``key`` of an opened npz, checked for dtype kind and dimension before it is used."""
    a = f[key]
    if not isinstance(a, np.ndarray):  # NpzFile returns the raw bytes of a member that is not .npy
        raise DataError(f"{path}: member {key!r} is not a numpy array")
    if a.dtype.kind not in kinds or a.ndim != ndim:
        raise DataError(f"{path}: member {key!r} has dtype {a.dtype} and {a.ndim} dimension(s); expected "
                        f"{ndim}-D of kind {kinds!r}")
    return a


#: Largest total uncompressed size of a dataset file that :func:`load_dataset` reads by
#: default (4 GiB): a small compressed file can declare gigabytes of zeros.
MAX_LOAD_BYTES = 4 * 2**30


def _check_uncompressed_size(path: Path, max_bytes: int) -> None:
    if not zipfile.is_zipfile(path):
        return  # np.load reports what it is
    with zipfile.ZipFile(path) as z:
        total = sum(info.file_size for info in z.infolist())
    if total > max_bytes:
        raise DataError(f"{path} expands to {total / 2**30:.2f} GiB, above max_bytes = {max_bytes / 2**30:.2f} GiB; "
                        "pass a larger max_bytes to load it")


def load_dataset(path: str | os.PathLike, *, max_bytes: int = MAX_LOAD_BYTES) -> TerrainDataset:
    """Read a dataset written by :meth:`TerrainDataset.save` (never unpickles anything).

    Every member is checked for its dtype and shape before use, and ``meta`` must be a JSON
    object; a damaged, foreign or hostile file gives a :class:`DataError` naming the file
    and the problem (fuzzed in ``tests/reliability/test_file_fuzzing.py``).

    Parameters
    ----------
    path : path of the ``.npz``.
    max_bytes : refuse files whose members expand to more than this many bytes.

    Raises
    ------
    DataError
        If the file is missing, is not a convexterrain dataset, or fails validation.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no dataset at {path}" if not path.exists() else f"{path} is not a file")
    try:
        _check_uncompressed_size(path, max_bytes)
        f = np.load(path, allow_pickle=False)
    except LOAD_ERRORS as exc:
        raise DataError(f"cannot read dataset {path}: {type(exc).__name__}: {exc}") from None
    if not isinstance(f, np.lib.npyio.NpzFile):  # a bare .npy array
        raise DataError(f"{path} is a single .npy array, not a convexterrain dataset (.npz)")
    try:
        with f:
            files = set(f.files)
            need = {"format", "X", "Y", "terrain", "terrain_names", "modality_names", "modality_sizes", "run_ids"}
            if not need <= files:
                raise DataError(f"{path} is not a convexterrain dataset: missing {sorted(need - files)}")
            fmt = _member(f, "format", "U", 0, path)
            if str(fmt) != _FORMAT:
                raise DataError(f"{path}: unknown format {str(fmt)[:80]!r}, expected {_FORMAT!r}")
            meta = {}
            if "meta" in files:
                meta = json.loads(str(_member(f, "meta", "U", 0, path)))
                if not isinstance(meta, dict):
                    raise DataError(f"{path}: meta must be a JSON object, got {type(meta).__name__}")
            return TerrainDataset(
                X=_member(f, "X", "fiub", 2, path),
                Y=_member(f, "Y", "fiub", 2, path),
                terrain=_member(f, "terrain", "iu", 1, path),
                terrain_names=tuple(_member(f, "terrain_names", "U", 1, path).tolist()),
                modalities=tuple(zip(_member(f, "modality_names", "U", 1, path).tolist(),
                                     _member(f, "modality_sizes", "iu", 1, path).tolist(), strict=True)),
                run_ids=_member(f, "run_ids", "iu", 1, path),
                control_names=tuple(_member(f, "control_names", "U", 1, path).tolist())
                if "control_names" in files else None,
                meta=meta,
            )
    except DataError as exc:
        msg = str(exc)
        raise DataError(msg if str(path) in msg else f"{path}: {msg}") from None
    except LOAD_ERRORS as exc:
        raise DataError(f"cannot read dataset {path}: {type(exc).__name__}: {exc}") from None
