"""``convexterrain reproduce PAPER [--quick] [--out DIR]``: regenerate a paper's tables and figures.

Each reproduction is a module of :mod:`convexterrain.repro` listed in :data:`REPRODUCTIONS`
that provides ``add_arguments(parser)`` (its own options beyond ``--quick`` and ``--out``)
and ``run(args) -> int``. A paper whose reproduction is not written yet has no entry, so
the command never offers what it cannot do.
"""

from __future__ import annotations

import argparse
import importlib

#: paper name -> module of convexterrain.repro implementing its reproduction.
REPRODUCTIONS: dict[str, str] = {
    "tral": "convexterrain.repro.tral",
    "rtile": "convexterrain.repro.rtile",
    "pu": "convexterrain.repro.pu",
}


def _cmd_reproduce(args: argparse.Namespace) -> int:
    return int(args.reproduction.run(args))


def register(sub) -> None:
    if not REPRODUCTIONS:
        return
    p = sub.add_parser("reproduce", help="regenerate a paper's tables and figures beside the paper's numbers",
                       epilog=f"example:\n  convexterrain reproduce {next(iter(REPRODUCTIONS))} --quick")
    papers = p.add_subparsers(dest="paper", required=True)
    for name, module_name in REPRODUCTIONS.items():
        module = importlib.import_module(module_name)
        q = papers.add_parser(name, help=(module.__doc__ or name).strip().splitlines()[0])
        q.add_argument("--quick", action="store_true", help="fewer runs and folds (under two minutes)")
        q.add_argument("--out", default=None, help="results directory (default: paper_repro/<paper>/results)")
        q.add_argument("--fresh", action="store_true",
                       help="discard the finished units of an interrupted run in --out instead of resuming it")
        module.add_arguments(q)
        q.set_defaults(func=_cmd_reproduce, reproduction=module)
