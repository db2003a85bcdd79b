"""Resumable reproductions: each finished unit of work is saved at once, a rerun continues.

A reproduction is a loop over independent units (TRAL folds and the λ sweep, RTILE tests
and repetitions, PU tracks). :class:`Checkpoint` keeps one file per finished unit in
``OUT/checkpoint/``, written atomically (:func:`convexterrain._io.atomic_write`) as soon
as the unit finishes, so a run killed at any point (Ctrl-C, SIGTERM, SIGKILL, a power
cut) loses at most the units in progress. Rerun with the same arguments, it loads the
finished units instead of recomputing them; each unit is a deterministic function of the
run's arguments, so the results are those of an uninterrupted run (bit for bit where the
computation is deterministic, docs/reliability.md).

``OUT/checkpoint/manifest.json`` pins what the units depend on: the reproduction, its
result-changing arguments, the package version, the git revision of the code (with
``+dirty`` when tracked files differ from it) and (for TRAL) the dataset's SHA-256.
A rerun whose pins differ refuses to mix the two runs with a :class:`DataError` naming the
differences, unless ``fresh=True`` (``--fresh`` on the command line), which discards the
old units. When the reproduction has written all its outputs it calls :meth:`clear`: a
finished results directory holds results only, and the next run starts afresh.

A unit file is an ``.npz`` holding a JSON document (member ``value``, UTF-8 bytes) and
optional numpy arrays; it is read with ``allow_pickle=False`` and strict checks, so a
damaged or foreign file is a :class:`DataError` naming it, never executed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import __version__
from .._io import atomic_write
from ..data.results import load_npz, load_results
from ..errors import DataError
from ..provenance import git_revision

FORMAT = "convexterrain.checkpoint/1"
#: Arguments that change how a run is shown or scheduled, never its results; not pinned.
UNPINNED = frozenset({"out", "quiet", "no_progress", "jobs", "fresh", "func", "reproduction", "paper", "command",
                      "from_results", "merge", "debug"})
#: Largest unit file read: units are kilobytes to tens of megabytes (PU tracks).
MAX_UNIT_BYTES = 2 * 2**30
_KEY = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.=-]{0,199}")


def _plain(obj: object) -> object:
    # JSON for numpy scalars and arrays nested in a unit's value (json.dump's default hook).
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _normalise(obj: object) -> object:
    """``obj`` as it reads back from JSON (tuples become lists), so pins compare equal after a round trip."""
    return json.loads(json.dumps(obj, default=_plain))


def pins_from_args(args: argparse.Namespace, **extra: object) -> dict:
    """The run's pins: the reproduction's result-changing arguments (all but :data:`UNPINNED`) and ``extra``."""
    arguments = {k: (v if isinstance(v, str | int | float | bool | type(None) | list | tuple) else repr(v))
                 for k, v in sorted(vars(args).items()) if k not in UNPINNED}
    return {"arguments": arguments, **extra}


def array_digest(*arrays: np.ndarray) -> str:
    """SHA-256 of arrays' dtypes, shapes and bytes (pins a dataset)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class Checkpoint:
    """The finished units of one reproduction run in ``out/checkpoint`` (see the module docstring).

    Parameters
    ----------
    out : the reproduction's results directory.
    reproduction : its name (``"tral"``, ``"rtile"``, ``"pu"``).
    pins : what the units depend on, JSON-serialisable (see :func:`pins_from_args`); the
        package version and the git revision (:func:`convexterrain.provenance.git_revision`) are added.
    fresh : discard units saved under other pins (or any pins) instead of refusing.

    Raises
    ------
    DataError
        The directory holds units of a run with different pins and ``fresh`` is false, or
        its manifest is damaged.
    """

    def __init__(self, out: str | Path, reproduction: str, pins: Mapping, *, fresh: bool = False) -> None:
        self.dir = Path(out) / "checkpoint"
        # The git revision is pinned too: units computed by other code must not be mixed with this
        # code's. A "+dirty" revision cannot tell two sets of uncommitted edits apart (documented).
        self.manifest = {"format": FORMAT, "reproduction": reproduction, "package_version": __version__,
                         "git_revision": git_revision(), "pins": _normalise(dict(pins))}
        path = self.dir / "manifest.json"
        if fresh:
            self.clear()
        elif self.dir.exists():
            old = self._read_manifest(path) if path.exists() else None
            if old is None and any(self._unit_files()):
                raise DataError(f"{self.dir} holds units but no manifest.json; rerun with --fresh to discard them")
            if old is not None and old != self.manifest:
                diff = _differences(old, self.manifest)
                raise DataError(f"{self.dir} holds the finished units of a different run ({diff}); rerun with "
                                "the same arguments to resume it, with --fresh to discard it, or with another --out")
        if not path.exists():
            atomic_write(path, lambda fh: json.dump(self.manifest, fh, indent=1, sort_keys=True), binary=False)
        #: Units already finished when this run started (0 for a fresh run).
        self.resumed = len(self.done())
        if self.resumed:
            print(f"{reproduction}: resuming from {self.resumed} finished units in {self.dir} "
                  "(--fresh starts afresh)", file=sys.stderr)

    # -- units --------------------------------------------------------------------------
    def path(self, key: str) -> Path:
        """The file of unit ``key`` (letters, digits, ``_ . = -``)."""
        if not isinstance(key, str) or not _KEY.fullmatch(key):
            raise DataError(f"checkpoint unit key must match {_KEY.pattern}, got {key!r}")
        return self.dir / f"{key}.npz"

    def __contains__(self, key: str) -> bool:
        return self.path(key).is_file()

    def done(self) -> list[str]:
        """Keys of the finished units, sorted."""
        return sorted(p.stem for p in self._unit_files())

    def save(self, key: str, value: object, arrays: Mapping[str, np.ndarray] | None = None
             ) -> tuple[object, dict[str, np.ndarray]]:
        """Save unit ``key`` atomically: ``value`` as JSON (numpy scalars allowed), ``arrays`` as npz members.

        Returns the unit as it reads back from the file: a run that uses this (tuples
        turned into lists, numpy scalars into Python numbers) computes its outputs from
        exactly what a resumed run will load.
        """
        arrays = dict(arrays or {})
        if "value" in arrays:
            raise DataError("'value' is reserved for the unit's JSON document")
        doc = json.dumps({"format": FORMAT, "key": key, "value": value}, default=_plain).encode()
        members = {"value": np.frombuffer(doc, dtype=np.uint8), **{k: np.asarray(a) for k, a in arrays.items()}}
        for name, a in members.items():
            if a.dtype.hasobject:
                raise DataError(f"unit {key!r}: array {name!r} holds Python objects; only numeric arrays are saved")
        atomic_write(self.path(key), lambda fh: np.savez(fh, **members), binary=True)
        return self.load(key)

    def unit(self, key: str, compute) -> tuple[object, dict[str, np.ndarray]]:
        """Unit ``key`` as saved: loaded if it is finished, else ``compute()`` (returning a value, or
        ``(value, arrays)``) saved first."""
        if key in self:
            return self.load(key)
        out = compute()
        return self.save(key, *out) if isinstance(out, tuple) else self.save(key, out)

    def load(self, key: str) -> tuple[object, dict[str, np.ndarray]]:
        """``(value, arrays)`` of unit ``key``, as saved."""
        return load_unit(self.path(key), key)

    def clear(self) -> None:
        """Remove the checkpoint directory (the run's outputs are all written, or ``--fresh``)."""
        if self.dir.is_symlink() or self.dir.is_file():
            self.dir.unlink()
        elif self.dir.exists():
            shutil.rmtree(self.dir)

    # -- helpers ------------------------------------------------------------------------
    def _unit_files(self):
        # A writer killed by SIGKILL may leave a .tmp-* file beside the units: never a unit.
        return (p for p in self.dir.glob("*.npz") if not p.name.startswith(".tmp-")) if self.dir.is_dir() else ()

    @staticmethod
    def _read_manifest(path: Path) -> dict:
        return load_results(path)


