"""Verdicts on the experimental claims of the TRAL paper's Sec. V, from a run's saved files.

Each verdict is "agrees", "disagrees" (or "partly" where a statement has several parts),
with the figures it rests on. The tests are fixed here, before any result is seen:

* Tables I / II orderings: the methods ranked by mean RMSE (and by mean ER) against the
  paper's ranking of the same column; "agrees" only for the identical order, with Kendall's τ
  and the paper's headline statements (TRAL best; every TRAL variant better than every
  baseline) reported separately.
* λ stability: the mean per-run RMSE over the sweep points inside [0.05, 5] varies by at
  most 10 % of its smallest value.
* Fig. 6: a modality is "discriminative" for a task when its normalised importance exceeds
  the uniform share 1/m; "most discriminative" means ranked first and second. HOG and LBP
  combine their colour and depth modalities (compared to 2/m); colour versus depth compares
  HOG-colour with HOG-depth and LBP-colour with LBP-depth for both tasks.
* Timing: per-frame rates at 640 × 480 against 20 Hz (with feature extraction) and 80 Hz
  (TRAL alone, Eq. 6 on one frame).
"""

from __future__ import annotations

from pathlib import Path

from scipy.stats import kendalltau

from .tral_outputs import importance_means, read_csv
from .tral_paper import LAMBDA_INTERVAL, TABLE_NAMES, TABLES

STABILITY_RTOL = 0.10


def _rank(values: dict[str, float]) -> list[str]:
    return sorted(values, key=lambda m: values[m], reverse=True)  # worst first, as the paper lists


def ordering_claims(tables: dict[str, list[dict]]) -> list[dict]:
    """Orderings of Tables I and II by RMSE and by ER, and the headline statements."""
    out = []
    baselines = ("LfD", "SMAL", "NoChar")
    for protocol, rows in tables.items():
        rows = [r for r in rows if r["method"] in TABLES[protocol]]  # the paper's rows (no reference rows)
        ours = {r["method"]: float(r["rmse_mean"]) for r in rows}
        ours_er = {r["method"]: float(r["er_percent_mean"]) for r in rows}
        methods = list(ours)
        for metric, mine, col in (("RMSE", ours, 0), ("ER", ours_er, 2)):
            paper = {m: TABLES[protocol][m][col] for m in methods}
            tau = kendalltau([paper[m] for m in methods], [mine[m] for m in methods]).statistic
            same = _rank(mine) == _rank(paper)
            out.append({"claim": f"{TABLE_NAMES[protocol]} ordering by {metric} (worst to best): "
                                 + " > ".join(_rank(paper)),
                        "verdict": "agrees" if same else "disagrees",
                        "evidence": "ours: " + " > ".join(_rank(mine)) + f"; Kendall tau {tau:.2f}"})
        if "TRAL" in ours:
            best = min(ours, key=ours.get)
            out.append({"claim": f"{TABLE_NAMES[protocol]}: full TRAL has the lowest RMSE",
                        "verdict": "agrees" if best == "TRAL" else "disagrees",
                        "evidence": f"lowest mean RMSE: {best} ({ours[best]:.3f} m/s); TRAL {ours['TRAL']:.3f} m/s"})
        tral_rows = [m for m in methods if m not in baselines]
        base_rows = [m for m in methods if m in baselines]
        if tral_rows and base_rows:
            worst_tral = max(tral_rows, key=ours.get)
            best_base = min(base_rows, key=ours.get)
            ok = ours[worst_tral] < ours[best_base]
            out.append({"claim": f"{TABLE_NAMES[protocol]}: every TRAL variant beats every baseline (RMSE)",
                        "verdict": "agrees" if ok else "disagrees",
                        "evidence": f"worst TRAL variant {worst_tral} {ours[worst_tral]:.3f}, best baseline "
                                    f"{best_base} {ours[best_base]:.3f} m/s"})
    if {"familiar", "unfamiliar"} <= tables.keys():
        fam = {r["method"]: float(r["rmse_mean"]) for r in tables["familiar"] if r["method"] in TABLES["familiar"]}
        unf = {r["method"]: float(r["rmse_mean"]) for r in tables["unfamiliar"]}
        worse = [m for m in fam if m in unf and unf[m] > fam[m]]
        out.append({"claim": "all approaches have higher errors on unfamiliar than on familiar terrains (Sec. V-D)",
                    "verdict": "agrees" if len(worse) == len(fam) else ("partly" if worse else "disagrees"),
                    "evidence": f"higher RMSE on unfamiliar for {len(worse)} of {len(fam)}: {', '.join(worse)}"})
    return out


def stability_claim(out: Path) -> dict | None:
    """Sec. V-B: "TRAL shows stable performance when λ1, λ2 ∈ (0.05, 5)"."""
    path = out / "lambda_sweep.csv"
    if not path.exists():
        return None
    rows = read_csv(path)
    lo, hi = LAMBDA_INTERVAL
    inside = [float(r["rmse_mean"]) for r in rows if lo <= float(r["lam"]) <= hi]
    if not inside:
        return None
    spread = (max(inside) - min(inside)) / min(inside)
    pts = ", ".join(f"λ={float(r['lam']):g}: {float(r['rmse_mean']):.4f}" for r in rows)
    return {"claim": "stable performance when λ1, λ2 ∈ (0.05, 5) (sweep λ1 = λ2)",
            "verdict": "agrees" if spread <= STABILITY_RTOL else "disagrees",
            "evidence": f"spread of mean RMSE inside [0.05, 5]: {100 * spread:.1f} % (test: ≤ "
                        f"{100 * STABILITY_RTOL:.0f} %); {pts}"}


