"""``mjxleg.viz.worker``: a child process draws a figure of ``mjxleg.viz.figures`` while its parent works.

Reference: the same figure drawn in this process, byte for byte (same matplotlib, same ``matplotlibrc``
settings).  Failures of the child are covered too: the parent then draws the figure itself and logs why.
"""

import logging
import sys
import time

import matplotlib
import numpy as np
import pytest

from mjxleg.errors import ParamError
from mjxleg.viz import figures, worker
from mjxleg.viz.worker import FigureWorker

X = np.arange(4.0)
ARGS = dict(x=X, ours={"a_Nm": 100.0 + 10 * X, "b_Nm": 80.0 - X}, x_ref=X[::2], ref={"a_Nm": [90.0, 130.0],
            "b_Nm": [70.0, 75.0]}, panels=[("moments [N m]", [("a", "a_Nm"), ("b", "b_Nm")])],
            xlabel="buttock mass [kg]", title="worker test", ref_label="seed", figsize=(6.0, 3.0),
            margins=dict(left=0.1, right=0.95, bottom=0.15, top=0.85))


def _here(path):
    """The figure drawn in this process with the settings of matplotlibrc, as a fresh child has them."""
    with matplotlib.rc_context():
        matplotlib.rc_file_defaults()
        figures.ours_vs_reference(path, **ARGS)
    return path.read_bytes()


def test_the_child_draws_the_png_this_process_would(tmp_path):
    w = FigureWorker(start=True)
    proc = w._proc
    assert proc is not None
    w.draw("ours_vs_reference", path=str(tmp_path / "child.png"), **ARGS)
    w.close()
    assert proc.returncode == 0
    assert (tmp_path / "child.png").read_bytes() == _here(tmp_path / "here.png")


def test_a_failing_child_leaves_the_figure_to_the_parent(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger=worker.__name__):
        with FigureWorker(start=True, command=[sys.executable, "-c", "import sys; sys.exit(3)"]) as w:
            w.draw("ours_vs_reference", path=str(tmp_path / "f.png"), **ARGS)
    assert (tmp_path / "f.png").read_bytes() == _here(tmp_path / "here.png")
    # the child may be gone before the figure is sent (a broken pipe) or after (its exit code)
    assert "figure worker failed" in caplog.text
    assert "exit code 3" in caplog.text or "cannot send it the figure" in caplog.text


def test_a_child_that_cannot_start_leaves_the_figure_to_the_parent(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger=worker.__name__):
        w = FigureWorker(start=True, command=[str(tmp_path / "no-such-python")])
        w.draw("ours_vs_reference", path=str(tmp_path / "f.png"), **ARGS)
        assert (tmp_path / "f.png").exists()          # drawn at once, here
        w.close()
    assert "cannot start the figure worker" in caplog.text


def test_an_idle_child_is_stopped_without_waiting_for_it():
    w = FigureWorker(start=True, command=[sys.executable, "-c", "import time; time.sleep(60)"])
    proc = w._proc
    t = time.perf_counter()
    w.close()
    assert proc.returncode is not None and time.perf_counter() - t < 10.0


def test_no_child_in_a_process_that_has_matplotlib():
    assert "matplotlib" in sys.modules and not worker.useful()
    assert FigureWorker()._proc is None


def test_an_unknown_figure_is_a_param_error_naming_the_known_ones():
    with pytest.raises(ParamError, match=r"figure must be a function of mjxleg.viz.figures \['ours_vs_reference'\]"):
        FigureWorker(start=False).draw("no_such_figure")


def test_a_panel_column_missing_from_the_data_is_a_param_error(tmp_path):
    with pytest.raises(ParamError, match=r"missing \['c_Nm'\]"):
        figures.ours_vs_reference(tmp_path / "f.png", **dict(ARGS, panels=[("p", [("c", "c_Nm")])]))
