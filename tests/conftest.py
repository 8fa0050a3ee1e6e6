"""Shared fixtures.  Compiled rollouts are cached per Scenario for the whole session, so the
suite compiles each scenario once; keep the number of distinct scenarios small."""

import os

os.environ.setdefault("MJXLEG_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "mjxleg", "jax"))

import pytest  # noqa: E402

import mjxleg  # noqa: E402

# The short scenario the MJX-vs-C, sweep and recompile tests share: 20 ms, every step recorded.
SHORT = mjxleg.Scenario(anthropometry="us50m", setup="isolated", frontend="shape1", duration=0.020,
                        record=("qpos", "part_force", "lig_force"), record_every=1)


@pytest.fixture(scope="session")
def short_scenario():
    return SHORT