def fig6_claims(out: Path) -> list[dict]:
    """The four statements of Sec. V-E about Fig. 6."""
    if not (out / "importance.csv").exists():
        return []
    names, terrain, behavior = importance_means(out)
    if not names:
        return []
    m = len(names)
    imp = {"terrain": dict(zip(names, terrain)), "behaviour": dict(zip(names, behavior))}

    def share(task: str, mods: tuple[str, ...]) -> float:
        return float(sum(imp[task].get(k, 0.0) for k in mods))

    def top2(task: str) -> list[str]:
        return sorted(imp[task], key=imp[task].get, reverse=True)[:2]

    fmt = "; ".join(f"{n}: terrain {t:.3f}, behaviour {b:.3f}" for n, t, b in zip(names, terrain, behavior))
    res = []
    ok = all(set(top2(task)) == {"imu", "variance"} for task in imp)
    res.append({"claim": "IMU and terrain variance are the most discriminative modalities for both tasks",
                "verdict": "agrees" if ok else "disagrees",
                "evidence": f"top two: terrain {top2('terrain')}, behaviour {top2('behaviour')}"})
    for label, mods, want in (("HOG", ("hog_color", "hog_depth"), (True, False)),
                              ("LBP", ("lbp_color", "lbp_depth"), (False, True))):
        got = (share("terrain", mods) > 2 / m, share("behaviour", mods) > 2 / m)
        verdict = "agrees" if got == want else ("partly" if got[0] == want[0] or got[1] == want[1] else "disagrees")
        claim = ("HOG is discriminative for terrain but not for behaviour" if label == "HOG"
                 else "LBP is the opposite: discriminative for behaviour but not for terrain")
        res.append({"claim": claim, "verdict": verdict,
                    "evidence": f"{label} share: terrain {share('terrain', mods):.3f}, behaviour "
                                f"{share('behaviour', mods):.3f} (uniform share of two modalities {2 / m:.3f})"})
    pairs = [(task, a, b) for task in imp for a, b in (("hog_color", "hog_depth"), ("lbp_color", "lbp_depth"))]
    wins = [imp[t][a] > imp[t][b] for t, a, b in pairs]
    res.append({"claim": "colour-image features are more discriminative than depth-image features",
                "verdict": "agrees" if all(wins) else ("partly" if any(wins) else "disagrees"),
                "evidence": f"colour beats depth in {sum(wins)} of {len(wins)} comparisons (HOG, LBP × two tasks)"})
    res.append({"claim": "(figures) normalised importances, mean over folds", "verdict": "", "evidence": fmt})
    return res


def timing_claims(timing: dict) -> list[dict]:
    """20 Hz with feature extraction, 80 Hz without (Sec. V-E), per frame at 640 × 480."""
    if not timing:
        return []
    feat, pred = timing["feature_extraction_s_median"], timing["tral_prediction_s_median"]
    return [
        {"claim": "80 Hz without feature extraction (TRAL, Eq. 6, one frame)",
         "verdict": "agrees" if 1 / pred >= 80 else "disagrees",
         "evidence": f"{pred * 1e6:.1f} µs per frame ({1 / pred:,.0f} Hz), median of {timing['n_predictions']}"},
        {"claim": f"20 Hz including feature extraction ({timing['width']} × {timing['height']})",
         "verdict": "agrees" if 1 / (feat + pred) >= 20 else "disagrees",
         "evidence": f"{(feat + pred) * 1e3:.1f} ms per frame ({1 / (feat + pred):.1f} Hz), median of "
                     f"{timing['n_frames']} simulated {timing['width']}×{timing['height']} frames, "
                     f"{timing['threads']}"},
    ]


def naming_note() -> dict:
    """The λ-variant naming of Sec. V-B against Eqs. (2), (4), (5)."""
    return {"claim": "Sec. V-B: (λ1, λ2) = (0, 0.1) identifies features 'only useful for terrain classification', "
                     "(0.1, 0) 'only useful for behavior generation'",
            "verdict": "disagrees with the equations",
            "evidence": "In Eq. (4) λ1 weighs ‖V‖_R (Eq. 2: per terrain column i and modality j, terrain "
                        "classification) and λ2 weighs ‖VU‖_A (Eq. 5: per modality over all controls, "
                        "behaviour). So (0, 0.1) regularises behaviour only and (0.1, 0) terrain only: the prose "
                        "swaps them. The tables here keep the paper's row labels λ1 = 0 and λ2 = 0 and follow "
                        "the equations for what each fits."}


def claims_markdown(claims: list[dict]) -> str:
    lines = ["| claim | verdict | evidence |", "|---|---|---|"]
    lines += [f"| {c['claim']} | {c['verdict']} | {c['evidence']} |" for c in claims]
    return "\n".join(lines) + "\n"

