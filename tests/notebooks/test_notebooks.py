"""Every notebook in notebooks/ runs top to bottom (nbclient) on small settings.

The cell tagged ``parameters`` holds each notebook's settings; the test puts a cell with
smaller ones right after it (as papermill does), runs the notebook in a temporary folder,
and checks that it is committed without outputs.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

import convexterrain  # noqa: E402

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"
SMALL = {
    "quick_start.ipynb": "TERRAINS = ['grass', 'mud']\nRUNS_PER_TERRAIN = 2\nWIDTH, HEIGHT = 64, 64\n"
                         "INSTANCES = 24\nMAX_ITER = 3",
    "solver_crosscheck.ipynb": "N, SIZES, CLASSES, CONTROLS = 120, (4, 3, 5), 3, 2",
    "convergence_study.ipynb": "N, SIZES, CLASSES, CONTROLS = 150, (4, 3, 5), 3, 2\nMAX_ITER = 30",
    # The reproduction notebooks read the committed full runs; their live parts are the smallest runs there are.
    "tral_reproduction.ipynb": "LIVE = True",
    "rtile_baseline.ipynb": "LIVE = True",
    "pu_baseline.ipynb": "LIVE_PARAMS = {'max_length': 8.0, 'n_azimuth': 128}",
}


def test_every_notebook_has_small_settings():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(SMALL)


@pytest.mark.parametrize("name", sorted(SMALL))
def test_notebook_runs(name, tmp_path, monkeypatch):
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"{name} is committed with outputs"
    where = [i for i, c in enumerate(nb.cells) if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(where) == 1, f"{name} needs exactly one cell tagged 'parameters'"
    nb.cells.insert(where[0] + 1, nbformat.v4.new_code_cell(SMALL[name]))
    # The kernel imports the convexterrain these tests import (an installed one or this checkout).
    root = str(Path(convexterrain.__file__).resolve().parents[1])
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    assert list(tmp_path.iterdir()) == [], f"{name} left files behind"
