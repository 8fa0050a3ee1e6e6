"""Every notebook in notebooks/ runs top to bottom (nbclient, a fresh python3 kernel), on small batches.

Reference: the notebooks themselves; a cell that raises fails the test.  The kernel starts as a user's
would on this machine: its environment is this process's without ``MUJOCO_GL``, ``PYOPENGL_PLATFORM`` and
``MPLBACKEND`` (this test process is itself an entry point and has set up its own), so a notebook that
does not set up its process (``mjxleg.entry.setup_process``) fails here.  ``MJXLEG_NOTEBOOK_QUICK=1``
makes them use short impacts and few variants; ``MJXLEG_NOTEBOOK_OUT`` sends their files to a temp
directory; ``MJXLEG_CACHE_DIR`` stays the test run's cache folder.  Tolerance: none (execution must
succeed, and each writes the files it promises).
"""

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
WRITES = {"01_quickstart": ["01_strip.png"], "02_sweeps": ["02_shape_mass/run.json", "02_risk/run.json"],
          "03_calibration": ["03_optimal_mass.png"]}
# what an entry point (this test process, a notebook's first cell) sets up, and a user's shell does not
SET_UP_BY_ENTRY_POINTS = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "MPLBACKEND")


def kernel_env(out_dir) -> dict:
    """The environment of a notebook's kernel: a user's, plus quick mode and a temp output folder."""
    env = {k: v for k, v in os.environ.items() if k not in SET_UP_BY_ENTRY_POINTS}
    env.update(MJXLEG_NOTEBOOK_QUICK="1", MJXLEG_NOTEBOOK_OUT=str(out_dir))
    return env


def test_notebooks_present():
    assert [p.stem for p in NOTEBOOKS] == sorted(WRITES)


def test_kernel_env_is_a_users():
    env = kernel_env("/tmp/x")
    assert not set(SET_UP_BY_ENTRY_POINTS) & set(env)
    assert env["MJXLEG_NOTEBOOK_QUICK"] == "1" and env["MJXLEG_NOTEBOOK_OUT"] == "/tmp/x"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
@pytest.mark.slow
def test_notebook_executes(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute(env=kernel_env(tmp_path))
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    for f in WRITES[path.stem]:
        assert (tmp_path / f).exists(), f
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                 if "image/png" in o.get("data", {}))
    assert images >= 2, f"{path.stem}: {images} figures shown"
