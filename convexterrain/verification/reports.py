"""Report objects shared by every check: a verdict, the figures behind it, a summary.

Every check of :mod:`convexterrain.verification` returns a :class:`Report` (or a
subclass with named fields). ``to_dict`` gives a JSON-serialisable view so scripts and
the CLI can write the evidence to disk; non-finite floats become the strings
``"inf"``, ``"-inf"`` and ``"nan"`` because JSON has no such numbers.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

import numpy as np

from .._io import atomic_write


def jsonable(obj: object) -> object:
    """Convert numpy scalars/arrays, dataclasses, tuples and non-finite floats for JSON."""
    if isinstance(obj, Report):
        return obj.to_dict()
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        x = float(obj)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    return obj


@dataclass
class Report:
    """Outcome of one check.

    Attributes
    ----------
    name : what was checked (e.g. ``"certificate[v_step]"``).
    ok : the verdict.
    summary : one human-readable line (or a few) stating the verdict and its figures.
    figures : the numbers behind the verdict (JSON-serialisable after :func:`jsonable`).
    """

    name: str
    ok: bool
    summary: str
    figures: dict = field(default_factory=dict)

    @property
    def verdict(self) -> str:
        return "PASS" if self.ok else "FAIL"

    def to_dict(self) -> dict:
        return {"name": self.name, "ok": bool(self.ok), "summary": self.summary, "figures": jsonable(self.figures)}

    def __str__(self) -> str:
        return f"[{self.verdict}] {self.name}: {self.summary}"


def fmt(x: float, digits: int = 3) -> str:
    """Compact float formatting for summaries and tables."""
    if x is None:
        return "-"
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e6:
        return f"{x:.{digits + 3}g}"
    return f"{x:.{digits}e}"


def write_json_atomic(path: str | os.PathLike, payload: object) -> Path:
    """Write ``payload`` as JSON to ``path`` atomically (a reader never sees half a report)."""

    def write(fh) -> None:
        json.dump(jsonable(payload), fh, indent=2, sort_keys=False)
        fh.write("\n")

    return atomic_write(path, write, binary=False)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    return atomic_write(path, lambda fh: fh.write(text), binary=False)
