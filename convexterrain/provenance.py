"""Provenance of a results file: the versions and the git revision it was made with.

Every manifest the project writes (reproductions, sweeps, checkpoints, benchmarks, the
verification report) records these two, so a number can be traced to the code and the
libraries that printed it.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

#: The distributions whose versions a manifest records by default: the package and what its numbers depend on.
PACKAGES = ("convexterrain", "numpy", "scipy", "scikit-learn", "cvxpy", "clarabel", "scs", "osqp",
            "opencv-python-headless", "matplotlib")


def versions(packages: Iterable[str] = PACKAGES) -> dict:
    """Python, the platform, the CPU count and the installed version of each of ``packages`` (None if absent)."""
    out: dict = {"python": sys.version.split()[0], "platform": platform.platform(), "cpu_count": os.cpu_count()}
    for pkg in packages:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def git_revision() -> str | None:
    """HEAD of the checkout the package runs from, with ``+dirty`` if tracked files differ from it.

    None outside a git checkout (an installed wheel) or without git. Untracked files do not
    count: a results directory being written is not a change of the code. Call it before a run
    rewrites tracked results, or the run marks its own revision dirty.
    """

    def git(*cmd: str) -> str | None:
        try:
            r = subprocess.run(["git", *cmd], capture_output=True, text=True, timeout=10,
                               cwd=Path(__file__).resolve().parent)
        except (OSError, subprocess.SubprocessError):
            return None
        return r.stdout.strip() if r.returncode == 0 else None

    rev = git("rev-parse", "HEAD")
    if not rev:
        return None
    return rev + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")
