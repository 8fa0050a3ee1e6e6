"""Draw a figure in a child process, so that matplotlib's import runs beside the simulation.

A warm ``mjxleg run quickstart`` spent about 1 s of its 5 s in matplotlib (0.5 s importing it,
0.5 s drawing), after the simulation, while the machine's other core idled.  A thread cannot take
that second: the import holds Python's global lock, which the simulation's own Python (tracing,
lowering) needs as well.  A child process can.  :class:`FigureWorker` starts ``python -m
mjxleg.viz.worker`` at once; the child imports matplotlib and :mod:`mjxleg.viz.figures` while the
parent simulates, then waits for its job.  The parent sends it one figure (a function of
:mod:`mjxleg.viz.figures` and its arguments, pickled), writes its tables while the child draws, and
waits for the child before it returns, so a finished run has written its PNG.

Nothing is lost when the child cannot help.  If it cannot start, exits with an error or outlasts
``TIMEOUT_S``, the parent draws the same figure itself and logs a warning that says why.  The PNG is
the same either way (a test checks it byte for byte): the child runs the same matplotlib with the
same ``matplotlibrc``, and a worker starts only while this process has not imported matplotlib
(:func:`useful`), so no setting changed here can be missing there.
"""

from __future__ import annotations

import logging
import os
import pickle
import subprocess
import sys
from pathlib import Path

from mjxleg.errors import ParamError
from mjxleg.viz import figures

log = logging.getLogger(__name__)
TIMEOUT_S = 120.0   # the longest wait for the child's figure; then the parent draws it itself
PACKAGE_ROOT = Path(__file__).resolve().parents[2]   # the folder holding this mjxleg package


def useful() -> bool:
    """Whether a worker can save this process time: it has not imported matplotlib yet.

    A process that has (a notebook, a test run) gains nothing, and its settings may differ from
    the child's."""
    return "matplotlib" not in sys.modules


def _figure(name: str):
    fn = getattr(figures, name, None) if not name.startswith("_") else None
    if not callable(fn):
        known = sorted(n for n in dir(figures) if not n.startswith("_") and callable(getattr(figures, n))
                       and getattr(getattr(figures, n), "__module__", None) == figures.__name__)
        raise ParamError(f"figure must be a function of mjxleg.viz.figures {known}, got {name!r}")
    return fn


class FigureWorker:
    """A child process that imports matplotlib now and draws one figure later (see the module docstring).

    Use it as a context manager around the work that comes before the figure::

        with FigureWorker() as worker:
            df = runner.sweep(...)                    # the child imports matplotlib meanwhile
            worker.draw("ours_vs_reference", path=..., ...)
            ...                                       # tables, written while the child draws
        # here the PNG is written

    Args:
        start: start the child; ``None`` (the default) starts it when :func:`useful`.  Without a
            child, :meth:`draw` draws at once in this process.
        command: the child's command line; the default is ``python -m mjxleg.viz.worker`` with this
            interpreter and this package first on ``PYTHONPATH``.
    """

    def __init__(self, *, start: bool | None = None, command: list[str] | None = None):
        self._proc: subprocess.Popen | None = None
        self._job: tuple[str, dict] | None = None
        if not (useful() if start is None else start):
            return
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            p for p in (str(PACKAGE_ROOT), os.environ.get("PYTHONPATH", "")) if p))
        try:
            self._proc = subprocess.Popen(command or [sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
        except OSError as e:
            log.warning("mjxleg: cannot start the figure worker (%s); figures are drawn in this process", e)

    def __enter__(self) -> FigureWorker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def draw(self, name: str, **kwargs) -> None:
        """Draw ``mjxleg.viz.figures.<name>(**kwargs)``: in the child when it runs (finished by
        :meth:`close`), otherwise here and now.  A worker draws one figure; a second is drawn here."""
        fn = _figure(name)
        if self._proc is None or self._job is not None:
            fn(**kwargs)
            return
        self._job = (name, kwargs)
        try:
            pickle.dump(self._job, self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._proc.stdin.flush()
        except (OSError, pickle.PicklingError, TypeError, AttributeError) as e:  # a dead child; an argument that
            self._abandon(f"cannot send it the figure: {e}")                    # does not pickle

    def close(self) -> None:
        """Wait for the child's figure, and draw it here when the child failed; stop an idle child at once."""
        proc = self._proc
        if proc is None:
            return
        if self._job is None:   # nothing to draw: do not wait for its imports
            self._stop()
            return
        try:
            _, err = proc.communicate(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._abandon(f"no figure after {TIMEOUT_S:g} s")
            return
        self._proc = None
        if proc.returncode != 0:
            self._abandon(f"exit code {proc.returncode}: {err.decode(errors='replace').strip()[-2000:]}")

    def _stop(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.kill()
            proc.communicate()

    def _abandon(self, why: str) -> None:
        """Stop the child and draw its figure here."""
        self._stop()
        name, kwargs = self._job
        log.warning("mjxleg: the figure worker failed (%s); drawing %s here", why, name)
        _figure(name)(**kwargs)


def _child() -> int:
    """The child: import matplotlib and find the default font, then draw the figure sent on stdin."""
    import matplotlib.backends.backend_agg  # noqa: F401  - the import the parent is spared
    import matplotlib.figure  # noqa: F401
    from matplotlib import font_manager

    font_manager.get_font(font_manager.findfont(font_manager.FontProperties()))
    try:
        name, kwargs = pickle.load(sys.stdin.buffer)
    except EOFError:   # the parent had no figure for it
        return 0
    _figure(name)(**kwargs)
    return 0


if __name__ == "__main__":
    code = _child()
    # the PNG is written and closed: leave without the interpreter's teardown of matplotlib (0.1-0.2 s here),
    # which the parent would wait for
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
