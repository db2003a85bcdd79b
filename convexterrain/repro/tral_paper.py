"""The TRAL paper's own numbers (Siva et al., Sec. V), transcribed as data.

Tables I (familiar terrains) and II (unfamiliar terrains): mean (± the paper's "variance",
which by its magnitude and units is a standard deviation) over test instances of the RMSE
of ground velocity in m/s and of the error ratio in percent. The reproduction writes them
beside its own figures (``paper_numbers.csv`` in every results directory).
"""

from __future__ import annotations

#: Row names of Tables I and II in the paper's order; the λ rows are TRAL variants.
METHODS: tuple[str, ...] = ("LfD", "SMAL", "NoChar", "lambda12=0", "lambda1=0", "lambda2=0", "TRAL")

#: How the paper prints each row name.
PAPER_LABELS: dict[str, str] = {
    "LfD": "LfD [59]", "SMAL": "SMAL [14]", "NoChar": "NoChar [54]",
    "lambda12=0": "λ1,2 = 0", "lambda1=0": "λ1 = 0", "lambda2=0": "λ2 = 0", "TRAL": "TRAL",
}

#: table -> method -> (RMSE mean, RMSE ±, ER % mean, ER % ±).
TABLES: dict[str, dict[str, tuple[float, float, float, float]]] = {
    "familiar": {  # Table I
        "LfD": (0.39, 0.20, 21.35, 10.16),
        "SMAL": (0.34, 0.18, 12.5, 10.10),
        "NoChar": (0.17, 0.08, 10.75, 4.12),
        "lambda12=0": (0.13, 0.05, 7.48, 4.96),
        "lambda1=0": (0.11, 0.04, 5.33, 3.40),
        "lambda2=0": (0.08, 0.04, 3.40, 2.41),
        "TRAL": (0.05, 0.03, 2.41, 1.76),
    },
    "unfamiliar": {  # Table II
        "LfD": (0.35, 0.21, 33.15, 19.59),
        "SMAL": (0.29, 0.19, 29.35, 16.80),
        "NoChar": (0.23, 0.07, 20.73, 6.26),
        "lambda12=0": (0.16, 0.05, 22.82, 6.97),
        "lambda1=0": (0.11, 0.03, 14.22, 7.52),
        "lambda2=0": (0.08, 0.04, 13.14, 4.56),
        "TRAL": (0.06, 0.03, 7.45, 3.89),
    },
}

TABLE_NAMES = {"familiar": "Table I", "unfamiliar": "Table II"}

#: Fig. 6 statements (Sec. V-E), checked by the reproduction against its own importances.
FIG6_STATEMENTS: tuple[str, ...] = (
    "IMU and terrain variance are the most discriminative modalities for both terrain and behaviour",
    "HOG is discriminative for terrain classification but not for behaviour generation",
    "LBP exhibits the opposite: discriminative for behaviour but not for terrain",
    "features from colour images are more discriminative than features from depth images",
)

#: Sec. V-B: "TRAL shows stable performance when λ1, λ2 ∈ (0.05, 5)".
LAMBDA_INTERVAL = (0.05, 5.0)