def load_unit(path: str | Path, key: str | None = None) -> tuple[object, dict[str, np.ndarray]]:
    """Read a unit file written by :meth:`Checkpoint.save`; any damage is a :class:`DataError` naming the file."""
    path = Path(path)
    hint = "; rerun with --fresh to discard the checkpoint"
    try:
        members = load_npz(path, max_bytes=MAX_UNIT_BYTES)
    except DataError as exc:
        raise DataError(f"checkpoint unit: {exc}{hint}") from None
    raw = members.pop("value", None)
    if raw is None or raw.dtype != np.uint8 or raw.ndim != 1:
        raise DataError(f"{path} has no 'value' member of uint8 bytes: not a checkpoint unit{hint}")
    try:  # NaN and ±inf are allowed: the package's own writer emits them for undefined scores
        doc = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise DataError(f"{path}: its 'value' member is not UTF-8 JSON ({type(exc).__name__}: {exc}){hint}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or "value" not in doc \
            or (key is not None and doc.get("key") != key):
        raise DataError(f"{path} is not the checkpoint unit {key!r} of format {FORMAT}{hint}")
    return doc["value"], members


def _differences(old: Mapping, new: Mapping, prefix: str = "") -> str:
    """The keys whose values differ between two manifests, as ``key: old -> new``."""
    out = []
    for k in sorted(set(old) | set(new), key=str):
        a, b = old.get(k, "<absent>"), new.get(k, "<absent>")
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            inner = _differences(a, b, f"{prefix}{k}.")
            out += [inner] if inner else []
        elif a != b:
            out.append(f"{prefix}{k}: {a!r} -> {b!r}")
    return ", ".join(out)

