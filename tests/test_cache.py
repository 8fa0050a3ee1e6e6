"""The persistent compilation cache writes entries atomically (mjxleg._atomic_cache_writes).

Reference: the contract of jax's LRUCache (get returns the bytes put; an existing key is kept) and of an
atomic write (no temporary file is left, a reader never sees a partial entry). Exact.
"""

import os

from jax._src import lru_cache

import mjxleg  # noqa: F401  (installs the atomic put)


def test_put_is_atomic_and_keeps_the_lru_contract(tmp_path):
    assert getattr(lru_cache.LRUCache.put, "_mjxleg_atomic", False)
    c = lru_cache.LRUCache(str(tmp_path), max_size=-1)
    c.put("k1", b"abc" * 1000)
    assert c.get("k1") == b"abc" * 1000
    c.put("k1", b"other")                      # an existing entry is kept, as jax does
    assert c.get("k1") == b"abc" * 1000
    assert sorted(os.listdir(tmp_path)) == ["k1-cache"]   # no temporary file left behind
    assert c.get("absent") is None
