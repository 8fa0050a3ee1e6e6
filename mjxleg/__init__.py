"""mjxleg: batched, differentiable pedestrian lower-limb impact simulation on MuJoCo MJX.

Quick use::

    import mjxleg
    r = mjxleg.simulate(mjxleg.Scenario(), butt_mass=2.0)
    df = mjxleg.sweep(mjxleg.Scenario(), {"butt_mass": [0.0, 1.0, 2.0]})
"""

import contextlib as _contextlib
import io as _io
import os as _os
import sys as _sys

import jax as _jax

# Offscreen rendering (mjxleg.render): on Linux without a display, MuJoCo's default GLFW backend
# cannot open a context; Mesa's EGL renders headless.  Set before MuJoCo's GL module is imported;
# an explicit MUJOCO_GL wins.
if _sys.platform.startswith("linux") and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ.setdefault("MUJOCO_GL", "egl")

# mujoco.mjx prints a notice on stdout when the optional warp backend is absent; keep stdout clean.
with _contextlib.redirect_stdout(_io.StringIO()):
    from mujoco import mjx as _mjx  # noqa: F401


def _enable_compilation_cache() -> None:
    """JAX persistent compilation cache (design.md: compile once per study).

    ``MJXLEG_CACHE_DIR`` sets the folder (default ``~/.cache/mjxleg/jax``); ``MJXLEG_CACHE_DIR=off``
    disables it.
    """
    path = _os.environ.get("MJXLEG_CACHE_DIR", _os.path.join(_os.path.expanduser("~"), ".cache", "mjxleg", "jax"))
    if path.lower() == "off":
        return
    try:
        _os.makedirs(path, exist_ok=True)
        _jax.config.update("jax_compilation_cache_dir", path)
        _jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
        _jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except (OSError, AttributeError):  # read-only home, or an older jax
        pass


def _atomic_cache_writes() -> None:
    """Make the persistent cache's writes atomic: write a temporary file, then rename it.

    jax 0.10's ``LRUCache.put`` writes an entry in place (``path.write_bytes``).  A reader in another
    process (dask workers, a second run) can then load a half-written executable, and a writer
    killed mid-write (``tests/test_resume_kill.py`` SIGKILLs a sweep) leaves a truncated one.  With a
    rename a reader sees no entry or a whole one.  Falls back to jax's own ``put`` for caches with
    eviction or non-local paths, and when the internals differ.  (A CI segfault in
    ``compilation_cache.get_executable_and_time`` first blamed on this was the kernel's map limit:
    ``tests/conftest.py``.)
    """
    try:
        from jax._src import lru_cache as _lru
    except ImportError:  # pragma: no cover - other jax versions
        return
    original = getattr(_lru.LRUCache, "put", None)
    suffix = getattr(_lru, "_CACHE_SUFFIX", None)
    if original is None or suffix is None or getattr(original, "_mjxleg_atomic", False):
        return

    def put(self, key: str, value: bytes) -> None:
        if not key or getattr(self, "eviction_enabled", True):
            return original(self, key, value)
        try:
            final = _os.fspath(self.path / f"{key}{suffix}")
        except TypeError:  # a non-local (epath) cache
            return original(self, key, value)
        if _os.path.exists(final):
            return None
        tmp = f"{final}.{_os.getpid()}.tmp"
        with open(tmp, "wb") as fh:
            fh.write(value)
        _os.replace(tmp, final)
        return None

    put._mjxleg_atomic = True
    _lru.LRUCache.put = put


_enable_compilation_cache()
_atomic_cache_writes()

from . import constants  # noqa: E402
from .api import SimResult, simulate, sweep  # noqa: E402
from .calibrate import CalibrationResult, calibrate  # noqa: E402
from .errors import ParamError  # noqa: E402
from .params import Params, default_params, make_params  # noqa: E402
from .results import load  # noqa: E402
from .scenario import Scenario  # noqa: E402

__all__ = ["CalibrationResult", "Params", "ParamError", "Scenario", "SimResult", "constants", "default_params", "load",
           "calibrate", "make_params", "simulate", "sweep"]
__version__ = "0.1.0"
