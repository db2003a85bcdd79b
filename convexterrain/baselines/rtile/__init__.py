"""RTILE (Krebs, Pradalier, Siegwart 2010): near-to-far learning of rover–terrain interactions.

Public API::

    from convexterrain.baselines.rtile import RTILE, Subspace, LearningGrid
    model = RTILE([Subspace("appearance", [[-1, 1], [-1, 1]], kind="remote"),
                   Subspace("softness", [[0, 5], [0, 5]])])
    model.learn({"appearance": Fr, "softness": Fl})     # one batch (Sec. 2.6)
    model.association("softness")                       # counts N[K_r, K_l] (Sec. 2.5)
    model.predict(Fr_ahead, "softness", method="peaked")  # Eq. (10); "exact" Eq. (7), "pessimistic"
"""

from .association import association_counts, conditional
from .model import RTILE
from .nearfar import CELL_SIZE, LearningGrid
from .subspace import GaussianClass, Subspace

__all__ = ["CELL_SIZE", "RTILE", "GaussianClass", "LearningGrid", "Subspace", "association_counts", "conditional"]
