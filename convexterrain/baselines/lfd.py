"""LfD: learning from demonstration with a probabilistic graphical model (Gaussian mixture regression).

The TRAL paper (Sec. V-B) compares against "Learning from Demonstration (LfD) based upon
probabilistic graphical models [59]". The standard such model for mapping observations to
continuous controls is Gaussian mixture regression (GMR, Calinon et al.): a Gaussian
mixture on the joint vector (features, controls), conditioned on the features at run time.
The TRAL paper says nothing about the feature reduction, the number of components or the
covariance model; the choices are documented on :class:`LfD`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.special import logsumexp
from sklearn.base import BaseEstimator
from sklearn.decomposition import PCA
from sklearn.mixture import GaussianMixture

from ..errors import DataError
from ._inputs import check_fit_inputs, check_predict_X


class LfD(BaseEstimator):
    """Gaussian mixture regression of the controls on PCA-reduced features.

    A joint Gaussian mixture ``p(s, y) = Σ_k π_k N([s; y]; μ_k, Σ_k)`` is fitted by EM on
    ``s = PCA(x)`` (the first ``n_pca`` principal components of the training features: a
    full covariance on d ≈ 560 raw dimensions from a few thousand samples is not estimable)
    and the controls y. Prediction is the conditional mean

        E[y | s] = Σ_k h_k(s) (μ_k^y + Σ_k^{ys} (Σ_k^{ss})⁻¹ (s − μ_k^s)),
        h_k(s) ∝ π_k N(s; μ_k^s, Σ_k^{ss}),

    computed in the log domain. The mixture is scikit-learn's ``GaussianMixture`` (full
    covariances, k-means initialisation, ``reg_covar`` added to every covariance diagonal);
    the terrain labels are not used (LfD learns from demonstrations only).

    Parameters
    ----------
    n_components : int, default 5
        Mixture components K.
    n_pca : int, default 10
        Number of principal components of the features kept (capped at min(n, d)).
    reg_covar : float, default 1e-4
        Ridge on the covariance diagonals (numerical guard of EM).
    random_state : int, default 0
        Seed of the mixture's initialisation and of the PCA's randomised SVD.

    Attributes
    ----------
    pca_, mixture_ : the fitted reduction and joint mixture.  n_features_in_ : d.
    """

    def __init__(self, n_components: int = 5, n_pca: int = 10, reg_covar: float = 1e-4, random_state: int = 0) -> None:
        self.n_components = n_components
        self.n_pca = n_pca
        self.reg_covar = reg_covar
        self.random_state = random_state

    def fit(self, X: object, Y: object, terrain: object, modality_sizes: Sequence[int] | None = None) -> LfD:
        """Fit the reduction and the joint mixture on (features, controls).

        Parameters
        ----------
        X : (n, d) features.  Y : (n, r) or (n,) expert controls.
        terrain : (n,) integer labels (checked, not used).  modality_sizes : checked, not used.
        """
        X, Y, _, _, _ = check_fit_inputs(X, Y, terrain, modality_sizes)
        for name in ("n_components", "n_pca"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < 1:
                raise DataError(f"{name} must be a positive integer, got {v!r}")
        n, d = X.shape
        if self.n_components > n:
            raise DataError(f"n_components = {self.n_components} exceeds the {n} training samples")
        # Seeded: scikit-learn picks a randomised SVD for large X, which without a seed draws from numpy's
        # global state, so two fits of the same data could differ (seen in the TRAL reproduction).
        self.pca_ = PCA(n_components=min(self.n_pca, n, d), random_state=self.random_state).fit(X)
        S = self.pca_.transform(X)
        self.mixture_ = GaussianMixture(self.n_components, covariance_type="full", reg_covar=self.reg_covar,
                                        random_state=self.random_state).fit(np.hstack([S, Y]))
        self._condition(S.shape[1])
        self.n_features_in_ = d
        return self

    def _condition(self, k: int) -> None:
        """Per component: the regression matrix Σ^{ys}(Σ^{ss})⁻¹ and the Cholesky factor of Σ^{ss}
        (also called when a model file is loaded, convexterrain.baseline_models)."""
        cov = self.mixture_.covariances_
        self._k = k
        self._chol = np.linalg.cholesky(cov[:, :k, :k])
        self._beta = np.stack([np.linalg.solve(c[:k, :k], c[:k, k:]).T for c in cov])

    def predict(self, X: object) -> np.ndarray:
        """Conditional mean of the controls given the features, (n, r)."""
        X = check_predict_X(self, X)
        S = self.pca_.transform(X)
        k, mix = self._k, self.mixture_
        mu_s, mu_y = mix.means_[:, :k], mix.means_[:, k:]
        log_h = np.empty((S.shape[0], mix.n_components))
        out = np.zeros((S.shape[0], mu_y.shape[1]))
        cond = []
        for j in range(mix.n_components):
            diff = S - mu_s[j]
            white = np.linalg.solve(self._chol[j], diff.T)  # L⁻¹(s − μ): Mahalanobis via the factor
            log_det = 2.0 * np.log(np.diag(self._chol[j])).sum()
            log_h[:, j] = np.log(mix.weights_[j]) - 0.5 * (np.sum(white**2, axis=0) + log_det + k * np.log(2 * np.pi))
            cond.append(mu_y[j] + diff @ self._beta[j].T)
        h = np.exp(log_h - logsumexp(log_h, axis=1, keepdims=True))
        for j in range(mix.n_components):
            out += h[:, j : j + 1] * cond[j]
        return out
