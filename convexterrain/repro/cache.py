"""The default simulated dataset, built once and cached as a compressed ``.npz``.

Location: ``$CONVEXTERRAIN_CACHE`` if set, else ``$XDG_CACHE_HOME/convexterrain``, else
``~/.cache/convexterrain``. The file name carries the simulator version, so a change of
the physics never serves stale data; a missing, unreadable or mismatching file is rebuilt
(written atomically by :meth:`TerrainDataset.save`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ..data import TerrainDataset, load_dataset
from ..errors import DataError
from .terrain_dataset import SIM_VERSION, default_jobs, simulate_dataset

DEFAULTS = {"runs_per_terrain": 20, "seed": 0, "width": 640, "height": 480, "n_instances": 4000}


def cache_dir() -> Path:
    """Directory of cached datasets (see the module docstring)."""
    env = os.environ.get("CONVEXTERRAIN_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "convexterrain"


def _matches(ds: TerrainDataset, params: dict) -> bool:
    m = ds.meta
    return m.get("sim_version") == SIM_VERSION and all(m.get(k) == v for k, v in params.items())


def cached_dataset(path: Path, params: dict, build: Callable[[], TerrainDataset]) -> TerrainDataset:
    """Load ``path`` if it holds a dataset built with ``params``; otherwise ``build()`` it and save it there."""
    if path.exists():
        try:
            ds = load_dataset(path)
            if _matches(ds, params):
                return ds
        except DataError:
            pass  # corrupt or foreign file: rebuild below
    ds = build()
    ds.save(path)
    return ds


def default_dataset(progress: bool = True) -> TerrainDataset:
    """The deterministic default dataset: 5 terrains × 20 runs, 4000 instances, 640 × 480 frames.

    Built on first use (a few minutes, on up to two processes) and cached; see the module docstring.
    """
    path = cache_dir() / f"tral-sim-v{SIM_VERSION}-seed{DEFAULTS['seed']}.npz"
    return cached_dataset(path, DEFAULTS,
                          lambda: simulate_dataset(**DEFAULTS, progress=progress, n_jobs=default_jobs()))
