"""Former home of the R- and A-norm classes, now in :mod:`convexterrain.tral.penalties`; this alias keeps the
imports of the modules that still use the old path (the certificates, the fast solver's step modules) working."""

from .penalties import ANorm, RNorm, ball_constrained_lstsq, block_hessian, safe_norm

__all__ = ["ANorm", "RNorm", "ball_constrained_lstsq", "block_hessian", "safe_norm"]
