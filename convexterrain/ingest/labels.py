"""``LABELS.csv``: which terrain the robot drove on, and when.

Columns ``start,end,terrain`` (a header row, then one row per segment; further columns are
ignored). ``start`` and ``end`` are seconds on the bag's clock, the same clock as the
messages' header stamps (e.g. ``1700000012.5``), and a segment is the half-open interval
``[start, end)``. Each segment is one run of the dataset (its run id is the row's index), so
cross-validation by run never puts one segment in both training and test. Segments must not
overlap.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import DataError

COLUMNS = ("start", "end", "terrain")


@dataclass(frozen=True)
class Segment:
    """One labelled stretch of a bag: ``[start, end)`` seconds on the bag's clock."""

    start: float
    end: float
    terrain: str


def read_labels(path: str | os.PathLike) -> list[Segment]:
    """Read and check a ``LABELS.csv`` (see the module docstring).

    Raises
    ------
    DataError
        Missing file or columns, a non-numeric or non-finite time, ``end <= start``, an empty
        terrain name, overlapping segments, or no segment at all; the message names the
        file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"no labels file at {path}")
    try:
        return _read_labels(path)
    except (UnicodeDecodeError, csv.Error) as exc:  # not text, or not CSV (fuzzed in tests/reliability)
        raise DataError(f"{path} is not a UTF-8 CSV file: {exc}") from None


def _read_labels(path: Path) -> list[Segment]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        if not set(COLUMNS) <= set(header):
            raise DataError(f"{path}: the header must have the columns start,end,terrain; got {','.join(header)}")
        reader.fieldnames = header
        segments = []
        for line, row in enumerate(reader, start=2):
            try:
                start, end = float(row["start"]), float(row["end"])
            except (TypeError, ValueError):
                raise DataError(f"{path}, line {line}: start and end must be numbers, got "
                                f"{row['start']!r}, {row['end']!r}") from None
            terrain = (row["terrain"] or "").strip()
            if not (math.isfinite(start) and math.isfinite(end)) or end <= start:
                raise DataError(f"{path}, line {line}: need finite start < end, got {start!r}, {end!r}")
            if not terrain:
                raise DataError(f"{path}, line {line}: empty terrain name")
            segments.append((line, Segment(start, end, terrain)))
    if not segments:
        raise DataError(f"{path}: no labelled segments")
    ordered = sorted(segments, key=lambda s: s[1].start)
    for (la, a), (lb, b) in zip(ordered, ordered[1:]):
        if b.start < a.end:
            raise DataError(f"{path}: segments on lines {la} and {lb} overlap ([{a.start}, {a.end}) and "
                            f"[{b.start}, {b.end}))")
    return [s for _, s in segments]


def write_labels(path: str | os.PathLike, segments: list[Segment]) -> Path:
    """Write segments as a ``LABELS.csv`` (atomically)."""
    from .._io import atomic_write

    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(COLUMNS)
        for s in segments:
            w.writerow([repr(float(s.start)), repr(float(s.end)), s.terrain])

    return atomic_write(path, write, binary=False)
