"""Positive/unlabelled traversability learning from 3-D lidar (the PU paper, ``003`` in the papers).

A human drives the robot; the cells under its footprint are positive, every other cell is
unlabelled. Cells are bags of discrete feature words (see
:mod:`convexterrain.features.lidar_cells`). Two learners, each with terrain models merged
by Pearson's χ² test and sequential retraining::

    from convexterrain.baselines import pu
    m = pu.PositiveNaiveBayes(prior=0.5).fit(words, labelled)   # words (n_cells, n_obs), -1 padding
    m.predict_proba(words)                                       # (n_cells,) P(trav | f_1..f_n)
    pu.ElkanNoto().fit(words, labelled).predict_proba(words)

* :class:`PositiveNaiveBayes`: Denis et al.'s PNB, Sec. IV-B (``naive_bayes.py``);
* :class:`ElkanNoto`: the POS classifier, Sec. IV-C (``elkan_noto.py``);
* :func:`chi2_homogeneity`, :class:`TerrainModel`: Sec. IV-D (``terrain_models.py``).
"""

from .elkan_noto import ElkanNoto
from .naive_bayes import PositiveNaiveBayes
from .terrain_models import TerrainModel, chi2_homogeneity

__all__ = ["ElkanNoto", "PositiveNaiveBayes", "TerrainModel", "chi2_homogeneity"]
