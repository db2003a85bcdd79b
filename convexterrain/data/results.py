"""Reading results files (JSON reports and manifests) as data, never as code.

The writers of the package (``verification.reports.write_json_atomic`` and the scripts of
``verification/``) emit plain JSON objects in which non-finite floats are the strings
``"inf"``, ``"-inf"`` and ``"nan"``. :func:`load_results` reads such a file strictly: a
file that is not UTF-8 JSON, holds the non-standard constants ``NaN``/``Infinity``,
repeats a key, nests deeper than Python can parse, or is not an object at top level is
refused with a :class:`~convexterrain.errors.DataError` naming the file and the problem.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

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
