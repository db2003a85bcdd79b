"""Tables I–II, Figs. 4–6 and the λ sweep figure of the TRAL reproduction, from its saved files.

Every function here reads the CSV files a run wrote (``runs.csv``, ``fits.csv``,
``importance.csv``, ``lambda_sweep.csv``), so tables and figures can be redrawn without
refitting (``convexterrain reproduce tral --from-results``).
"""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..data.results import load_csv
from ..plots import importance_bars
from .tral_paper import METHODS, PAPER_LABELS, TABLE_NAMES, TABLES
from .tral_reference import REFERENCE_LABELS, REFERENCE_METHODS

#: Every row a table may have: the paper's, then the reference regressors († not in the paper).
TABLE_ROWS = METHODS + REFERENCE_METHODS
LABELS = {**PAPER_LABELS, **REFERENCE_LABELS}

PROTOCOL_OF_TABLE = {"table1": "familiar", "table2": "unfamiliar"}


def write_csv(path: Path, rows: list[dict]) -> Path:
    """Rows of dicts as CSV (columns: union of keys in first-seen order; dicts/lists as JSON), atomically."""
    cols: list[str] = []
    for row in rows:
        cols += [k for k in row if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: json.dumps(v) if isinstance(v, dict | list) else v for k, v in row.items()})
    return atomic_write(path, lambda fh: fh.write(buf.getvalue()), binary=False)


def read_csv(path: Path) -> list[dict]:
    return load_csv(path)  # strict: a damaged file is a DataError naming it


def paper_rows() -> list[dict]:
    """The paper's Tables I and II as rows (written to ``paper_numbers.csv``)."""
    return [{"table": TABLE_NAMES[p], "protocol": p, "method": m, "paper_label": PAPER_LABELS[m],
             "rmse_mean": v[0], "rmse_std": v[1], "er_percent_mean": v[2], "er_percent_std": v[3]}
            for p, tab in TABLES.items() for m, v in tab.items()]


def summarise(runs: list[dict], fits: list[dict], protocol: str) -> list[dict]:
    """One table row per method: mean (± std over test runs) of RMSE and ER beside the paper's.

    Reference rows (not in the paper) have empty paper columns.
    """
    out = []
    for m in TABLE_ROWS:
        r = [x for x in runs if x["protocol"] == protocol and x["method"] == m]
        if not r:
            continue
        rmse = np.array([float(x["rmse"]) for x in r])
        er = np.array([float(x["er_percent"]) for x in r])
        f = [x for x in fits if x["protocol"] == protocol and x["method"] == m]
        paper = TABLES[protocol].get(m, ("",) * 4)
        row = {"method": m, "label": LABELS[m], "test_runs": rmse.size,
               "rmse_mean": rmse.mean(), "rmse_std": rmse.std(ddof=1) if rmse.size > 1 else 0.0,
               "paper_rmse_mean": paper[0], "paper_rmse_std": paper[1],
               "er_percent_mean": er.mean(), "er_percent_std": er.std(ddof=1) if er.size > 1 else 0.0,
               "paper_er_percent_mean": paper[2], "paper_er_percent_std": paper[3],
               "train_time_s_mean": float(np.mean([float(x["train_time_s"]) for x in f]))}
        if f and f[0].get("certified"):
            row["certified_folds"] = f"{sum(x['certified'] == 'yes' for x in f)}/{len(f)}"
            row["status"] = ", ".join(sorted({x["status"] for x in f}))
        out.append(row)
    return out


def markdown_table(rows: list[dict], title: str) -> str:
    """The table in Markdown, ours beside the paper's."""
    head = ("| Approach | RMSE (m/s) | paper RMSE | ER (%) | paper ER (%) | train time (s) | TRAL fits certified |\n"
            "|---|---|---|---|---|---|---|\n")
    lines = [f"**{title}** (mean ± standard deviation over test runs; † not in the paper: reference "
             "regressors, hyper-parameters by validation on the training runs only)\n", head]

    def paper(mean: object, std: object) -> str:
        return "not in the paper" if mean in ("", None) else f"{float(mean):.2f} ± {float(std):.2f}"

    for r in rows:
        cert = r.get("certified_folds", "")
        if cert:
            cert += f" ({r['status']})"
        lines.append(f"| {r['label']} | {float(r['rmse_mean']):.3f} ± {float(r['rmse_std']):.3f} | "
                     f"{paper(r['paper_rmse_mean'], r['paper_rmse_std'])} | "
                     f"{float(r['er_percent_mean']):.2f} ± {float(r['er_percent_std']):.2f} | "
                     f"{paper(r['paper_er_percent_mean'], r['paper_er_percent_std'])} | "
                     f"{float(r['train_time_s_mean']):.1f} | {cert} |\n")
    return "".join(lines)


