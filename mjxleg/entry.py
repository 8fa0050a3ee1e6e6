"""What an entry point does to its process, and importing mjxleg never does.

The ``mjxleg`` command, ``python -m mjxleg.gradcheck`` and the benchmark's worker processes call
:func:`setup_process` first: it turns on the persistent caches (:func:`mjxleg.enable_caches`), picks
Mesa's EGL for offscreen rendering on a Linux machine without a display (an explicit ``MUJOCO_GL``
wins; MuJoCo reads it when it is first imported), and keeps the notice ``mujoco.mjx`` prints on stdout
when its optional warp backend is absent out of the command's output, whenever
``mjxleg.rollout.engine.import_mjx`` first imports it (only where MJX is used).
"""

from __future__ import annotations

import os
import sys


def headless() -> bool:
    """A Linux machine without a display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``)."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def setup_process() -> None:
    """Set up the process of an entry point (see the module docstring)."""
    if headless() and "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    from mjxleg.rollout import engine
    from mjxleg.rollout.tracecache import enable_caches

    engine.keep_notice_off_stdout()
    enable_caches()
