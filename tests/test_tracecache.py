"""``mjxleg.rollout.tracecache``: the traced program persists across processes and gives jax.jit's answer.

References: the same function through plain ``jax.jit`` (outputs equal to float32 rounding,
rtol 1e-6), and a second Python process that must load the entry instead of tracing (its
``STATS``).  Keys: a different caller key, shape or dtype must give a different entry.
"""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjxleg.model.scenario import Scenario
from mjxleg.rollout import tracecache

RTOL = 1e-6


def _fn(p, x):
    return {"y": jnp.sin(x) * p["a"], "z": (jnp.cumsum(x), p["b"] + 1.0)}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setattr(tracecache, "directory", lambda: tmp_path)
    return tmp_path


def _args():
    return {"a": jnp.float32(2.0), "b": jnp.arange(3.0)}, jnp.linspace(0.0, 1.0, 5)


def test_cached_call_equals_jit_and_writes_one_entry_per_signature(cache):
    f = tracecache.CachedJit(_fn, key="k", name="t")
    p, x = _args()
    before = dict(tracecache.STATS)
    got, ref = f(p, x), jax.jit(_fn)(p, x)
    jax.tree_util.tree_map(lambda a, b: np.testing.assert_allclose(a, b, rtol=RTOL), got, ref)
    assert tracecache.STATS["traced"] == before["traced"] + 1
    f(p, x)
    f(p, x * 2.0)                          # same signature: the same program, nothing new on disk
    assert len(list(cache.glob("t-*" + tracecache.SUFFIX))) == 1
    f(p, jnp.linspace(0.0, 1.0, 7))       # a new shape: a new entry
    assert len(list(cache.glob("t-*" + tracecache.SUFFIX))) == 2
    tracecache.CachedJit(_fn, key="other", name="t")(p, x)   # a new caller key: a new entry
    assert len(list(cache.glob("t-*" + tracecache.SUFFIX))) == 3
    # lower().compile() takes the same pytree arguments, as jax.jit's does
    np.testing.assert_allclose(f.lower(p, x).compile()(p, x)["y"], ref["y"], rtol=RTOL)


def test_a_damaged_entry_is_traced_again(cache):
    p, x = _args()
    tracecache.CachedJit(_fn, key="k", name="t")(p, x)
    (entry,) = cache.glob("t-*" + tracecache.SUFFIX)
    entry.write_bytes(entry.read_bytes()[:100])      # truncated, as by a killed writer
    before = tracecache.STATS["traced"]
    got = tracecache.CachedJit(_fn, key="k", name="t")(p, x)
    assert tracecache.STATS["traced"] == before + 1
    np.testing.assert_allclose(got["y"], jax.jit(_fn)(p, x)["y"], rtol=RTOL)
    assert entry.stat().st_size > 100                # rewritten whole


CHILD = """
import json, sys
import jax.numpy as jnp
from mjxleg.rollout import tracecache
from pathlib import Path
tracecache.directory = lambda: Path(sys.argv[1])
f = tracecache.CachedJit(lambda x: {"y": jnp.tanh(x) * 3.0}, key="child", name="c")
y = f(jnp.linspace(-1.0, 1.0, 4))["y"]
print(json.dumps(dict(stats=tracecache.STATS, y=[float(v) for v in y])))
"""


def test_a_second_process_loads_instead_of_tracing(tmp_path):
    def child():
        p = subprocess.run([sys.executable, "-c", CHILD, str(tmp_path)], capture_output=True, text=True,
                           env=dict(os.environ), timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        return json.loads(p.stdout.strip().splitlines()[-1])

    first, second = child(), child()
    assert first["stats"] == {"traced": 1, "loaded": 0}
    assert second["stats"] == {"traced": 0, "loaded": 1}
    np.testing.assert_allclose(second["y"], np.tanh(np.linspace(-1.0, 1.0, 4)) * 3.0, rtol=RTOL)
    np.testing.assert_allclose(second["y"], first["y"], rtol=0)


def test_code_digest_covers_the_package_and_its_data(tmp_path, monkeypatch):
    """An edit to a module or to a data file, or a renamed file, changes the digest; a __pycache__ does not.

    Reference: the digest of an unchanged copy of a small package tree (must be equal to itself)."""
    root = tmp_path / "pkg"
    (root / "model" / "data").mkdir(parents=True)
    (root / "step.py").write_text("x = 1\n")
    (root / "model" / "data" / "table.csv").write_text("a,b\n1,2\n")
    monkeypatch.setattr(tracecache, "PACKAGE_DIR", root)

    def digest():
        tracecache.code_digest.cache_clear()
        return tracecache.code_digest()

    try:
        d0 = digest()
        assert len(d0) == 64 and digest() == d0
        (root / "__pycache__").mkdir()
        (root / "__pycache__" / "step.cpython-311.pyc").write_bytes(b"\0")
        assert digest() == d0
        (root / "model" / "data" / "table.csv").write_text("a,b\n1,3\n")
        d1 = digest()
        assert d1 != d0
        (root / "step.py").write_text("x = 2\n")
        d2 = digest()
        assert d2 not in (d0, d1)
        (root / "step.py").rename(root / "other.py")
        assert digest() not in (d0, d1, d2)
    finally:
        tracecache.code_digest.cache_clear()


def test_off_switch_falls_back_to_plain_jit(monkeypatch):
    monkeypatch.setattr(tracecache, "directory", lambda: None)
    p, x = _args()
    before = dict(tracecache.STATS)
    got = tracecache.CachedJit(_fn, key="k", name="t")(p, x)
    assert tracecache.STATS == before
    np.testing.assert_allclose(got["y"], jax.jit(_fn)(p, x)["y"], rtol=RTOL)


def test_the_rollout_key_names_the_scenario_and_the_model():
    from mjxleg import rollout

    a = rollout.compiled_rollout(Scenario(duration=0.004))
    b = rollout.compiled_rollout(Scenario(duration=0.006))
    assert isinstance(a, tracecache.CachedJit)
    assert "duration=0.004" in a._key and "<mujoco" in a._key and a._key != b._key
