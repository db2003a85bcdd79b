"""``convexterrain bench``: the fast solver against the floor, the other solvers and skglm / celer."""

from __future__ import annotations

import argparse
from pathlib import Path


def _cmd_bench(args: argparse.Namespace) -> int:
    from .. import bench

    only = tuple(args.only.split(",")) if args.only else None
    rows = bench.run(quick=args.quick, repeats=args.repeats, only=only)
    csv_path, md_path = bench.write(rows, Path(args.out), args.quick)
    print(md_path.read_text())
    print(f"wrote {csv_path} and {md_path}")
    bad = [r for r in rows if r.agrees is False]
    for r in bad:
        print(f"disagreement: {r.section}: {r.method} reached F = {r.objective:.12g}")
    return 1 if any(r.method == "fast" for r in bad) else 0


def register(sub) -> None:
    p = sub.add_parser("bench", help="benchmark the fast solver (writes bench.csv and BENCHMARKS.md)",
                       description="Time the fast solver against Clarabel, SCS, mm and (if installed) skglm and "
                                   "celer,\nas medians and same-process ratios; every row checks that the solvers "
                                   "reached\nthe same objective. Exit code 1 when fast disagrees.",
                       epilog="examples:\n  convexterrain bench --quick --out bench-results\n"
                              "  convexterrain bench --out bench-results     (full sizes; pip install '.[bench]' "
                              "for skglm and celer)\n"
                              "  convexterrain bench --only tral,path --out bench-results   (some sections)")
    p.add_argument("--quick", action="store_true", help="small sizes, one repeat (seconds, for the test suite)")
    p.add_argument("--repeats", type=int, default=None, help="runs per figure (default 3, 1 with --quick)")
    p.add_argument("--only", default=None, metavar="SECTIONS",
                   help="comma-separated sections to run: eq3, tral, scaling, path, predict (default: all)")
    p.add_argument("--out", default="bench-results", help="output directory (default: bench-results)")
    p.set_defaults(func=_cmd_bench)
