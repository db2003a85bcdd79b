"""Regenerate paper_repro/rtile/results (Tables 3–5, Figs. 18–21 of the RTILE paper).

Run from the repository root: ``python paper_repro/rtile/reproduce.py [--quick] [--out DIR]``;
the same as ``convexterrain reproduce rtile``.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from convexterrain.cli import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main(["reproduce", "rtile", *sys.argv[1:]]))