def write_tables(out: Path) -> dict[str, list[dict]]:
    """``table1.{csv,md}`` (familiar) and ``table2.{csv,md}`` (unfamiliar) from ``runs.csv`` / ``fits.csv``."""
    runs, fits = read_csv(out / "runs.csv"), read_csv(out / "fits.csv")
    tables = {}
    for name, protocol in PROTOCOL_OF_TABLE.items():
        rows = summarise(runs, fits, protocol)
        if not rows:
            continue
        write_csv(out / f"{name}.csv", rows)
        title = f"{TABLE_NAMES[protocol]}: {protocol} terrains, ground velocity"
        text = markdown_table(rows, title)
        atomic_write(out / f"{name}.md", lambda fh, t=text: fh.write(t), binary=False)
        tables[protocol] = rows
    return tables


def _save(fig: object, path: Path) -> None:
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110, bbox_inches="tight"), binary=True)


def boxplot_figure(out: Path, protocol: str, filename: str, title: str) -> Path | None:
    """Fig. 4 / 5: per-terrain box plots of per-run RMSE, one box per method (whiskers: min–max)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [r for r in read_csv(out / "runs.csv") if r["protocol"] == protocol]
    if not runs:
        return None
    terrains = list(dict.fromkeys(r["terrain"] for r in runs))
    methods = [m for m in METHODS if any(r["method"] == m for r in runs)]
    data: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in runs:
        data[(r["terrain"], r["method"])].append(float(r["rmse"]))
    fig, axes = plt.subplots(1, len(terrains), figsize=(3.0 * len(terrains), 3.6), sharey=True, squeeze=False)
    colours = plt.cm.tab10(np.arange(len(methods)))
    for ax, t in zip(axes[0], terrains):
        box = ax.boxplot([data[(t, m)] for m in methods], whis=(0, 100), patch_artist=True, widths=0.7)
        for patch, c in zip(box["boxes"], colours):
            patch.set_facecolor(c)
        ax.set_title(t)
        ax.set_xticks(np.arange(1, len(methods) + 1), [PAPER_LABELS[m].split(" [")[0] for m in methods],
                      rotation=60, fontsize=7)
    axes[0][0].set_ylabel("RMSE of ground velocity per test run (m/s)")
    fig.suptitle(title)
    _save(fig, out / filename)
    plt.close(fig)
    return out / filename


def importance_means(out: Path, method: str = "TRAL") -> tuple[list[str], np.ndarray, np.ndarray]:
    """Fig. 6 data: a method's normalised modality importances averaged over all folds of both protocols."""
    rows = [r for r in read_csv(out / "importance.csv") if r["method"] == method]
    names = list(dict.fromkeys(r["modality"] for r in rows))
    terrain = np.array([np.mean([float(r["terrain"]) for r in rows if r["modality"] == n]) for n in names])
    behavior = np.array([np.mean([float(r["behavior"]) for r in rows if r["modality"] == n]) for n in names])
    return names, terrain / terrain.sum(), behavior / behavior.sum()


def importance_figure(out: Path) -> Path | None:
    """Fig. 6: normalised modality importance for terrain classification and behaviour generation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not (out / "importance.csv").exists():
        return None
    names, terrain, behavior = importance_means(out)
    if not names:
        return None
    fig, ax = plt.subplots(figsize=(8, 3.4))
    importance_bars(ax, names, terrain, behavior)
    ax.set_title("Fig. 6: TRAL (λ1 = λ2 = 0.1), mean over all folds of both protocols")
    _save(fig, out / "fig6.png")
    plt.close(fig)
    return out / "fig6.png"


def sweep_figure(out: Path) -> Path | None:
    """Mean per-run RMSE against λ1 = λ2 (the paper's stability claim, Sec. V-B)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not (out / "lambda_sweep.csv").exists():
        return None
    rows = read_csv(out / "lambda_sweep.csv")
    lam = np.array([float(r["lam"]) for r in rows])
    rmse = np.array([float(r["rmse_mean"]) for r in rows])
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.semilogx(lam, rmse, "o-")
    ax.axvspan(0.05, 5, alpha=0.15, label="paper's interval (0.05, 5)")
    ax.set_xlabel("λ1 = λ2")
    ax.set_ylabel("mean RMSE per test run (m/s)")
    ax.legend(fontsize=8)
    _save(fig, out / "lambda_sweep.png")
    plt.close(fig)
    return out / "lambda_sweep.png"


def draw_all(out: Path) -> list[Path]:
    """Every table and figure from the saved files; returns the paths written."""
    write_tables(out)
    figs = [boxplot_figure(out, "familiar", "fig4.png", "Fig. 4: familiar terrains"),
            boxplot_figure(out, "unfamiliar", "fig5.png", "Fig. 5: unfamiliar terrains (each trained on the others)"),
            importance_figure(out), sweep_figure(out)]
    return [p for p in figs if p is not None]
