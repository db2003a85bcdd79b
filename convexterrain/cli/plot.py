"""``convexterrain plot RESULTS [--out PNG]``: draw a saved results file."""

from __future__ import annotations

import argparse
import json


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..plots import plot_results

    path, _ = plot_results(args.results, args.out, args.kind)
    print(json.dumps({"out": str(path)}) if args.json else f"wrote {path}")
    return 0


def register(sub) -> None:
    from ..plots import KINDS

    p = sub.add_parser(
        "plot", help="draw a figure from a saved results file (sweep, model, predictions, reproductions, ...)",
        description="Draw a figure from a saved results file with matplotlib; the kind is recognised from the\n"
                    "file: a sweep CSV (box plots of test RMSE and terrain accuracy per lam1, lam2), a\n"
                    "convergence-study CSV (gap vs iteration and time), a model .npz (modality importance,\n"
                    "Fig. 6), a predict CSV (predicted controls, coloured by predicted terrain), the TRAL\n"
                    "reproduction's runs.csv (box plots of per-run RMSE and ER beside the paper's numbers),\n"
                    "the PU reproduction's maps.npz (traversability maps) or the RTILE reproduction's\n"
                    "results.json (planned paths and prediction maps).",
        epilog="examples:\n  convexterrain plot sweep.csv\n  convexterrain plot model.npz --out importance.png\n"
               "  convexterrain plot verification/results/convergence.csv --out convergence.png\n"
               "  convexterrain plot paper_repro/tral/results/runs.csv --out tral_boxes.png\n"
               "  convexterrain plot paper_repro/pu/results/maps.npz --out pu_maps.png\n"
               "  convexterrain plot paper_repro/rtile/results/results.json --out rtile.png")
    p.add_argument("results", help="the results file")
    p.add_argument("--out", help="PNG to write (default: beside RESULTS, .png)")
    p.add_argument("--kind", choices=KINDS, help="override the recognised kind")
    p.add_argument("--json", action="store_true", help="print the output path as JSON")
    p.set_defaults(func=_cmd_plot)
