"""E*-style navigation function: an interpolated wavefront from the goal (RTILE paper Sec. 2.8).

The navigation function T solves the discrete Eikonal equation |∇T| = c on the grid, with
T(goal) = 0. Each cell is updated from the eight triangles formed by one of its four axial
neighbours a and an adjacent diagonal neighbour b, the path leaving the cell towards a point
on the edge a–b whose value is interpolated linearly between T(a) and T(b). This is the
interpolation of Field D* and of fast marching on the 8-neighbour stencil, to which E*
(Philippsen 2006) is equivalent in its functions (paper footnote 4). Unlike 8-connected
Dijkstra, a wavefront may leave a cell in any direction, so paths are not biased to 45°.

For one triangle, with cost c of the cell (unit cell size) and d = T(a) − T(b), minimising
c·√(1 + s²) + T(a) − s·d over the edge parameter s ∈ [0, 1] gives

* d ≤ 0:            T = T(a) + c                 (leave straight towards a),
* d ≥ c/√2:         T = T(b) + c·√2              (leave diagonally towards b),
* otherwise:        T = T(a) + √(c² − d²).

In every case T − T(a) ≥ c/√2 and T − T(b) ≥ c for the vertices that are used, so a cell x
depends only on cells whose value is smaller than its own by at least c(x)/√2. The march
uses that: instead of a heap that accepts one cell at a time, it accepts at once every cell
x of the narrow band whose tentative value is below m + c(x)/√2, m the band minimum. Those
cells are final: their parents lie below m, hence were accepted, and every cell not yet
accepted has a value of at least m (Tsitsiklis' bucket argument, with a per-cell bucket
width). Each step is a handful of vectorised numpy operations on the band, so a
1000 × 1000 grid takes about two thousand steps, not a million heap operations.

The cost of the path segment inside a cell is the cost of the cell being left (the
"slowness" of fast marching, node-centred as in E*). The cost of the goal cell is not used.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from .._validation import as_real_array
from ..errors import DataError

_SQRT2 = float(np.sqrt(2.0))


def _check_cost(cost) -> np.ndarray:
    cost = as_real_array(cost, "cost", allow_nan=True, allow_inf=True)  # NaN gets its own message below
    if cost.ndim != 2 or min(cost.shape) < 1:
        raise DataError(f"cost must be a non-empty 2-D grid (H, W), got shape {cost.shape}")
    if np.isnan(cost).any():
        raise DataError("cost contains NaN; use np.inf for obstacles")
    if (cost <= 0).any():
        raise DataError("cost must be > 0 in every cell (np.inf marks an obstacle)")
    if np.isneginf(cost).any():
        raise DataError("cost contains -inf")
    return cost


def _check_cell(cell, shape: tuple[int, int], what: str) -> tuple[int, int]:
    try:
        r, c = cell
    except (TypeError, ValueError):
        raise DataError(f"{what} must be a (row, col) pair, got {cell!r}") from None
    try:
        integral = float(r) == int(r) and float(c) == int(c)
    except (TypeError, ValueError, OverflowError):  # strings, NaN, inf
        integral = False
    if isinstance(r, bool | np.bool_) or isinstance(c, bool | np.bool_) or not integral:
        raise DataError(f"{what} must be integer cell indices, got {cell!r}")
    r, c = int(r), int(c)
    if not (0 <= r < shape[0] and 0 <= c < shape[1]):
        raise DataError(f"{what} {cell!r} lies outside the grid of shape {shape}")
    return r, c


class _Stencil:
    """Flat-index geometry of the grid padded by one ring of obstacle cells."""

    def __init__(self, shape: tuple[int, int]):
        self.shape = shape
        self.wp = shape[1] + 2
        wp = self.wp
        n, s, w, e = -wp, wp, -1, 1
        # the eight triangles: (axial neighbour, adjacent diagonal neighbour)
        self.axial = np.array([n, n, s, s, w, w, e, e])
        self.diag = np.array([n + w, n + e, s + w, s + e, n + w, s + w, n + e, s + e])
        self.ring = np.array([n, s, w, e, n + w, n + e, s + w, s + e])

    def pad(self, a: np.ndarray, fill: float) -> np.ndarray:
        return np.pad(a, 1, constant_values=fill).ravel()

    def unpad(self, flat: np.ndarray) -> np.ndarray:
        h, w = self.shape
        return flat.reshape(h + 2, w + 2)[1:-1, 1:-1]

    def flat(self, r: int, c: int) -> int:
        return (r + 1) * self.wp + (c + 1)


def _update(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Triangle update from the axial value a and the diagonal value b, cost c (module docstring).

    The three cases in one expression: clamping a to at most b + c/√2 turns the diagonal case
    into the boundary of the interior one, and d = max(a − b, 0) turns the straight case into
    d = 0. Infinite vertices need no special case: a = inf gives b + c·√2, b = inf gives
    a + c; both inf give nan, which the callers drop.
    """
    with np.errstate(invalid="ignore"):
        ac = np.minimum(a, b + c / _SQRT2)
        d = np.maximum(ac - b, 0.0)
        return ac + np.sqrt(c * c - d * d)


