"""Persistent cache of traced programs, beside JAX's persistent compilation cache.

JAX's compilation cache (``MJXLEG_CACHE_DIR``, set up in ``mjxleg/__init__.py``) skips XLA's
compile in a second process, but not the Python trace and the lowering that come before it.  For
the rollout, unrolled over the kinematic tree, those take ~5 s of a ~11 s warm ``mjxleg run
quickstart`` (issue 7: warm start <= 10 s).  :class:`CachedJit` stores the lowered program
(``jax.export``, StableHLO) on disk the first time a shape is traced, and a later process loads
it instead of tracing; its compile then hits JAX's cache as before.

The key of an entry is a SHA-256 over everything the trace can depend on: every file of the
``mjxleg`` package and of ``assets/`` (so any edit to the code or the data invalidates it), the
versions of jax, jaxlib, mujoco and mujoco-mjx, the backend platform, ``TRACE_FLAGS``, the
caller's key (the Scenario, the model XML) and the shapes, dtypes and tree of the arguments.
An entry that cannot be read is re-traced and rewritten.  ``MJXLEG_CACHE_DIR=off`` turns this
cache off with the compilation cache.
"""

from __future__ import annotations

import functools
import hashlib
import os
from importlib import metadata
from pathlib import Path

import jax

SUBDIR = "mjxleg-exports"   # inside JAX's compilation-cache folder
SUFFIX = ".jaxexport"
VERSIONED = ("jax", "jaxlib", "mujoco", "mujoco-mjx")
PACKAGE_DIR = Path(__file__).resolve().parent
ASSET_DIR = PACKAGE_DIR.parent / "assets"
TRACE_FLAGS = ("jax_enable_x64", "jax_default_matmul_precision", "jax_numpy_dtype_promotion")  # in the key
STATS = {"traced": 0, "loaded": 0}   # this process: entries traced and exported, entries loaded from disk


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 over the package's and the assets' files (path and bytes) and the versions that trace."""
    h = hashlib.sha256()
    for root in (PACKAGE_DIR, ASSET_DIR):
        if not root.is_dir():
            continue
        for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    for name in VERSIONED:
        try:
            h.update(f"{name}={metadata.version(name)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{name}=none".encode())
    return h.hexdigest()


def directory() -> Path | None:
    """The cache folder, or ``None`` when JAX's persistent compilation cache is off."""
    base = jax.config.jax_compilation_cache_dir
    if not base:
        return None
    return Path(base) / SUBDIR


def _signature(leaves) -> str:
    return ";".join(f"{tuple(jax.numpy.shape(x))}:{jax.numpy.result_type(x)}" for x in leaves)


class CachedJit:
    """``jax.jit(fn)`` whose traced program persists across processes (one entry per argument signature).

    Args:
      fn: the function; its arguments are pytrees of arrays, its outputs nested tuples, lists
        and dicts (string keys) of arrays.
      key: what else the trace depends on, as a string (for the rollout: the Scenario and the model XML).
      name: the entry's file-name prefix.

    ``obj(*args)`` runs it; ``obj.lower(*args)`` gives a ``jax.stages.Lowered`` for ahead-of-time
    compilation, as ``jax.jit`` does.
    """

    def __init__(self, fn, key: str, name: str):
        self._fn, self._key, self._name = fn, key, name
        self._jitted: dict = {}

    def _entry(self, treedef, sig: str) -> Path | None:
        d = directory()
        if d is None:
            return None
        h = hashlib.sha256()
        for part in (code_digest(), self._key, str(treedef), sig, jax.default_backend(),
                     *(str(getattr(jax.config, f)) for f in TRACE_FLAGS)):
            h.update(part.encode())
            h.update(b"\0")
        return d / f"{self._name}-{h.hexdigest()}{SUFFIX}"

    def _get(self, args):
        leaves, treedef = jax.tree_util.tree_flatten(args)
        sig = _signature(leaves)
        f = self._jitted.get((treedef, sig))
        if f is not None:
            return f
        path = self._entry(treedef, sig)
        if path is None:
            f = jax.jit(self._fn)
        else:
            call = self._load_or_export(path, treedef, leaves).call
            f = jax.jit(lambda *a: call(*jax.tree_util.tree_leaves(a)))
        self._jitted[(treedef, sig)] = f
        return f

    def _load_or_export(self, path: Path, treedef, leaves):
        from jax import export

        try:
            exp = export.deserialize(bytearray(path.read_bytes()))
            STATS["loaded"] += 1
            return exp
        except Exception:  # noqa: BLE001 - a missing, truncated or foreign entry: trace it again
            pass
        flat = jax.jit(lambda *xs: self._fn(*jax.tree_util.tree_unflatten(treedef, xs)))
        exp = export.export(flat)(*[jax.ShapeDtypeStruct(jax.numpy.shape(x), jax.numpy.result_type(x))
                                    for x in leaves])
        STATS["traced"] += 1
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_bytes(exp.serialize())
            os.replace(tmp, path)
        except OSError:  # a read-only cache: run from the fresh trace
            pass
        return exp

    def __call__(self, *args):
        return self._get(args)(*args)

    def lower(self, *args):
        return self._get(args).lower(*args)
