"""What the ``verification/`` scripts share: arguments, the default instance, the manifest.

Each script stays runnable alone (``python verification/check_optimality.py``); this module
holds the parts that would otherwise be copied five times.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

from ..data import TerrainDataset, load_dataset
from ..data.synthetic import make_tral_instance
from ..provenance import versions as versions  # the scripts' manifests (re-exported)

# The default instance of every script: moderate size, half the modalities informative.
DEFAULT_INSTANCE = {"n": 1000, "modality_sizes": (10, 10, 10, 10, 10, 10), "n_classes": 4, "n_controls": 2}


@dataclass(frozen=True)
class Instance:
    """A dataset plus where it came from (for the manifest)."""

    dataset: TerrainDataset
    source: dict


def base_parser(description: str, out_default: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--data", help="a TerrainDataset .npz (convexterrain.load_dataset); default: a generated instance")
    p.add_argument("--out", default=out_default, help=f"JSON report path (default {out_default})")
    p.add_argument("--seed", type=int, default=0, help="seed of the generated instance (default 0)")
    p.add_argument("--lam1", type=float, default=0.1, help="weight of the R-norm, Eq. (4) (default 0.1)")
    p.add_argument("--lam2", type=float, default=0.1, help="weight of the A-norm, Eq. (4) (default 0.1)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return p


def load_instance(data: str | None, seed: int = 0, **overrides: object) -> Instance:
    """``--data`` if given, else ``make_tral_instance`` with :data:`DEFAULT_INSTANCE`."""
    if data:
        return Instance(load_dataset(data), {"kind": "file", "path": str(data)})
    kw = {**DEFAULT_INSTANCE, **overrides, "seed": seed}
    return Instance(make_tral_instance(**kw), {"kind": "make_tral_instance", **{k: v for k, v in kw.items()}})


def progress_printer(quiet: bool):
    def say(msg: str) -> None:
        if not quiet:
            print(msg, file=sys.stderr, flush=True)

    return say
