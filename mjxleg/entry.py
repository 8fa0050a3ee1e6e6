"""What an entry point does to its process, and importing mjxleg never does.

The ``mjxleg`` command, ``python -m mjxleg.gradcheck``, the benchmark's worker processes and the first
cell of every notebook in ``notebooks/`` call :func:`setup_process` first: it turns on the persistent
caches (:func:`mjxleg.enable_caches`), picks Mesa's EGL for offscreen rendering on a Linux machine
without a display (an explicit ``MUJOCO_GL`` wins; MuJoCo reads it when it is first imported, so a
process that imported ``mujoco`` before gets a warning instead), and keeps the notice ``mujoco.mjx``
prints on stdout when its optional warp backend is absent out of the command's output, whenever
``mjxleg.rollout.engine.import_mjx`` first imports it (only where MJX is used).  Calling it again
changes nothing more.
"""

from __future__ import annotations

import os
import sys
import warnings


def headless() -> bool:
    """A Linux machine without a display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``)."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def setup_process() -> None:
    """Set up the process of an entry point (see the module docstring).

    Warns (``RuntimeWarning``) when the machine is headless, ``MUJOCO_GL`` is unset and ``mujoco`` is
    already imported: MuJoCo has then chosen its display-bound backend, and offscreen rendering
    (:mod:`mjxleg.viz.render`) fails in this process; call this before anything imports ``mujoco`` (in
    a notebook: restart the kernel and run the first cell first).
    """
    if headless() and not os.environ.get("MUJOCO_GL"):
        if "mujoco" in sys.modules:
            warnings.warn("mujoco was imported before mjxleg.entry.setup_process() on a machine without a display "
                          "and without MUJOCO_GL: offscreen rendering will fail in this process. Call "
                          "setup_process() before importing mujoco (in a notebook: restart the kernel and run the "
                          "first cell first), or set MUJOCO_GL=egl before starting Python.",
                          RuntimeWarning, stacklevel=2)
        else:
            os.environ["MUJOCO_GL"] = "egl"
    from mjxleg.rollout import engine
    from mjxleg.rollout.tracecache import enable_caches

    engine.keep_notice_off_stdout()
    enable_caches()
