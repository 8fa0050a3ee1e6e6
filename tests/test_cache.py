"""The persistent caches: turned on only by ``enable_caches``, bounded, shown and cleared by ``mjxleg cache``.

References: JAX's documented cache settings (``jax_compilation_cache_dir``, ``jax_compilation_cache_max_size``
in bytes) and the eviction contract of ``tracecache._evict`` (least recently used first, until the
folder holds at most the budget).  Exact.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import pytest

from mjxleg import cli
from mjxleg.rollout import tracecache


def _child(code: str, env: dict | None = None) -> dict:
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={**os.environ, **(env or {})})
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_enable_caches_sets_a_bounded_cache(tmp_path):
    out = _child(f"""
import json, jax, mjxleg
before = jax.config.jax_compilation_cache_dir
path = mjxleg.enable_caches({str(tmp_path / 'c')!r}, max_mb=8)
print(json.dumps(dict(before=before, path=str(path), dir=jax.config.jax_compilation_cache_dir,
                      max=jax.config.jax_compilation_cache_max_size, export=tracecache_dir)))
""".replace("tracecache_dir", "str(mjxleg.rollout.tracecache.directory())"))
    assert out["before"] is None
    assert out["path"] == out["dir"] == str(tmp_path / "c")
    assert out["max"] == 8 * 2**20
    assert out["export"] == str(tmp_path / "c" / tracecache.SUBDIR)
    assert (tmp_path / "c").is_dir()


def test_off_leaves_the_caches_off():
    out = _child("import json, jax, mjxleg; p = mjxleg.enable_caches('off'); "
                 "print(json.dumps([p, jax.config.jax_compilation_cache_dir]))")
    assert out == [None, None]


def test_bad_size_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="max_mb .* must be > 0 MB"):
        tracecache.enable_caches(tmp_path, max_mb=0)


def test_eviction_drops_the_least_recently_used_exports(tmp_path):
    sizes = {"a": 400, "b": 300, "c": 200, "d": 100}       # a is the oldest, d the newest
    for i, (name, size) in enumerate(sizes.items()):
        f = tmp_path / f"rollout-{name}{tracecache.SUFFIX}"
        f.write_bytes(b"x" * size)
        os.utime(f, (1000.0 + i, 1000.0 + i))
    (tmp_path / "other.txt").write_bytes(b"y" * 5000)       # not an export: never touched
    tracecache._evict(tmp_path, keep_bytes=350)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["other.txt", f"rollout-c{tracecache.SUFFIX}", f"rollout-d{tracecache.SUFFIX}"]


def test_cache_command_prints_and_clears(tmp_path, monkeypatch, capsys):
    root = tmp_path / "cache"
    (root / tracecache.SUBDIR).mkdir(parents=True)
    (root / "k1-cache").write_bytes(b"x" * 2**20)
    (root / tracecache.SUBDIR / f"rollout-1{tracecache.SUFFIX}").write_bytes(b"x" * 2**19)
    monkeypatch.setenv(tracecache.CACHE_DIR_ENV, str(root))
    assert cli.main(["cache"]) == 0
    assert f"{root}: 2 files, 1.5 MB" in capsys.readouterr().out
    assert cli.main(["cache", "--clear"]) == 0
    assert "cleared" in capsys.readouterr().out and not root.exists()
    assert cli.main(["cache"]) == 0
    assert f"{root}: 0 files, 0.0 MB" in capsys.readouterr().out


def test_unstamped_jax_entries_get_their_last_use(tmp_path):
    """A folder filled while eviction was off: each JAX entry gets the 8-byte last-use stamp JAX's eviction
    reads (its modification time, little-endian ns); an existing stamp is kept.  Exact."""
    old = tmp_path / "k1-cache"
    old.write_bytes(b"x")
    os.utime(old, ns=(1_000_000_000_123, 1_000_000_000_123))
    kept = tmp_path / "k2-cache"
    kept.write_bytes(b"y")
    (tmp_path / "k2-atime").write_bytes((7).to_bytes(8, "little"))
    tracecache._stamp_last_use(tmp_path)
    assert int.from_bytes((tmp_path / "k1-atime").read_bytes(), "little") == 1_000_000_000_123
    assert int.from_bytes((tmp_path / "k2-atime").read_bytes(), "little") == 7


def test_the_test_run_uses_its_own_cache_folder():
    """The tests' caches are the run's own folder (tests/conftest.py), never the user's ``~/.cache``: JAX's
    compilation cache, the trace cache and what a subprocess of a test inherits all point there."""
    from conftest import CACHE_DIR

    user = (Path.home() / ".cache").resolve()
    assert Path(jax.config.jax_compilation_cache_dir).resolve() == Path(CACHE_DIR).resolve()
    assert tracecache.directory().resolve() == Path(CACHE_DIR).resolve() / tracecache.SUBDIR
    assert os.environ[tracecache.CACHE_DIR_ENV] == CACHE_DIR
    assert not Path(CACHE_DIR).resolve().is_relative_to(user), CACHE_DIR
