"""Paired statistics of the TRAL tables: which differences between methods the data support.

Every comparison pairs two methods over the same test runs (per-run RMSE of ground
velocity, from ``runs.csv``): mean difference, a bootstrap 95 % interval, the Wilcoxon
signed-rank p-value (:func:`convexterrain.paired.paired_comparison`), and Holm's correction
over *all* pairs of methods of the protocol (:func:`convexterrain.paired.holm`) — the family
is every pairwise comparison a reader could make from the table, so a difference called
supported stays supported whichever pair the reader picks.

The runs of the unfamiliar protocol are not exchangeable in the way the bootstrap assumes:
all runs of a held-out terrain share one fitted model, so effects come in terrain-sized
clusters. Each comparison therefore also reports on how many terrains A's mean RMSE is the
smaller one (``terrains_a_better``), which the verdict in words uses alongside the p-value.
"""

from __future__ import annotations

from collections import defaultdict
from itertools import combinations
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..paired import holm, paired_comparison
from .tral_outputs import read_csv, write_csv

ALPHA = 0.05
N_BOOT = 10_000
#: The rows the Markdown tables compare every other method with.
FOCUS = ("TRAL", "Ridge")


def paired_table(runs: list[dict], protocol: str, methods: list[str], seed: int = 0) -> list[dict]:
    """Every pair of ``methods`` on the protocol's test runs, Holm-adjusted over the pairs."""
    score: dict[str, dict[tuple, float]] = defaultdict(dict)
    terrain: dict[tuple, str] = {}
    for r in runs:
        if r["protocol"] == protocol:
            key = (r.get("level", ""), r["fold"], r["run"])
            score[r["method"]][key] = float(r["rmse"])
            terrain[key] = r["terrain"]
    present = [m for m in methods if score.get(m)]
    rows = []
    for a, b in combinations(present, 2):
        keys = sorted(score[a].keys() & score[b].keys())
        if len(keys) < 2:
            continue
        va, vb = np.array([score[a][k] for k in keys]), np.array([score[b][k] for k in keys])
        c = paired_comparison(va, vb, n_boot=N_BOOT, seed=seed)
        ts = sorted({terrain[k] for k in keys})
        diff = [np.mean([score[a][k] - score[b][k] for k in keys if terrain[k] == t]) for t in ts]
        rows.append({"protocol": protocol, "a": a, "b": b, **c.as_dict(), "terrains": len(ts),
                     "terrains_a_better": int(np.sum(np.array(diff) < 0)),
                     "terrains_b_better": int(np.sum(np.array(diff) > 0))})
    for row, p in zip(rows, holm([r["p_value"] for r in rows]) if rows else []):
        row["p_holm"] = float(p)
        row["supported"] = bool(p < ALPHA)
    return rows


def _orient(row: dict, focus: str) -> dict:
    """The row as ``focus − other`` (the sign flips when focus is the pair's B)."""
    if row["a"] == focus:
        return row
    flipped = dict(row, a=row["b"], b=row["a"], mean_a=row["mean_b"], mean_b=row["mean_a"],
                   mean_difference=-row["mean_difference"], ci_low=-row["ci_high"], ci_high=-row["ci_low"],
                   wins_a=row["wins_b"], wins_b=row["wins_a"], terrains_a_better=row["terrains_b_better"],
                   terrains_b_better=row["terrains_a_better"])
    return flipped


def verdict(rows: list[dict], focus: str, labels: dict[str, str]) -> str:
    """One paragraph in words: which differences of ``focus`` with the other methods are supported."""
    mine = [_orient(r, focus) for r in rows if focus in (r["a"], r["b"])]
    if not mine:
        return ""
    better = [r for r in mine if r["supported"] and r["mean_difference"] < 0]
    worse = [r for r in mine if r["supported"] and r["mean_difference"] > 0]
    tied = [r for r in mine if not r["supported"]]

    def names(rs: list[dict]) -> str:
        return ", ".join(f"{labels.get(r['b'], r['b'])} ({r['mean_difference']:+.3f} m/s)" for r in rs) or "none"

    return (f"{labels.get(focus, focus)}: lower RMSE than {names(better)}; higher than {names(worse)}; "
            f"no difference the data support (Holm-adjusted p ≥ {ALPHA}) with "
            + (", ".join(labels.get(r["b"], r["b"]) for r in tied) or "none") + ".")


def paired_markdown(rows_by_protocol: dict[str, list[dict]], labels: dict[str, str], titles: dict[str, str]) -> str:
    """The comparisons with :data:`FOCUS` as Markdown tables, each followed by the verdict in words."""
    parts = ["Paired over the same test runs: per-run RMSE of ground velocity (m/s), difference A − B "
             "(negative: A is better), percentile bootstrap 95 % interval (10 000 resamples of the runs), "
             "two-sided Wilcoxon signed-rank p-value, Holm's correction over all pairs of methods of the "
             f"protocol; supported = Holm-adjusted p < {ALPHA}. † not in the paper.\n"]
    for protocol, rows in rows_by_protocol.items():
        parts.append(f"\n**{titles.get(protocol, protocol)}**\n")
        for focus in FOCUS:
            mine = [_orient(r, focus) for r in rows if focus in (r["a"], r["b"])]
            if not mine:
                continue
            parts.append("\n| A | B | runs | A − B | 95 % interval | runs A better | terrains A better | "
                         "p (Wilcoxon) | p (Holm) | supported |\n|---|---|---|---|---|---|---|---|---|---|\n")
            for r in mine:
                parts.append(f"| {labels.get(r['a'], r['a'])} | {labels.get(r['b'], r['b'])} | {r['n']} | "
                             f"{r['mean_difference']:+.3f} | [{r['ci_low']:+.3f}, {r['ci_high']:+.3f}] | "
                             f"{r['wins_a']}/{r['n']} | {r['terrains_a_better']}/{r['terrains']} | "
                             f"{r['p_value']:.2g} | {r['p_holm']:.2g} | {'yes' if r['supported'] else 'no'} |\n")
            parts.append("\n" + verdict(rows, focus, labels) + "\n")
    return "".join(parts)


def write_paired(out: Path, methods: list[str], labels: dict[str, str], titles: dict[str, str],
                 runs_file: str = "runs.csv", stem: str = "paired") -> dict[str, list[dict]]:
    """``paired.csv`` (every pair of every protocol) and ``paired.md`` from a run's ``runs.csv``."""
    runs = read_csv(out / runs_file)
    tables = {p: paired_table(runs, p, methods) for p in ("familiar", "unfamiliar")}
    tables = {p: rows for p, rows in tables.items() if rows}
    write_csv(out / f"{stem}.csv", [r for rows in tables.values() for r in rows])
    text = paired_markdown(tables, labels, titles)
    atomic_write(out / f"{stem}.md", lambda fh: fh.write(text), binary=False)
    return tables
