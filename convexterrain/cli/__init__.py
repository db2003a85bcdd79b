"""``convexterrain`` command line: thin wrappers that parse, call the library, and print.

Each subcommand is one module of this package with a ``register(subparsers)`` function;
:data:`SUBCOMMANDS` lists them in the order ``--help`` shows them. Adding a subcommand is
a module and a line here.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..errors import DataError, SolverError

#: Modules of this package, one per subcommand (or pair of closely related ones).
SUBCOMMANDS: tuple[str, ...] = (
    "fit",
    "simulate",
    "verify",
    "reproduce",
    "bench",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="convexterrain",
        description="convexterrain: TRAL with certified solvers, its baselines, and the papers' reproductions.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (DataError, SolverError) as exc:
        print(f"convexterrain: error: {exc}", file=sys.stderr)
        return 2
