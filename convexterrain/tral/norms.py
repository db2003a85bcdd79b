"""Former home of the R- and A-norm classes; they live in :mod:`convexterrain.tral.penalties`."""

from .penalties import ANorm, RNorm, ball_constrained_lstsq, block_hessian, safe_norm

__all__ = ["ANorm", "RNorm", "ball_constrained_lstsq", "block_hessian", "safe_norm"]
