"""Inference of the local features from the remote ones (RTILE paper Sec. 2.4, Eqs. 5–10).

P(F_l | F_r) = Σ_{K_r} P(K_r | F_r) Σ_{K_l} P(F_l | K_l) P(K_l | K_r)        (Eq. 7)

is a mixture over the local classes with weights w(K_l) = Σ_{K_r} P(K_r | F_r) P(K_l | K_r);
the peaked approximation (Eqs. 8–10) puts all remote mass on k̃_r = argmax P(K_r | F_r),
giving w(K_l) = P(K_l | K_r = k̃_r). Weight on the local class 0 is mass the model cannot
predict (an unknown remote class, or samples that were local outliers); it carries the
uniform density U_l. The prediction used for planning is the most probable F_l, the mode of
the mixture (Sec. 3.5.2: "the most probable F_l are asserted for each one of the cells").
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .subspace import Subspace


def local_weights_exact(posterior_r: np.ndarray, p_l_given_r: np.ndarray) -> np.ndarray:
    """w(K_l) of Eq. (7): P(K_r | F_r) @ P(K_l | K_r), shape (n, C_l + 1)."""
    return np.asarray(posterior_r) @ np.asarray(p_l_given_r)


def local_weights_peaked(remote_class: np.ndarray, p_l_given_r: np.ndarray) -> np.ndarray:
    """w(K_l) of Eq. (10): the row P(K_l | K_r = k̃_r) for each sample, shape (n, C_l + 1)."""
    return np.asarray(p_l_given_r)[np.asarray(remote_class, dtype=int)]


def mixture_density(w: np.ndarray, local: Subspace, F_l) -> np.ndarray:
    """P(F_l | F_r) = Σ_k w_k P(F_l | K_l = k) for each row of weights and each F_l, shape (n, m)."""
    w = np.atleast_2d(w)
    like = np.exp(local.log_likelihood(F_l))  # (m, C_l + 1), column 0 is U_l
    return w @ like.T


def _mode(w: np.ndarray, local: Subspace) -> tuple[np.ndarray, float]:
    """Mode of Σ_k w_k N(μ_k, Σ_k) (k ≥ 1) by the fixed point of its gradient, from every mean."""
    ks = [k for k in range(1, len(w)) if w[k] > 0]
    means = [local.classes[k - 1].mean for k in ks]
    precs = [np.linalg.inv(local.classes[k - 1].cov) for k in ks]
    best, best_val = None, -np.inf
    for x in means:
        for _ in range(200):
            dens = np.array([w[k] * np.exp(local.classes[k - 1].logpdf(x[None])[0]) for k in ks])
            A = sum(d * P for d, P in zip(dens, precs))
            b = sum(d * P @ m for d, P, m in zip(dens, precs, means))
            if not np.all(np.isfinite(A)) or dens.sum() == 0:
                break
            nxt = np.linalg.solve(A, b)
            done = np.allclose(nxt, x, rtol=0, atol=1e-12 * (1 + np.abs(x).max()))
            x = nxt
            if done:
                break
        val = float(mixture_density(w, local, x[None])[0, 0])
        if val > best_val:
            best, best_val = x, val
    return best, best_val


def most_probable(w: np.ndarray, local: Subspace) -> np.ndarray:
    """argmax_{F_l} P(F_l | F_r) per row of weights, shape (n, d_l); NaN rows are unknown.

    A row is unknown when no local class has weight, or when the uniform part w_0 U_l of
    the mixture is denser than its mode: the model then knows nothing better than "unknown".
    """
    w = np.atleast_2d(w)
    out = np.full((len(w), local.dim), np.nan)
    rows, inverse = np.unique(np.round(w, 12), axis=0, return_inverse=True)
    for i, row in enumerate(rows):
        if row[1:].sum() <= 0:
            continue
        x, val = _mode(row, local)
        if x is not None and val > row[0] * local.uniform_density:
            out[inverse.ravel() == i] = x
    return out


def pessimistic(w: np.ndarray, local: Subspace, metric: Callable[[np.ndarray], np.ndarray],
                good: str = "low") -> np.ndarray:
    """The worst F_l among those predictable from the remote class (Sec. 2.4, last paragraph).

    Of the local classes with positive weight, the mean with the worst metric value
    (largest when ``good == "low"``) is returned; rows without a local class are NaN.
    """
    w = np.atleast_2d(w)
    out = np.full((len(w), local.dim), np.nan)
    if local.n_classes == 0:
        return out
    means = np.array([k.mean for k in local.classes])
    m = np.asarray(metric(means), dtype=float)
    score = m if good == "low" else -m
    for i, row in enumerate(w):
        ks = np.flatnonzero(row[1:] > 0)
        if ks.size:
            out[i] = means[ks[np.argmax(score[ks])]]
    return out
