"""RTILE's onboard loop (Algorithm 1 of Krebs et al. 2010) on the simulated rover.

The agent sees only what the rover's sensors give: the IMU and suspension streams, camera
images with the ground point of each pixel (the grid overlaid on the image from the rover's
pose, Sec. 3.5.1), and its own pose. It forms near-to-far samples on G_l, learns them in
batches at the waypoints, predicts the softness of the cells it sees from their appearance
(Eq. 10), turns the prediction into E* propagation speeds (Eqs. 26–28, Sec. 3.5.3), replans
and follows the trace (Eqs. 16–18).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..baselines.rtile import CELL_SIZE, RTILE, LearningGrid, Subspace
from ..errors import DataError
from ..features.rover import angular_acceleration, bumpiness, lowpass, patch_appearance, softness, suspension_signal
from ..planning import IncrementalNavigation, trace
from ..planning.costs import (
    EPSILON,
    LAMBDA_LE,
    RunningMidrange,
    predicted_cost,
    process_prediction,
    speed_to_cost,
)
from ..planning.follower import FollowerGains, PathFollower
from ..sim.rover import Rover

#: Feature ranges of the three subspaces; the unknown class is uniform on them (Eq. 11).
#: Appearance: Eq. (25) lies in [−1, 1]². Softness and bumpiness: the ranges of mean
#: absolute angular acceleration (rad/s²) and suspension deviation (rad) the learner is
#: built for: a few times the largest values the paper reports for the CRAB on flat ground
#: (Table 4: 0.42 rad/s²; sticks of 2.4 cm under a 0.324 m bogie: ~0.07 rad).
BOUNDS = {
    "appearance": [[-1.0, 1.0], [-1.0, 1.0]],
    "softness": [[0.0, 2.0], [0.0, 2.0]],
    "bumpiness": [[0.0, 0.05]],
}
#: N of Sec. 2.6: similar unknown samples needed to create a class.
N_NEW = 5
#: Fewest pixels of a patch (G_l cell) and of a sub-patch (G_e cell, dual resolution).
MIN_PIXELS, MIN_SUBPIXELS = 20, 4
#: Fewest IMU samples in a wheel's stay in a cell for it to give local features.
MIN_SEGMENT = 5
#: Initial E* propagation speed r(c_e) of every cell: halfway in Λ ∈ [0, 1] (Eq. 14), so
#: predictions can raise or lower it.
R0 = 0.5


def _unique_rows(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(cells, axis=0, return_inverse=True) for integer (n, 2) arrays, through 1-D keys."""
    lo = cells.min(axis=0)
    span = cells[:, 1].max() - lo[1] + 1
    keys = (cells[:, 0] - lo[0]) * span + (cells[:, 1] - lo[1])
    uk, inv = np.unique(keys, return_inverse=True)
    return np.stack([uk // span + lo[0], uk % span + lo[1]], axis=1), inv.ravel()


def transition_cells(classes: np.ndarray) -> np.ndarray:
    """G_l cells of the unknown class 0 whose 4-neighbours hold two different known classes (Sec. 3.6).

    ``classes`` is the remote class of each G_l cell of one image, −1 where not seen.
    Returns (n, 2) cell indices; these cells are predicted at the resolution of G_e.
    """
    c = np.pad(np.asarray(classes), 1, constant_values=-1)
    nb = np.stack([c[:-2, 1:-1], c[2:, 1:-1], c[1:-1, :-2], c[1:-1, 2:]])
    known = nb > 0
    big = np.where(known, nb, np.iinfo(nb.dtype).max).min(axis=0)
    small = np.where(known, nb, -1).max(axis=0)
    two = known.any(axis=0) & (big != small)
    return np.argwhere((c[1:-1, 1:-1] == 0) & two)


def make_model(n_new: int = N_NEW) -> RTILE:
    """The three subspaces of Sec. 3.4: appearance (remote), softness and bumpiness (local)."""
    return RTILE([Subspace("appearance", BOUNDS["appearance"], kind="remote", n_new=n_new),
                  Subspace("softness", BOUNDS["softness"], n_new=n_new),
                  Subspace("bumpiness", BOUNDS["bumpiness"], n_new=n_new)])


def softness_metric(F) -> np.ndarray:
    """M_RTI of Eq. (29): the norm of the softness features (smaller vibrations are better)."""
    return np.linalg.norm(np.atleast_2d(F), axis=1)


@dataclass
class Area:
    """The planning area, aligned with G_l: G_l cells i0 ≤ i < i1 (x), j0 ≤ j < j1 (y)."""

    i0: int
    i1: int
    j0: int
    j1: int

    @classmethod
    def around(cls, x0: float, x1: float, y0: float, y1: float) -> Area:
        s = CELL_SIZE
        return cls(int(np.floor(x0 / s)), int(np.ceil(x1 / s)), int(np.floor(y0 / s)), int(np.ceil(y1 / s)))

    @property
    def shape_l(self) -> tuple[int, int]:
        return self.i1 - self.i0, self.j1 - self.j0

    @property
    def shape_e(self) -> tuple[int, int]:
        return self.shape_l[0] * LAMBDA_LE, self.shape_l[1] * LAMBDA_LE

    def to_e(self, xy) -> np.ndarray:
        """Continuous (row, col) on G_e of points (n, 2); cell centres are integers."""
        se = CELL_SIZE / LAMBDA_LE
        xy = np.atleast_2d(xy)
        return np.stack([(xy[:, 0] - self.i0 * CELL_SIZE) / se - 0.5, (xy[:, 1] - self.j0 * CELL_SIZE) / se - 0.5],
                        axis=1)

    def from_e(self, rc) -> np.ndarray:
        se = CELL_SIZE / LAMBDA_LE
        rc = np.atleast_2d(rc)
        return np.stack([(rc[:, 0] + 0.5) * se + self.i0 * CELL_SIZE, (rc[:, 1] + 0.5) * se + self.j0 * CELL_SIZE],
                        axis=1)


class _Buffer:
    """A growing array (amortised appends) for the streams the agent reads back."""

    def __init__(self):
        self._a: np.ndarray | None = None
        self._n = 0

    def extend(self, chunks) -> None:
        for c in chunks:
            if self._a is None:
                self._a = np.empty((max(1024, 2 * len(c)),) + c.shape[1:])
            while self._n + len(c) > len(self._a):
                self._a = np.concatenate([self._a, np.empty_like(self._a)])
            self._a[self._n:self._n + len(c)] = c
            self._n += len(c)

    def array(self) -> np.ndarray:
        return self._a[:self._n] if self._a is not None else np.empty((0,))


class Agent:
    """Algorithm 1 on a :class:`~convexterrain.sim.rover.Rover`.

    Parameters
    ----------
    model : RTILE
        The knowledge carried from run to run (learned in place).
    rover : Rover
    area : Area, optional
        Planning area; without it the agent does not plan (straight traces: the default).
    predict : bool
        Use predictions to adjust E* (Sec. 3.5); False for the learning-only Test 1.
    midrange : RunningMidrange, optional
        M^m of Eq. (28), shared with the drives before this one in the same test.
    inference : {"peaked", "exact", "pessimistic"}
        Eq. (10) as in the paper's experiments (Sec. 3.5.2), Eq. (7), or the worst softness
        class reachable from the appearance class (Sec. 2.4).
    """

    def __init__(self, model: RTILE, rover: Rover, area: Area | None = None, predict: bool = True,
                 midrange: RunningMidrange | None = None, inference: str = "peaked"):
        self.model, self.rover, self.area, self.predict = model, rover, area, predict and area is not None
        self.grid = LearningGrid("appearance", ("softness", "bumpiness"))
        self.batch: list[dict[str, np.ndarray]] = []
        self.midrange = midrange or RunningMidrange()
        if inference not in ("peaked", "exact", "pessimistic"):
            raise DataError(f"inference must be 'peaked', 'exact' or 'pessimistic', got {inference!r}")
        self.inference = inference
        self._done = 0  # stream samples already handed to the grid
        self._buf = {k: _Buffer() for k in ("euler", "mr", "wheels", "pose", "tau")}  # tau: Eq. (24), (left, right)
        self._chunks = 0
        self._tau_last: np.ndarray | None = None
        self._last_image_at: np.ndarray | None = None
        if area is not None:
            self.r = np.full(area.shape_e, R0)
            self.lam = np.zeros(area.shape_l)  # sum of the rewards of each G_l cell (Fig. 19)
        self.nav: IncrementalNavigation | None = None

    # -- local features ---------------------------------------------------------------------
    def _ingest_streams(self) -> None:
        s = self.rover.streams
        for name in ("euler", "mr", "wheels", "pose"):
            chunks = getattr(s, name)
            self._buf[name].extend(chunks[self._chunks:])
        self._chunks = len(s.euler)
        euler, mr, wheels, pose = (self._buf[k].array() for k in ("euler", "mr", "wheels", "pose"))
        n = len(euler)
        new_mr = mr[self._done:]
        raw = np.stack([suspension_signal(new_mr[:, 0], new_mr[:, 1]), suspension_signal(new_mr[:, 2], new_mr[:, 3])],
                       axis=1)
        if len(raw):
            if self._tau_last is None:
                tau = lowpass(raw)
            else:  # continue the filter of Eq. (24) where it stopped
                tau = lowpass(np.concatenate([self._tau_last[None], raw]))[1:]
            self._buf["tau"].extend([tau])
            self._tau_last = tau[-1]
        tau_all = self._buf["tau"].array()
        dt = s.dt
        for t in range(self._done, n):
            for w, cell, t0, t1 in self.grid.wheel_update(wheels[t], t):
                if t1 - t0 < MIN_SEGMENT:
                    continue
                lo, hi = max(t0 - 1, 0), min(t1 + 1, n)
                alpha = angular_acceleration(euler[lo:hi], dt)[t0 - lo:t0 - lo + (t1 - t0)]
                self.grid.add_local(cell, "softness", softness(alpha))
                self.grid.add_local(cell, "bumpiness", bumpiness(tau_all[t0:t1, 0 if w < 3 else 1]))
        self._done = n
        # "behind the rover": the cell's centre more than the back wheels' offset plus a cell
        _, samples = self.grid.harvest(pose[-1, :2], pose[-1, 2], behind=self.rover.geometry.middle_to_back + CELL_SIZE)
        self._add_samples(samples)

    def _add_samples(self, samples: dict[str, np.ndarray]) -> None:
        if len(samples["appearance"]):
            self.batch.append(samples)
            self.midrange.update(softness_metric(samples["softness"]))  # RTI experienced (Eq. 28)

    def learn(self) -> dict[str, np.ndarray]:
        """Batch learning at a waypoint (Sec. 2.6): every completed sample so far."""
        self._ingest_streams()
        _, samples = self.grid.harvest()
        self._add_samples(samples)
        if not self.batch:
            return {}
        merged = {k: np.concatenate([b[k] for b in self.batch]) for k in self.batch[0]}
        self.batch = []
        return self.model.learn(merged)

    # -- remote features and prediction -----------------------------------------------------
    def take_image(self) -> None:
        img, pts = self.rover.take_image()
        self._last_image_at = self.rover.pose[:2].copy()
        ok = np.isfinite(pts[:, 0])
        uniq, inv = _unique_rows(self.grid.cell_of(pts[ok]))
        labels = np.full(len(pts), -1)
        labels[ok] = inv
        H, W = img.shape[:2]
        F, count = patch_appearance(img, labels.reshape(H, W), len(uniq), MIN_PIXELS)
        good = count >= MIN_PIXELS
        self.grid.add_remote(uniq[good], F[good], count[good])
        if self.predict:
            self._predict(img, pts, ok, uniq[good], F[good])

    def _predict_softness(self, F_r: np.ndarray) -> np.ndarray:
        return self.model.predict(F_r, "softness", method=self.inference, metric=softness_metric, good="low")

    def _predict(self, img, pts, ok, cells, F) -> None:
        """Sec. 3.5.2–3.5.3 and the dual resolution of Sec. 3.6 for the cells of one image."""
        area = self.area
        rel = cells - np.array([area.i0, area.j0])
        inside = (rel[:, 0] >= 0) & (rel[:, 0] < area.shape_l[0]) & (rel[:, 1] >= 0) & (rel[:, 1] < area.shape_l[1])
        rel, F = rel[inside], F[inside]
        if not len(rel):
            return
        mid = self.midrange.value
        k_r = self.model.remote.classify(F)
        m_pred = softness_metric(self._predict_softness(F))
        rp_l = np.full(area.shape_l, np.nan)
        known_l = np.zeros(area.shape_l, dtype=bool)
        cls_l = np.full(area.shape_l, -1)
        rp_l[rel[:, 0], rel[:, 1]] = predicted_cost(m_pred, mid)
        known_l[rel[:, 0], rel[:, 1]] = np.isfinite(m_pred)
        cls_l[rel[:, 0], rel[:, 1]] = k_r
        rp_e = np.kron(np.where(known_l, rp_l, 0.0), np.ones((LAMBDA_LE, LAMBDA_LE)))
        known_e = np.kron(known_l, np.ones((LAMBDA_LE, LAMBDA_LE), dtype=bool))
        # Dual resolution: an unknown cell between two different known classes is split into
        # its G_e sub-patches, each classified and predicted on its own.
        trans = transition_cells(cls_l)
        if len(trans):
            rc = np.full((len(pts), 2), -1)
            rc[ok] = np.floor(area.to_e(pts[ok]) + 0.5).astype(int)
            sub_l = rc // LAMBDA_LE
            want = np.zeros(area.shape_l, dtype=bool)
            want[trans[:, 0], trans[:, 1]] = True
            inl = ok & (rc[:, 0] >= 0) & (rc[:, 0] < area.shape_e[0]) & (rc[:, 1] >= 0) & (rc[:, 1] < area.shape_e[1])
            sel = np.flatnonzero(inl)
            sel = sel[want[sub_l[sel, 0], sub_l[sel, 1]]]
            if sel.size:
                uniq, inv = _unique_rows(rc[sel])
                labels = np.full(len(pts), -1)
                labels[sel] = inv
                H, W = img.shape[:2]
                Fs, cnt = patch_appearance(img, labels.reshape(H, W), len(uniq), MIN_SUBPIXELS)
                g = cnt >= MIN_SUBPIXELS
                if g.any():
                    ms = softness_metric(self._predict_softness(Fs[g]))
                    u = uniq[g]
                    rp_e[u[:, 0], u[:, 1]] = predicted_cost(ms, mid)
                    known_e[u[:, 0], u[:, 1]] = np.isfinite(ms)
        radius = (self.rover.geometry.width / 2) / (CELL_SIZE / LAMBDA_LE)
        delta = process_prediction(rp_e, known_e, dilation_radius=radius)
        self.r += delta
        self.lam += np.where(known_l, rp_l, 0.0)

    # -- motion -----------------------------------------------------------------------------
    def _plan(self, goal_xy) -> np.ndarray:
        pos = self.rover.pose[:2]
        if self.area is None or not self.predict:
            return np.array([pos, goal_xy])
        area = self.area
        g = np.clip(np.round(area.to_e(goal_xy)[0]).astype(int), 0, np.array(area.shape_e) - 1)
        cost = speed_to_cost(self.r, EPSILON)
        if self.nav is None or self.nav.goal != tuple(g):
            self.nav = IncrementalNavigation(cost, tuple(g))
        else:
            self.nav.set_cost(cost)
        start = np.clip(area.to_e(pos)[0], 0, np.array(area.shape_e) - 1)
        path = np.array(trace(self.nav.value, start))
        xy = area.from_e(path)
        xy[-1] = goal_xy
        return xy

    def go_to(self, goal_xy, *, speed: float = 0.06, tolerance: float = 0.05, control_dt: float = 0.1,
              timeout: float = 900.0, images: bool = True) -> None:
        """Drive to a waypoint at ``speed`` (v_max of Eq. 16), imaging every S_Gl metres and
        replanning after each image (Algorithm 1)."""
        goal_xy = np.asarray(goal_xy, dtype=float)
        follower = PathFollower(self._plan(goal_xy), FollowerGains(v_max=speed))
        t = 0.0
        if images and self._last_image_at is None:
            self.take_image()
            follower.set_trace(self._plan(goal_xy))
        while np.hypot(*(self.rover.pose[:2] - goal_xy)) > tolerance and t < timeout:
            v, w = follower.command(*self.rover.pose)
            self.rover.drive(v, w, control_dt)
            t += control_dt
            self._ingest_streams()
            if images and np.hypot(*(self.rover.pose[:2] - self._last_image_at)) > CELL_SIZE:
                self.take_image()
                if self.predict:
                    follower.set_trace(self._plan(goal_xy))
