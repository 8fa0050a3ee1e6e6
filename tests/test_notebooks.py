"""Every notebook in notebooks/ runs top to bottom (nbclient, a fresh python3 kernel), on small batches.

Reference: the notebooks themselves; a cell that raises fails the test.  ``MJXLEG_NOTEBOOK_QUICK=1``
makes them use short impacts and few variants; ``MJXLEG_NOTEBOOK_OUT`` sends their files to a temp
directory.  Tolerance: none (execution must succeed, and each writes the files it promises).
"""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
WRITES = {"01_quickstart": ["01_strip.png"], "02_sweeps": ["02_shape_mass/run.json", "02_risk/run.json"],
          "03_calibration": ["03_optimal_mass.png"]}


def test_notebooks_present():
    assert [p.stem for p in NOTEBOOKS] == sorted(WRITES)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
@pytest.mark.slow
def test_notebook_executes(path, tmp_path, monkeypatch):
    monkeypatch.setenv("MJXLEG_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("MJXLEG_NOTEBOOK_OUT", str(tmp_path))
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    for f in WRITES[path.stem]:
        assert (tmp_path / f).exists(), f
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                 if "image/png" in o.get("data", {}))
    assert images >= 2, f"{path.stem}: {images} figures shown"
