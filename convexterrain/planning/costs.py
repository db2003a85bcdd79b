"""RTILE's predicted propagation costs for E*: Eqs. (26)–(28) and their processing (Sec. 3.5).

E*'s per-cell value r(c_e) is a propagation *speed*: high on good terrain, 0 for an
obstacle (Sec. 2.8: "the wavefront speed of the navigation function"; Λ ∈ [0, 1] and
Eqs. (13)–(15)). The navigation function of :mod:`.navigation` takes a cost per cell,
which is its inverse, ``cost = 1 / r``. Each prediction adds r_p = ±ε to r (Eq. 26), so
r accumulates the rewards of every image in which a cell was seen (Fig. 19 caption).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .._validation import as_real_array
from ..errors import DataError

#: ε of Eq. (27), "0.05 is used during our experiments".
EPSILON = 0.05
#: λ_le, the ratio of the learning grid cell to the planning grid cell (Sec. 3.5.1).
LAMBDA_LE = 5


class RunningMidrange:
    """M^m_RTI of Eq. (28): (max + min) / 2 of the RTI metric experienced so far.

    The paper calls it the median of the RTI encountered; Eq. (28) defines the midrange,
    which is what is computed.
    """

    def __init__(self):
        self.lo = np.inf
        self.hi = -np.inf

    def update(self, values) -> None:
        # Non-finite values (unknown cells, failed measurements) are not experiences: skipped.
        v = as_real_array(values, "RTI values", allow_nan=True, allow_inf=True).ravel()
        v = v[np.isfinite(v)]
        if v.size:
            self.lo = min(self.lo, float(v.min()))
            self.hi = max(self.hi, float(v.max()))

    @property
    def value(self) -> float:
        """The midrange, NaN until something was experienced."""
        return (self.lo + self.hi) / 2 if np.isfinite(self.lo) else float("nan")


def predicted_cost(m_pred, m_mid: float, *, eps: float = EPSILON, good: str = "low") -> np.ndarray:
    """Additional predicted cost r_p(c_e) of Eq. (27) (a speed increment, + on good terrain).

    Parameters
    ----------
    m_pred : array_like
        Predicted RTI metric M^p_RTI per cell; NaN where the cell is unknown (class 0).
    m_mid : float
        M^m_RTI of Eq. (28); NaN (nothing experienced yet) makes every r_p zero.
    good : {"low", "high"}
        Whether low metric values are good (softness: smaller vibrations are better).
    """
    if good not in ("low", "high"):
        raise DataError(f"good must be 'low' or 'high', got {good!r}")
    m = as_real_array(m_pred, "m_pred", allow_nan=True)  # NaN: an unknown cell
    m_mid = float(as_real_array(m_mid, "m_mid", ndim=0, allow_nan=True))  # NaN: nothing experienced yet
    _positive(eps, "eps")
    sign = 1.0 if good == "low" else -1.0
    with np.errstate(invalid="ignore"):
        rp = np.where(m < m_mid, sign * eps, np.where(m > m_mid, -sign * eps, 0.0))
    return np.where(np.isnan(m) | np.isnan(m_mid), 0.0, rp)


def to_planning_grid(grid_l: np.ndarray, lambda_le: int = LAMBDA_LE) -> np.ndarray:
    """Each cell of G_l becomes λ_le × λ_le cells of the aligned grid G_e (Sec. 3.5.1)."""
    if not (isinstance(lambda_le, int | np.integer) and lambda_le >= 1):
        raise DataError(f"lambda_le must be a positive integer, got {lambda_le!r}")
    return np.kron(as_real_array(grid_l, "grid_l", ndim=2, allow_nan=True), np.ones((lambda_le, lambda_le)))


def process_prediction(rp: np.ndarray, known: np.ndarray, *, dilation_radius: float,
                       lambda_le: int = LAMBDA_LE) -> np.ndarray:
    """Dilate the worst r_p over the rover's half width, then smooth it (Sec. 3.5.3).

    Parameters
    ----------
    rp : ndarray (H, W)
        r_p on the planning grid G_e.
    known : ndarray of bool (H, W)
        Cells that carry a prediction. Only they spread their r_p; a cell without one still
        receives the worst r_p within reach (a wheel of a rover centred there may be on it).
    dilation_radius : float
        Radius of the dilation disc in G_e cells: half the rover width (0.773 / 2 m) over the
        G_e cell size. A wheel may be anywhere within that distance of the rover centre,
        which E* plans for, so the centre gets the worst r_p (smallest speed increment) a
        wheel could meet.
    lambda_le : int
        Size of the Gaussian filter, one G_l cell (σ = λ_le / 4, truncated at 2σ: 5 taps).
    """
    rp = as_real_array(rp, "rp", ndim=2)
    known = np.asarray(known)
    if known.dtype != bool:
        raise DataError(f"known must be a boolean mask, got dtype {known.dtype}")
    radius = float(as_real_array(dilation_radius, "dilation_radius", ndim=0))
    if not 0 <= radius < 1e4:
        raise DataError(f"dilation_radius must be a number of cells in [0, 1e4), got {dilation_radius!r}")
    dilation_radius = radius
    if not (isinstance(lambda_le, int | np.integer) and lambda_le >= 1):
        raise DataError(f"lambda_le must be a positive integer, got {lambda_le!r}")
    if rp.shape != known.shape:
        raise DataError(f"rp {rp.shape} and known {known.shape} must have the same shape")
    rad = int(np.floor(dilation_radius))
    yy, xx = np.mgrid[-rad:rad + 1, -rad:rad + 1]
    disc = yy**2 + xx**2 <= dilation_radius**2
    worst = ndimage.minimum_filter(np.where(known, rp, np.inf), footprint=disc, mode="constant", cval=np.inf)
    dilated = np.where(np.isfinite(worst), worst, 0.0)
    # "a very simple Gaussian filter of size λ_le": 5 taps at λ_le = 5.
    sigma = lambda_le / 4
    return ndimage.gaussian_filter(dilated, sigma=sigma, truncate=(lambda_le // 2) / sigma, mode="nearest")


def speed_to_cost(r: np.ndarray, r_min: float = EPSILON) -> np.ndarray:
    """Cost 1 / r for the navigation function, r clipped to [r_min, 1] (Λ ∈ [0, 1], Eq. 14).

    Every cell is traversable in the RTILE tests (T = 1 in Eq. 15, Sec. 3.1), so r is kept
    at or above one increment ε rather than reaching 0, which would make it an obstacle.
    """
    _positive(r_min, "r_min")
    return 1.0 / np.clip(as_real_array(r, "r"), r_min, 1.0)


def _positive(v: object, name: str) -> None:
    if not float(as_real_array(v, name, ndim=0)) > 0:
        raise DataError(f"{name} must be a finite number > 0, got {v!r}")
