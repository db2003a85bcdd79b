"""The RTILE model: subspaces, batch learning of near-to-far samples, class association, prediction.

RTILE paper Sec. 2 (Eq. 2: P(F_r, F_l, K_r, K_l) = P(K_r) P(K_l | K_r) P(F_l | K_l) P(F_r | K_r)).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from ...errors import DataError
from .association import association_counts, conditional
from .inference import local_weights_exact, local_weights_peaked, most_probable, pessimistic
from .subspace import Subspace


class RTILE:
    """Rover–terrain interactions learned from experiments.

    Parameters
    ----------
    subspaces : iterable of Subspace
        One remote subspace (appearance) and any number of local ones. More can be added
        later with :meth:`add_subspace`; learned ones are not touched.

    Attributes
    ----------
    labels_ : dict name -> ndarray of int
        Class of every learned sample in each subspace (0 unknown, -1 for samples learned
        before the subspace existed). A sample learned as an outlier takes the class that
        it later helps to create.
    """

    def __init__(self, subspaces):
        self.subspaces: dict[str, Subspace] = {}
        self.labels_: dict[str, np.ndarray] = {}
        self.n_samples_ = 0
        self._pending: dict[str, np.ndarray] = {}  # indices of samples that are outliers in a subspace
        for s in subspaces:
            self.add_subspace(s)
        if sum(s.kind == "remote" for s in self.subspaces.values()) != 1:
            raise DataError("RTILE needs exactly one remote subspace (Sec. 3.5.3 fuses several by naive Bayes)")

    @property
    def remote(self) -> Subspace:
        return next(s for s in self.subspaces.values() if s.kind == "remote")

    def add_subspace(self, sub: Subspace) -> None:
        """Add a subspace; earlier samples get label -1 in it (Sec. 2.7: independence)."""
        if sub.name in self.subspaces:
            raise DataError(f"subspace {sub.name!r} already exists")
        self.subspaces[sub.name] = sub
        self.labels_[sub.name] = np.full(self.n_samples_, -1, dtype=int)
        self._pending[sub.name] = np.empty(0, dtype=int)

    def learn(self, samples: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Learn one batch of near-to-far samples s_i = (F_l, F_r) (Eq. 1, Sec. 2.6).

        ``samples`` maps subspace names to (n, d) feature arrays of the same n samples; a
        subspace missing from the batch gets label -1 for these samples. Returns the labels
        given to the batch.
        """
        if not isinstance(samples, Mapping):
            raise DataError(f"samples must map subspace names to feature arrays, got {type(samples).__name__}")
        samples = {name: self.subspaces[name].check(F) if name in self.subspaces else F
                   for name, F in samples.items()}
        ns = {name: len(np.atleast_1d(np.asarray(F))) for name, F in samples.items()}
        unknown = set(samples) - set(self.subspaces)
        if unknown:
            raise DataError(f"samples for unknown subspaces {sorted(unknown)}")
        if len(set(ns.values())) > 1:
            raise DataError(f"every subspace needs the same number of samples, got {ns}")
        n = next(iter(ns.values()), 0)
        start = self.n_samples_
        out = {}
        for name, sub in self.subspaces.items():
            lab = np.full(n, -1, dtype=int)
            if name in samples and n:
                batch, old = sub.learn_batch(samples[name])
                lab = batch
                # outliers kept from earlier batches that now founded a class take its label
                pend = self._pending[name]
                self.labels_[name][pend[old > 0]] = old[old > 0]
                keep = np.concatenate([pend[old == 0], start + np.flatnonzero(batch == 0)])
                self._pending[name] = keep
            self.labels_[name] = np.concatenate([self.labels_[name], lab])
            out[name] = lab
        self.n_samples_ += n
        return out

    def association(self, local: str) -> np.ndarray:
        """N[K_r, K_l]: counts of the samples with both labels (Sec. 2.5), (C_r + 1, C_l + 1)."""
        sub = self._local(local)
        r, lo = self.labels_[self.remote.name], self.labels_[local]
        both = (r >= 0) & (lo >= 0)
        return association_counts(r[both], lo[both], self.remote.n_classes, sub.n_classes)

    def p_local_given_remote(self, local: str) -> np.ndarray:
        """P(K_l | K_r) (Sec. 2.5), rows K_r = 0..C_r."""
        return conditional(self.association(local))

    def _local(self, name: str) -> Subspace:
        sub = self.subspaces.get(name)
        if sub is None or sub.kind != "local":
            raise DataError(f"{name!r} is not a local subspace of this model ({sorted(self.subspaces)})")
        return sub

    def local_weights(self, F_r, local: str, method: str = "peaked") -> np.ndarray:
        """Mixture weights w(K_l) of P(F_l | F_r): ``"exact"`` Eq. (7), ``"peaked"`` Eq. (10)."""
        P = self.p_local_given_remote(local)
        if method == "exact":
            return local_weights_exact(self.remote.posterior(F_r), P)
        if method == "peaked":
            return local_weights_peaked(self.remote.classify(F_r), P)
        raise DataError(f"method must be 'exact' or 'peaked', got {method!r}")

    def predict(self, F_r, local: str, method: str = "peaked",
                metric: Callable[[np.ndarray], np.ndarray] | None = None, good: str = "low") -> np.ndarray:
        """Predicted local features F_l for remote features F_r, (n, d_l); NaN rows are unknown.

        ``method``: ``"exact"`` (mode of Eq. 7), ``"peaked"`` (mode of Eq. 10, the one the
        paper plans with), or ``"pessimistic"`` (of the local classes reachable from k̃_r, the
        one whose mean has the worst ``metric``; Sec. 2.4).
        """
        sub = self._local(local)
        if method == "pessimistic":
            if metric is None:
                raise DataError("the pessimistic prediction needs a metric (M_RTI) to define 'worst'")
            return pessimistic(self.local_weights(F_r, local, "peaked"), sub, metric, good)
        return most_probable(self.local_weights(F_r, local, method), sub)
