"""Reading results files (JSON reports and manifests) as data, never as code.

The writers of the package (``verification.reports.write_json_atomic`` and the scripts of
``verification/``) emit plain JSON objects in which non-finite floats are the strings
``"inf"``, ``"-inf"`` and ``"nan"``. :func:`load_results` reads such a file strictly: a
file that is not UTF-8 JSON, holds the non-standard constants ``NaN``/``Infinity``,
repeats a key, nests deeper than Python can parse, or is not an object at top level is
refused with a :class:`~convexterrain.errors.DataError` naming the file and the problem.
:func:`load_csv` reads the CSV results tables the same way: UTF-8, one header, every row
as wide as the header, the columns a reader needs present; :func:`load_npz` reads an
``.npz`` of numeric arrays (no pickles, a bounded uncompressed size).
"""

from __future__ import annotations

import csv
import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import DataError

#: Largest results file read by default: reports are kilobytes; anything far larger is not one.
MAX_RESULTS_BYTES = 64 * 2**20


def _no_duplicates(pairs: list[tuple[str, object]]) -> dict:
    keys = [k for k, _ in pairs]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise DataError(f"key {dup!r} appears twice in one object")
    return dict(pairs)


def _no_constants(name: str) -> object:
    raise DataError(f"non-standard JSON constant {name} (the writers store non-finite numbers as strings)")


def parse_results(data: bytes, source: str = "<bytes>") -> dict:
    """Parse the bytes of a results file (see the module docstring); ``source`` names it in errors."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(f"{source} is not UTF-8 text: {exc}") from None
    try:
        obj = json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constants)
    except DataError as exc:
        raise DataError(f"{source}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise DataError(f"{source} is not valid JSON: {exc}") from None
    except RecursionError:
        raise DataError(f"{source} nests JSON deeper than can be read") from None
    if not isinstance(obj, dict):
        raise DataError(f"{source} must hold a JSON object at top level, got {type(obj).__name__}")
    return obj


def load_results(path: str | os.PathLike, *, require: Sequence[str] = (), max_bytes: int = MAX_RESULTS_BYTES) -> dict:
    """Read a JSON results file written by the package.

    Parameters
    ----------
    path : the ``.json`` file.
    require : top-level keys that must be present (e.g. ``("script", "ok")``).
    max_bytes : refuse larger files.

    Raises
    ------
    DataError
        Missing or unreadable file, too large, not strict JSON, not an object, or a
        required key absent.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no results file at {path}" if not path.exists() else f"{path} is not a file")
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise DataError(f"{path} has {size} bytes, above max_bytes = {max_bytes}; not a results file")
        data = path.read_bytes()
    except OSError as exc:
        raise DataError(f"cannot read results file {path}: {exc}") from None
    obj = parse_results(data, str(path))
    missing = [k for k in require if k not in obj]
    if missing:
        raise DataError(f"{path} lacks the key(s) {missing}")
    return obj


def load_csv(path: str | os.PathLike, *, require: Sequence[str] = (), max_bytes: int = MAX_RESULTS_BYTES
             ) -> list[dict[str, str]]:
    """The rows of a CSV results table as dicts of strings (the caller parses the values).

    Raises
    ------
    DataError
        Missing or unreadable file, too large, not UTF-8, not CSV (a NUL byte, an
        unterminated quote, an over-long field), an empty, repeated or missing header
        column, or a row narrower or wider than the header; the message names the file
        and, for a row, its line.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no results table at {path}" if not path.exists() else f"{path} is not a file")
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise DataError(f"{path} has {size} bytes, above max_bytes = {max_bytes}; not a results table")
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if not header or any(not h for h in header) or len(set(header)) != len(header):
                raise DataError(f"{path}: the first line must name each column once, got {header}")
            missing = [k for k in require if k not in header]
            if missing:
                raise DataError(f"{path} lacks the column(s) {missing}")
            rows = []
            for values in reader:
                if len(values) != len(header):
                    raise DataError(f"{path}, line {reader.line_num}: {len(values)} fields under a header of "
                                    f"{len(header)}")
                rows.append(dict(zip(header, values)))
    except UnicodeDecodeError as exc:
        raise DataError(f"{path} is not UTF-8 text: {exc}") from None
    except csv.Error as exc:
        raise DataError(f"{path} is not a CSV table: {exc}") from None
    except OSError as exc:
        raise DataError(f"cannot read results table {path}: {exc}") from None
    return rows


def load_npz(path: str | os.PathLike, *, max_bytes: int = 2 * 2**30) -> dict[str, np.ndarray]:
    """Every member of an ``.npz`` results file, each a numeric (bool, int or float) array.

    Raises
    ------
    DataError
        Missing file, not a zip of ``.npy`` members, members that expand beyond
        ``max_bytes`` (checked before anything is inflated), a pickled or non-numeric member;
        names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no results file at {path}" if not path.exists() else f"{path} is not a file")
    try:
        with zipfile.ZipFile(path) as z:  # sizes from the central directory, before anything is inflated
            total = sum(i.file_size for i in z.infolist())
        if total > max_bytes:
            raise DataError(f"{path} expands to {total} bytes, above max_bytes = {max_bytes}")
        with np.load(path, allow_pickle=False) as npz:
            members = {name: npz[name] for name in npz.files}
    except DataError:
        raise
    except Exception as exc:  # zipfile, zlib, numpy's format parser and the OS raise many types for damaged files
        raise DataError(f"cannot read {path} as an .npz of arrays: {type(exc).__name__}: {exc}") from None
    for name, a in members.items():  # np.load returns the raw bytes of a member that is no .npy file
        if not isinstance(a, np.ndarray) or a.dtype.kind not in "biuf":
            raise DataError(f"{path}: member {name!r} is not a numeric array ({getattr(a, 'dtype', type(a))})")
    return members
