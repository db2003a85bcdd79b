"""Reference baselines: TRAL's comparison methods (``nochar``, ``lfd``, ``smal``), RTILE
(``rtile/``) and positive/unlabelled traversability learning (``pu/``).

Each is a scikit-learn style estimator in a module of its own; import it from there.
"""
