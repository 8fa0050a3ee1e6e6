"""Shared fixtures.  Compiled rollouts are cached per Scenario within a test module; the persistent
compilation cache makes a later module's first call a cheap load, not a compile.  Keep the number of
distinct scenarios small."""

import gc
import importlib

import pytest

import mjxleg
from mjxleg.entry import setup_process

# The test run is an entry point, as the mjxleg command is: the headless GL backend, the persistent caches
# (importing mjxleg does neither).
setup_process()

# The short scenario the MJX-vs-C, sweep and recompile tests share: 20 ms, every step recorded.
SHORT = mjxleg.Scenario(anthropometry="us50m", setup="isolated", frontend="shape1", duration=0.020,
                        record=("qpos", "part_force", "lig_force"), record_every=1)


@pytest.fixture(scope="session")
def short_scenario():
    return SHORT


@pytest.fixture(autouse=True, scope="module")
def _free_compiled_executables():
    """Drop every compiled executable after each test module (jax's caches, mjxleg's AOT calibration steps).

    Each loaded XLA:CPU executable keeps memory mappings; the whole suite in one process reached the
    kernel's vm.max_map_count (65530 here) near its end, and XLA then crashed with a segmentation fault
    while loading one more executable from the persistent cache (seen in CI at test_sweep, 99 %).
    """
    yield
    importlib.import_module("mjxleg.calibration").clear_cache()
    import jax

    jax.clear_caches()
    gc.collect()
