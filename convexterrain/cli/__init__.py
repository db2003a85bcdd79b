"""The ``convexterrain`` command line: thin wrappers that parse, call the library, and print.

Each subcommand is one module of this package with a ``register(subparsers)`` function;
:data:`SUBCOMMANDS` lists them in the order ``--help`` shows them. Adding a subcommand is
a module and a line here.

Exit codes: 0 success, 1 a failed check or computation (a verification that does not pass,
a solver that fails, sweep tasks that fail), 2 bad usage or bad input (argparse errors,
:class:`~convexterrain.DataError`, unreadable or unwritable files). Errors are one line on
stderr; ``--debug`` (anywhere on the command line) shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from ..errors import DataError, SolverError

#: Modules of this package, one per subcommand (or pair of closely related ones).
SUBCOMMANDS: tuple[str, ...] = (
    "fit",
    "predict",
    "simulate",
    "import_bag",
    "verify",
    "sweep",
    "plot",
    "reproduce",
    "bench",
)

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class PlainParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose help is plain terminal text.

    Descriptions and epilogs keep their line breaks (the examples are laid out by hand), and
    the reStructuredText literal markup of docstrings used as help (````x````) is dropped.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)

    def format_help(self) -> str:
        return super().format_help().replace("``", "")

    def format_usage(self) -> str:
        return super().format_usage().replace("``", "")


def build_parser() -> argparse.ArgumentParser:
    parser = PlainParser(
        prog="convexterrain",
        description="convexterrain: TRAL with certified solvers, its baselines, and the papers' reproductions.",
        epilog="examples:\n"
               "  convexterrain simulate --out runs.npz --runs 2 --width 160 --height 120\n"
               "  convexterrain fit --data runs.npz --solvers mm --save model.npz\n"
               "  convexterrain predict model.npz --data runs.npz --out pred.csv\n"
               "  convexterrain SUBCOMMAND --help   (each subcommand's options and an example)\n\n"
               "exit codes: 0 ok, 1 a failed check or computation, 2 bad usage or input",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks (accepted anywhere on the line)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND", parser_class=PlainParser)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"convexterrain: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)
    with warnings.catch_warnings():
        if not debug:
            warnings.showwarning = _show_warning
        try:
            return int(args.func(args))
        except (DataError, OSError) as exc:
            if debug:
                raise
            print(f"convexterrain: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except SolverError as exc:
            if debug:
                raise
            print(f"convexterrain: solver failed: {exc}", file=sys.stderr)
            return EXIT_FAILED
        except KeyboardInterrupt:
            print("convexterrain: interrupted", file=sys.stderr)
            return 130
        except Exception as exc:  # an unexpected failure: one line, the traceback only on request
            if debug:
                raise
            print(f"convexterrain: internal error: {type(exc).__name__}: {exc} (rerun with --debug for the "
                  "traceback)", file=sys.stderr)
            return EXIT_FAILED
