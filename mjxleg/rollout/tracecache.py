"""Persistent cache of traced programs, beside JAX's persistent compilation cache.

JAX's persistent compilation cache (turned on by :func:`enable_caches`, which the ``mjxleg``
command calls and scripts may call; importing mjxleg turns nothing on) skips XLA's compile in a second
process, but not the Python trace and the lowering that come before it.  For
the rollout, unrolled over the kinematic tree, those take ~5 s of a ~11 s warm ``mjxleg run
quickstart`` (warm start <= 10 s is the target).  :class:`CachedJit` stores the lowered program
(``jax.export``, StableHLO) on disk the first time a shape is traced, and a later process loads
it instead of tracing; its compile then hits JAX's cache as before.

The key of an entry is a SHA-256 over everything the trace can depend on: every file of the
``mjxleg`` package and of ``mjxleg/model/data/`` (so any edit to the code or the data invalidates it), the
versions of jax, jaxlib, mujoco and mujoco-mjx, the backend platform, ``TRACE_FLAGS``, the
caller's key (the Scenario, the model XML) and the shapes, dtypes and tree of the arguments.
An entry that cannot be read is re-traced and rewritten.  ``MJXLEG_CACHE_DIR=off`` turns this
cache off with the compilation cache.

Both caches are bounded.  JAX evicts its least recently used entries past
``jax_compilation_cache_max_size`` (set by :func:`enable_caches`); this module evicts its exports the
same way, by last use, past a quarter of that size.  ``mjxleg cache`` prints where they are and their
size, ``mjxleg cache --clear`` empties them.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shutil
from importlib import metadata
from pathlib import Path

import jax

SUBDIR = "mjxleg-exports"   # inside JAX's compilation-cache folder
SUFFIX = ".jaxexport"
VERSIONED = ("jax", "jaxlib", "mujoco", "mujoco-mjx")
PACKAGE_DIR = Path(__file__).resolve().parent.parent   # the mjxleg package, its data included
TRACE_FLAGS = ("jax_enable_x64", "jax_default_matmul_precision", "jax_numpy_dtype_promotion")  # in the key
CACHE_DIR_ENV = "MJXLEG_CACHE_DIR"   # the cache folder; "off" disables both caches
CACHE_SIZE_ENV = "MJXLEG_CACHE_MAX_MB"
DEFAULT_MAX_MB = 2048                # JAX's cache; the exports get a quarter of it
MIN_COMPILE_TIME_S = 1.0             # compiles shorter than this are not written to disk
STATS = {"traced": 0, "loaded": 0}   # this process: entries traced and exported, entries loaded from disk
# XLA:CPU options of every compiled mjxleg program (:func:`jit`): the older fusion emitters compile our unrolled
# rollouts faster and run them faster than jaxlib 0.10.2's default MLIR emitters (docs/performance.md).
CPU_COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}


def compiler_options() -> dict | None:
    """The compile options of mjxleg's programs on the default backend: ``CPU_COMPILER_OPTIONS`` on a CPU,
    none elsewhere."""
    return dict(CPU_COMPILER_OPTIONS) if jax.default_backend() == "cpu" else None


def jit(fn, **kwargs):
    """``jax.jit(fn, **kwargs)`` with :func:`compiler_options`."""
    return jax.jit(fn, compiler_options=compiler_options(), **kwargs)


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 over the package's files, its data included (path and bytes), and the versions that trace."""
    h = hashlib.sha256()
    for path in sorted(p for p in PACKAGE_DIR.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(str(path.relative_to(PACKAGE_DIR)).encode())
        h.update(path.read_bytes())
    for name in VERSIONED:
        try:
            h.update(f"{name}={metadata.version(name)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{name}=none".encode())
    return h.hexdigest()


def default_directory() -> Path:
    """``$MJXLEG_CACHE_DIR``, or ``~/.cache/mjxleg/jax``."""
    return Path(os.environ.get(CACHE_DIR_ENV) or Path.home() / ".cache" / "mjxleg" / "jax")


def enable_caches(path: str | os.PathLike | None = None, max_mb: float | None = None) -> Path | None:
    """Turn on JAX's persistent compilation cache and the trace cache in ``path``.

    Call it before the first computation of the process (JAX reads the setting when it first
    compiles).  The ``mjxleg`` command calls it; importing mjxleg does not.

    Args:
      path: the folder; default :func:`default_directory`.  ``"off"`` (or ``MJXLEG_CACHE_DIR=off``)
        leaves both caches off.
      max_mb: the size above which JAX evicts its least recently used entries (MB); the trace cache
        keeps a quarter of it.  Default ``$MJXLEG_CACHE_MAX_MB`` or ``DEFAULT_MAX_MB``.

    Returns:
      The folder, or None when the caches stay off (``off``, or a folder that cannot be created).
    """
    path = default_directory() if path is None else Path(path)
    if str(path).lower() == "off":
        return None
    max_mb = float(os.environ.get(CACHE_SIZE_ENV, DEFAULT_MAX_MB)) if max_mb is None else float(max_mb)
    if not max_mb > 0:
        raise ValueError(f"max_mb (or {CACHE_SIZE_ENV}) must be > 0 MB, got {max_mb!r}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only home: run without the caches
        return None
    _stamp_last_use(path)
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_TIME_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    # a bounded cache: JAX's LRU eviction, which also serialises readers and writers with a file lock,
    # so no process loads a half-written entry
    jax.config.update("jax_compilation_cache_max_size", int(max_mb * 2**20))
    return path


JAX_ENTRY_SUFFIX, JAX_USE_SUFFIX = "-cache", "-atime"   # JAX's LRU cache: an entry and its last-use stamp


def _stamp_last_use(path: Path) -> None:
    """Give every JAX entry without a last-use stamp one (its modification time).

    JAX writes the stamps only while eviction is on; a folder filled without it (an older mjxleg, or
    ``jax_compilation_cache_max_size`` unset) holds entries without them, and JAX's eviction then fails
    on each write ("Error writing persistent compilation cache entry").  The stamp is the 8-byte
    little-endian nanosecond time JAX itself writes."""
    for entry in path.glob(f"*{JAX_ENTRY_SUFFIX}"):
        stamp = entry.with_name(entry.name[: -len(JAX_ENTRY_SUFFIX)] + JAX_USE_SUFFIX)
        if not stamp.exists():
            with contextlib.suppress(OSError):  # removed meanwhile, or a read-only cache
                stamp.write_bytes(entry.stat().st_mtime_ns.to_bytes(8, "little"))


def _files(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.is_file()] if root.is_dir() else []


def cache_info(path: str | os.PathLike | None = None) -> dict:
    """The cache folder, its number of files and its size in bytes (both caches together)."""
    root = default_directory() if path is None else Path(path)
    files = _files(root)
    return {"path": root, "files": len(files), "bytes": sum(f.stat().st_size for f in files)}


def clear_caches(path: str | os.PathLike | None = None) -> int:
    """Delete everything in the cache folder; returns the bytes freed."""
    info = cache_info(path)
    if info["path"].is_dir():
        shutil.rmtree(info["path"])
    return info["bytes"]


def _evict(d: Path, keep_bytes: int) -> None:
    """Delete the least recently used exports until the folder holds at most ``keep_bytes``."""
    entries = sorted((p.stat().st_mtime, p.stat().st_size, p) for p in d.glob(f"*{SUFFIX}"))
    total = sum(s for _, s, _ in entries)
    for _, size, p in entries:
        if total <= keep_bytes:
            break
        try:
            p.unlink()
            total -= size
        except OSError:  # removed by another process
            pass


def _export_budget() -> int:
    return int(jax.config.jax_compilation_cache_max_size) // 4 if jax.config.jax_compilation_cache_max_size > 0 \
        else -1


def directory() -> Path | None:
    """The cache folder, or ``None`` when JAX's persistent compilation cache is off."""
    base = jax.config.jax_compilation_cache_dir
    if not base:
        return None
    return Path(base) / SUBDIR


def signature(leaves) -> tuple:
    """The shapes and dtype names of the array leaves: what a compiled program is specialised on."""
    return tuple((tuple(jax.numpy.shape(x)), jax.numpy.result_type(x).name) for x in leaves)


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
        sig = ";".join(f"{s}:{d}" for s, d in signature(leaves))
        f = self._jitted.get((treedef, sig))
        if f is not None:
            return f
        path = self._entry(treedef, sig)
        if path is None:
            f = jit(self._fn)
        else:
            call = self._load_or_export(path, treedef, leaves).call
            f = jit(lambda *a: call(*jax.tree_util.tree_leaves(a)))
        self._jitted[(treedef, sig)] = f
        return f

    def _load_or_export(self, path: Path, treedef, leaves):
        from jax import export

        try:
            exp = export.deserialize(bytearray(path.read_bytes()))
            STATS["loaded"] += 1
            with contextlib.suppress(OSError):  # a read-only cache
                os.utime(path)  # its last use, for the eviction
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
            if _export_budget() > 0:
                _evict(path.parent, _export_budget())
        except OSError:  # a read-only cache: run from the fresh trace
            pass
        return exp

    def __call__(self, *args):
        return self._get(args)(*args)

    def lower(self, *args):
        return self._get(args).lower(*args)
