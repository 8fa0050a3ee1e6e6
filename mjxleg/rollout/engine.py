"""``mujoco.mjx``, imported only where it is used.

The default engine (``Scenario(engine="tree")``, ``mjxleg.physics.dynamics``) never needs MJX; the MJX
engine, the legform and the MuJoCo C references do, and import it through :func:`import_mjx` when they first
run.  Its import took 0.8 s of a warm ``mjxleg run quickstart`` (2-core AMD EPYC, mujoco-mjx 3.17.0).

``mujoco.mjx`` prints a notice on stdout when its optional warp backend is absent.  An entry point
(``mjxleg.entry.setup_process``) calls :func:`keep_notice_off_stdout`, after which :func:`import_mjx` keeps that
notice out of the command's output; elsewhere the import is left as it is.
"""

from __future__ import annotations

import contextlib
import io
import sys

_QUIET = False


def keep_notice_off_stdout() -> None:
    """From now on, :func:`import_mjx` swallows what importing ``mujoco.mjx`` prints on stdout (entry points only)."""
    global _QUIET
    _QUIET = True


def import_mjx():
    """``mujoco.mjx``, imported on first use (see the module docstring)."""
    if _QUIET and "mujoco.mjx" not in sys.modules:
        with contextlib.redirect_stdout(io.StringIO()):
            from mujoco import mjx
    else:
        from mujoco import mjx
    return mjx
