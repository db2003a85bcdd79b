"""Near-to-far samples on the learning grid G_l (RTILE paper Secs. 2.2 and 3.4).

Remote features are stored in a cell each time it is seen (the grid projected on an image);
local features are computed for each wheel's stay in a cell, when the wheel leaves it. When
the last wheel has left a cell behind the rover and the cell holds both, it yields one sample
s_i = (F_l, F_r) (Eq. 1).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from ...errors import DataError

#: Cell size of G_l, the rover's radius: (wheel diameter + front-to-back length) / 2 (Sec. 3.5.1).
CELL_SIZE = (0.196 + 0.648) / 2


class LearningGrid:
    """The learning grid G_l and the samples it forms.

    Parameters
    ----------
    remote : str
        Name of the remote subspace.
    local : sequence of str
        Names of the local subspaces.
    cell_size : float
        S_Gl in metres (default 0.422 m).

    Notes
    -----
    Choices where the paper is silent: a cell seen in several images keeps the
    pixel-weighted mean of its patch features (each image adds evidence about the same
    ground); the several local features of a cell (one per wheel that crossed it, three
    when driving straight, Sec. 3.4) are averaged into one F_l per subspace, so that a cell
    gives one sample.
    """

    def __init__(self, remote: str, local: Sequence[str], cell_size: float = CELL_SIZE):
        if not cell_size > 0:
            raise DataError(f"cell_size must be > 0, got {cell_size}")
        self.remote, self.local, self.cell_size = remote, tuple(local), float(cell_size)
        self._rsum: dict[tuple[int, int], np.ndarray] = {}
        self._rw: dict[tuple[int, int], float] = defaultdict(float)
        self._lf: dict[tuple[int, int], dict[str, list[np.ndarray]]] = {}
        self._wheel_cell: list[tuple[int, int] | None] = []
        self._wheel_t0: list[int] = []

    def cell_of(self, xy) -> np.ndarray:
        """Integer cell (i, j) = floor(xy / S_Gl) of points (n, 2) in metres."""
        return np.floor(np.asarray(xy, dtype=float) / self.cell_size).astype(int)

    def centre(self, cells) -> np.ndarray:
        return (np.asarray(cells, dtype=float) + 0.5) * self.cell_size

    def add_remote(self, cells, F, weights) -> None:
        """Store the remote features of seen cells (weights: pixels per patch)."""
        cells = np.atleast_2d(np.asarray(cells, dtype=int))
        F = np.atleast_2d(np.asarray(F, dtype=float))
        w = np.asarray(weights, dtype=float).ravel()
        if not (len(cells) == len(F) == len(w)):
            raise DataError("add_remote: cells, features and weights differ in length")
        for c, f, wt in zip(map(tuple, cells), F, w):
            if wt > 0 and np.isfinite(f).all():
                self._rsum[c] = self._rsum.get(c, 0.0) + wt * f
                self._rw[c] += wt

    def remote_features(self, cell) -> np.ndarray | None:
        c = tuple(int(v) for v in cell)
        return self._rsum[c] / self._rw[c] if c in self._rsum else None

    def wheel_update(self, wheel_xy, t: int) -> list[tuple[int, tuple[int, int], int, int]]:
        """Track the cell of each wheel at stream index ``t``.

        Returns the stays that ended: (wheel, cell, t0, t1), the wheel having been in ``cell``
        for stream indices t0 ≤ i < t1. The caller computes the local features of that
        segment and hands them to :meth:`add_local`.
        """
        cells = [(int(c[0]), int(c[1])) for c in self.cell_of(wheel_xy)]
        if not self._wheel_cell:
            self._wheel_cell = list(cells)
            self._wheel_t0 = [t] * len(cells)
            return []
        if len(cells) != len(self._wheel_cell):
            raise DataError("the number of wheels changed")
        ended = []
        for w, c in enumerate(cells):
            if c != self._wheel_cell[w]:
                ended.append((w, self._wheel_cell[w], self._wheel_t0[w], t))
                self._wheel_cell[w], self._wheel_t0[w] = c, t
        return ended

    def add_local(self, cell, name: str, F) -> None:
        if name not in self.local:
            raise DataError(f"{name!r} is not a local subspace of this grid ({self.local})")
        c = tuple(int(v) for v in cell)
        self._lf.setdefault(c, {n: [] for n in self.local})[name].append(np.asarray(F, dtype=float).ravel())

    def harvest(self, position=None, heading: float | None = None, behind: float = 0.0,
                ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Samples of the cells that no wheel is in (and, if a pose is given, lie behind it).

        A cell is behind the rover when its centre is more than ``behind`` metres behind
        ``position`` along ``heading``. Returns (cells (n, 2), {subspace: (n, d)}); cells with
        local features but no remote ones (never seen) are dropped, as the paper requires
        both. Harvested cells give up their local features (a later crossing makes a new
        sample) and keep their remote ones.
        """
        occupied = set(self._wheel_cell)
        out_cells, feats = [], {n: [] for n in (self.remote, *self.local)}
        for c in list(self._lf):
            if c in occupied:
                continue
            if position is not None:
                d = self.centre(c) - np.asarray(position, dtype=float)
                if d @ np.array([np.cos(heading), np.sin(heading)]) > -behind:
                    continue
            lf = self._lf.pop(c)
            fr = self.remote_features(c)
            if fr is None or any(len(lf[n]) == 0 for n in self.local):
                continue
            out_cells.append(c)
            feats[self.remote].append(fr)
            for n in self.local:
                feats[n].append(np.mean(lf[n], axis=0))
        if not out_cells:
            return np.empty((0, 2), dtype=int), {n: np.empty((0, 0)) for n in feats}
        arrays = {n: np.array(v, dtype=float) for n, v in feats.items()}
        return np.array(out_cells, dtype=int).reshape(-1, 2), arrays