def _triangle_values(idx: np.ndarray, Ta: np.ndarray, cost: np.ndarray, st: _Stencil) -> np.ndarray:
    """The eight triangle updates of cells ``idx`` from the values ``Ta``, shape (n, 8)."""
    out = _update(Ta[idx[:, None] + st.axial], Ta[idx[:, None] + st.diag], cost[idx][:, None])
    return np.where(np.isnan(out), np.inf, out)


def _cell_values(idx: np.ndarray, Ta: np.ndarray, cost: np.ndarray, st: _Stencil) -> np.ndarray:
    """min over the eight triangles of :func:`_triangle_values`, computed from four.

    A triangle update is non-decreasing in each of its two vertex values, so for each axial
    neighbour only the smaller of its two adjacent diagonals can give the minimum.
    """
    base = idx[:, None]
    a = Ta[base + st.axial[::2]]  # N, S, W, E
    b = np.minimum(Ta[base + st.diag[::2]], Ta[base + st.diag[1::2]])
    out = np.fmin.reduce(_update(a, b, cost[idx][:, None]), axis=1)  # fmin skips nan (both vertices inf)
    return np.where(np.isnan(out), np.inf, out)


def _dedupe(idx: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The distinct values of ``idx`` without sorting (``pos`` is scratch space of grid size)."""
    k = np.arange(idx.size)
    pos[idx] = k
    return idx[pos[idx] == k]


def _march(Tt: np.ndarray, Ta: np.ndarray, cost: np.ndarray, free: np.ndarray, band: np.ndarray,
           st: _Stencil) -> np.ndarray:
    """Bucketed fast marching from the tentative values ``Tt`` of the ``band`` cells.

    ``Ta`` holds the values usable as triangle vertices (final, or frozen from a previous
    solution in incremental replanning); cells not yet settled are inf there. Returns the
    flat indices of the cells settled by this march. Both arrays are updated in place.
    """
    # A band cell x is final once Tt(x) − c(x)/√2 < m; the key keeps that left side.
    width = cost / _SQRT2 * (1.0 - 1e-9)  # the factor absorbs rounding
    with np.errstate(invalid="ignore"):  # inf − inf on obstacles, whose key is never read
        key = Tt - width
    pos = np.empty(Tt.shape, dtype=np.intp)
    open_ = free.copy()  # free and not yet final in this march
    inband = np.zeros(Tt.shape, dtype=bool)
    band = np.unique(band)
    inband[band] = True
    settled = []
    while band.size:
        m = Tt[band].min()
        if not np.isfinite(m):
            break
        take = key[band] < m
        new = band[take]
        band = band[~take]
        inband[new] = False
        open_[new] = False
        Ta[new] = Tt[new]
        settled.append(new)
        nb = (new[:, None] + st.ring).ravel()
        nb = nb[open_[nb]]
        if nb.size == 0:
            continue
        nb = _dedupe(nb, pos)
        val = _cell_values(nb, Ta, cost, st)
        better = val < Tt[nb]
        nb, val = nb[better], val[better]
        Tt[nb] = val
        key[nb] = val - width[nb]
        add = nb[~inband[nb]]
        inband[add] = True
        band = np.concatenate([band, add])
    return np.concatenate(settled) if settled else np.empty(0, dtype=np.intp)


def navigation_function(cost, goal) -> np.ndarray:
    """Path cost from every cell to ``goal``: the E* navigation function (Sec. 2.8).

    Parameters
    ----------
    cost : array_like, shape (H, W)
        Cost of traversing each cell per cell length, > 0; ``np.inf`` marks an obstacle.
        (RTILE's propagation speed r(c_e) of Eq. (26) enters as ``cost = 1 / r``.)
    goal : (int, int)
        Goal cell (row, col); it must not be an obstacle.

    Returns
    -------
    T : ndarray, shape (H, W)
        Interpolated wavefront value (path cost to the goal, in cost × cells); ``np.inf``
        where the goal cannot be reached.

    Raises
    ------
    DataError
        For a cost grid that is not 2-D, has NaN or non-positive values, or a goal outside
        the grid or on an obstacle.
    """
    return IncrementalNavigation(cost, goal).value


class IncrementalNavigation:
    """A navigation function that is repaired, not recomputed, when cell costs change.

    After :meth:`set_cost`, only the cells whose value may change are re-marched: the
    cells whose optimal path crosses a cell whose cost rose (the descendants of those cells
    in the graph of triangle parents; their values are discarded and recomputed), and the
    cells reached by the lowered wave spreading from cells whose cost fell. Every other cell
    keeps its value, which stays exact because its parents and its cost are unchanged. The
    result equals :func:`navigation_function` on the new costs (tested to rounding).

    Attributes
    ----------
    value : ndarray (H, W)
        The current navigation function.
    n_updated_ : int
        Cells re-marched by the last computation (H·W for the first one).
    """

    def __init__(self, cost, goal):
        cost = _check_cost(cost)
        self._st = _Stencil(cost.shape)
        self.goal = _check_cell(goal, cost.shape, "goal")
        if not np.isfinite(cost[self.goal]):
            raise DataError(f"goal {self.goal} is an obstacle (infinite cost)")
        st = self._st
        self._cost = st.pad(cost, np.inf)
        self._free = np.isfinite(self._cost)
        g = st.flat(*self.goal)
        self._T = np.full(self._cost.shape, np.inf)
        self._T[g] = 0.0
        Ta = np.full(self._cost.shape, np.inf)
        settled = _march(self._T, Ta, self._cost, self._free, np.array([g]), st)
        self.n_updated_ = int(settled.size)
        self._parents: np.ndarray | None = None

    @property
    def value(self) -> np.ndarray:
        return self._st.unpad(self._T).copy()

    @property
    def cost(self) -> np.ndarray:
        return self._st.unpad(self._cost).copy()

    def _parent_table(self, idx: np.ndarray) -> np.ndarray:
        """The vertices of the triangle that gives each cell of ``idx`` its value, (n, 2); -1 if unused."""
        st = self._st
        vals = _triangle_values(idx, self._T, self._cost, st)
        k = vals.argmin(axis=1)
        a = idx + st.axial[k]
        b = idx + st.diag[k]
        d = self._T[a] - self._T[b]
        c = self._cost[idx]
        with np.errstate(invalid="ignore"):
            use_a = ~(d >= c / _SQRT2)
            use_b = d > 0
        out = np.stack([np.where(use_a, a, -1), np.where(use_b, b, -1)], axis=1)
        out[~np.isfinite(vals.min(axis=1))] = -1
        out[idx == st.flat(*self.goal)] = -1
        return out

    def _descendants(self, seeds: np.ndarray) -> np.ndarray:
        """Cells whose value depends, through triangle parents, on a cell of ``seeds`` (seeds included)."""
        n = self._T.size
        if self._parents is None:
            self._parents = np.full((n, 2), -1, dtype=np.intp)
            cells = np.flatnonzero(self._free)
            self._parents[cells] = self._parent_table(cells)
        child = np.repeat(np.arange(n), 2)
        parent = self._parents.ravel()
        keep = parent >= 0
        rows = np.concatenate([parent[keep], np.full(seeds.size, n)])
        cols = np.concatenate([child[keep], seeds])
        graph = csr_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n + 1, n + 1))
        order = breadth_first_order(graph, n, directed=True, return_predecessors=False)
        return order[order < n]

    def set_cost(self, cost) -> np.ndarray:
        """Replace the cost grid and repair the navigation function; returns the new value."""
        cost = _check_cost(cost)
        st = self._st
        if cost.shape != st.shape:
            raise DataError(f"new cost has shape {cost.shape}, the planner was built for {st.shape}")
        if not np.isfinite(cost[self.goal]):
            raise DataError(f"goal {self.goal} is an obstacle (infinite cost)")
        new = st.pad(cost, np.inf)
        changed = np.flatnonzero(new != self._cost)
        if changed.size == 0:
            self.n_updated_ = 0
            return self.value
        g = st.flat(*self.goal)
        with np.errstate(invalid="ignore"):
            raised = changed[~(new[changed] < self._cost[changed])]
        lowered = changed[new[changed] < self._cost[changed]]
        stale = self._descendants(raised) if raised.size else raised
        stale = stale[stale != g]
        self._cost = new
        self._free = np.isfinite(new)
        self._T[stale] = np.inf
        # Seeds: stale cells next to a kept value, and cells whose cost fell. Their
        # tentative values come from the kept values; _march lowers any kept value that
        # the new wave improves on and settles it in order.
        ring = (stale[:, None] + st.ring).ravel()
        seeds = np.unique(np.concatenate([stale, ring[self._free[ring]], lowered[self._free[lowered]]]))
        seeds = seeds[self._free[seeds] & (seeds != g)]
        Ta = self._T.copy()
        tent = _cell_values(seeds, Ta, new, st) if seeds.size else np.empty(0)
        improves = tent < self._T[seeds]
        self._T[seeds[improves]] = tent[improves]
        settled = _march(self._T, Ta, new, self._free, seeds[improves], st)
        self.n_updated_ = int(np.union1d(settled, stale).size)
        touched = np.union1d(settled, stale)
        if self._parents is not None and touched.size:
            around = np.unique((touched[:, None] + np.append(st.ring, 0)).ravel())
            around = around[(around >= 0) & (around < self._T.size)]
            self._parents[around] = -1
            ok = around[self._free[around]]
            self._parents[ok] = self._parent_table(ok)
        return self.value
