"""A subspace: one feature space with Gaussian classes and the uniform unknown class 0.

RTILE paper Secs. 2.6–2.7. Each subspace (local: a rover–terrain interaction such as
softness; remote: appearance) is learned on its own, so one can be added without touching
the others.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..._validation import as_real_array
from ...errors import DataError


@dataclass
class GaussianClass:
    """One class K = k: a multivariate Gaussian kept as sufficient statistics.

    The mean and covariance are the maximum-likelihood ones of the class members,
    μ = (1/N) Σ f_i and Σ = (1/N) Σ (f_i − μ)(f_i − μ)ᵀ, whose diagonal is the σ² of the
    paper (Sec. 2.6); ``min_var`` is added to the diagonal so that a class of identical
    samples keeps a density (a numerical guard, reported with the subspace).
    """

    n: int
    s1: np.ndarray
    s2: np.ndarray
    min_var: np.ndarray

    @classmethod
    def fit(cls, F: np.ndarray, min_var: np.ndarray) -> GaussianClass:
        return cls(len(F), F.sum(axis=0), F.T @ F, min_var)

    def add(self, F: np.ndarray) -> None:
        """Reinforce the class with known samples (they update μ and Σ)."""
        self.n += len(F)
        self.s1 = self.s1 + F.sum(axis=0)
        self.s2 = self.s2 + F.T @ F

    @property
    def mean(self) -> np.ndarray:
        return self.s1 / self.n

    @property
    def cov(self) -> np.ndarray:
        mu = self.mean
        c = self.s2 / self.n - np.outer(mu, mu)
        return (c + c.T) / 2 + np.diag(self.min_var)

    def logpdf(self, F: np.ndarray) -> np.ndarray:
        mu, cov = self.mean, self.cov
        L = np.linalg.cholesky(cov)
        z = np.linalg.solve(L, (F - mu).T)
        logdet = 2 * np.log(np.diag(L)).sum()
        return -0.5 * (np.sum(z * z, axis=0) + logdet + len(mu) * np.log(2 * np.pi))


@dataclass
class Subspace:
    """A feature space, its Gaussian classes 1..C and the uniform unknown class 0.

    Parameters
    ----------
    name : str
        E.g. ``"appearance"``, ``"softness"``, ``"bumpiness"``.
    bounds : array_like (d, 2)
        The range [lo, hi] of each feature. The unknown class is the uniform density on this
        box, U = 1 / Π (hi − lo) (Eq. 11), so the bounds set how far from a class a sample
        may lie and still belong to it (Eq. 12).
    kind : {"local", "remote"}
        Local: a rover–terrain interaction, predicted; remote: seen ahead, used to predict.
    n_new : int
        N of Sec. 2.6: the fewest similar unknown samples that create a new class. Fewer are
        kept as outliers for a later batch.
    min_std : float
        Standard deviation floor of every class, as a fraction of each feature's range.
    """

    name: str
    bounds: np.ndarray
    kind: str = "local"
    n_new: int = 5
    min_std: float = 1e-3
    classes: list[GaussianClass] = field(default_factory=list)
    outliers: np.ndarray | None = None

    def __post_init__(self):
        b = np.asarray(self.bounds, dtype=float)
        if b.ndim != 2 or b.shape[1] != 2 or not np.all(b[:, 1] > b[:, 0]):
            raise DataError(f"subspace {self.name!r}: bounds must be (d, 2) with hi > lo, got {self.bounds!r}")
        if self.kind not in ("local", "remote"):
            raise DataError(f"subspace {self.name!r}: kind must be 'local' or 'remote', got {self.kind!r}")
        if self.n_new < 1:
            raise DataError(f"subspace {self.name!r}: n_new must be >= 1")
        self.bounds = b
        self.outliers = np.empty((0, self.dim))

    @property
    def dim(self) -> int:
        return len(self.bounds)

    @property
    def n_classes(self) -> int:
        """C, the number of learned (Gaussian) classes."""
        return len(self.classes)

    @property
    def uniform_density(self) -> float:
        """U of Eq. (11): the density of the unknown class 0."""
        return float(1.0 / np.prod(self.bounds[:, 1] - self.bounds[:, 0]))

    @property
    def _min_var(self) -> np.ndarray:
        return (self.min_std * (self.bounds[:, 1] - self.bounds[:, 0])) ** 2

    def check(self, F) -> np.ndarray:
        F = as_real_array(F, f"subspace {self.name!r} features", allow_nan=True, allow_inf=True)
        if F.ndim == 1 and self.dim == 1:
            F = F[:, None]
        if F.ndim != 2 or F.shape[1] != self.dim:
            raise DataError(f"subspace {self.name!r} has {self.dim} features; got an array of shape {F.shape}")
        if not np.isfinite(F).all():
            raise DataError(f"subspace {self.name!r}: features contain NaN or inf")
        return F

    def log_likelihood(self, F) -> np.ndarray:
        """log P(F | K = k) for k = 0..C (Eq. 11), shape (n, C + 1)."""
        F = self.check(F)
        cols = [np.full(len(F), np.log(self.uniform_density))]
        cols += [k.logpdf(F) for k in self.classes]
        return np.stack(cols, axis=1)

    def classify(self, F) -> np.ndarray:
        """Maximum-likelihood class with novelty detection, Eq. (12); 0 is unknown.

        k̃ = argmax_{j ≥ 1} P(F | K = j); the sample is of class k̃ if P(F | K = k̃) > U,
        else of the unknown class 0.

        Eq. (12) prints P(K = k̃ | F = f) > U, a probability against a density. It is read
        as the maximum-likelihood decision between class k̃ and class 0, whose likelihood is
        U (Eq. 11): the text says the rule uses "the maximum likelihood", and it makes the
        decision independent of how many classes exist.
        """
        ll = self.log_likelihood(F)
        if self.n_classes == 0:
            return np.zeros(len(ll), dtype=int)
        k = 1 + ll[:, 1:].argmax(axis=1)
        return np.where(ll[np.arange(len(ll)), k] > ll[:, 0], k, 0)

    def posterior(self, F) -> np.ndarray:
        """P(K | F) ∝ P(K) P(F | K) over k = 0..C with a uniform P(K), shape (n, C + 1).

        The uniform prior is the one under which Eq. (12)'s maximum-likelihood rule is the
        maximum a posteriori rule, so Eq. (8)'s k̃_r is the class of :meth:`classify`.
        """
        ll = self.log_likelihood(F)
        ll -= ll.max(axis=1, keepdims=True)
        p = np.exp(ll)
        return p / p.sum(axis=1, keepdims=True)

    def learn_batch(self, F) -> tuple[np.ndarray, np.ndarray]:
        """Learn one batch (Sec. 2.6); returns (labels of the batch, labels of the old outliers).

        Known samples (Eq. 12 with the model as it was before the batch) reinforce their
        class. Unknown ones join the outliers kept from earlier batches; while at least N of
        them are similar, they form a new class C + 1 with the mean and covariance of
        Sec. 2.6, and the others stay outliers (label 0). "Similar" is decided by Eq. (12)
        itself: a Gaussian is fitted to the outliers and refitted to those it explains
        better than the unknown class (density > U) until that set no longer changes; the
        set becomes a class when it has at least N members. A batch that covers two new
        terrains may create two classes this way, or one broad class if they are close:
        the limitation the paper states in its conclusion.
        """
        F = self.check(F)
        labels = self.classify(F)
        for k in np.unique(labels[labels > 0]):
            self.classes[k - 1].add(F[labels == k])
        n_old = len(self.outliers)
        pool = np.concatenate([self.outliers, F[labels == 0]])
        pool_label = np.zeros(len(pool), dtype=int)
        log_u = np.log(self.uniform_density)
        while np.count_nonzero(pool_label == 0) >= self.n_new:
            free = np.flatnonzero(pool_label == 0)
            members = free
            for _ in range(50):
                g = GaussianClass.fit(pool[members], self._min_var)
                nxt = free[g.logpdf(pool[free]) > log_u]
                if len(nxt) < self.n_new or np.array_equal(nxt, members):
                    break
                members = nxt
            if len(nxt) < self.n_new:
                break  # no N similar samples among the outliers: keep them for later
            self.classes.append(GaussianClass.fit(pool[nxt], self._min_var))
            pool_label[nxt] = self.n_classes
        self.outliers = pool[pool_label == 0]
        labels = labels.copy()
        labels[labels == 0] = pool_label[n_old:]
        return labels, pool_label[:n_old]

    def describe(self) -> list[dict]:
        """Class sizes, means and standard deviations (for reports)."""
        return [{"class": i + 1, "n": k.n, "mean": k.mean.tolist(), "std": np.sqrt(np.diag(k.cov)).tolist()}
                for i, k in enumerate(self.classes)]
