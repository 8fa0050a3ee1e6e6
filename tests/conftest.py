"""Shared fixtures.  Compiled rollouts are cached per Scenario within a test module; the persistent
compilation cache makes a later module's first call a cheap load, not a compile.  Keep the number of
distinct scenarios small."""

import contextlib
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


class ProgramCount:
    """What a block of code made this process obtain: ``programs``, rollout programs traced or loaded from
    mjxleg's trace cache (``tracecache.STATS``), and ``executables``, XLA executables compiled or loaded
    from JAX's persistent cache (the public ``jax.monitoring`` event every cache-using compile request
    records).  A recompile guard on these sees a program that came from a cache, which a count of Python
    traces (``rollout.TRACE_COUNT``) does not."""

    def __init__(self):
        self.programs = 0
        self.executables = 0


@contextlib.contextmanager
def count_programs():
    import jax

    from mjxleg.rollout import tracecache

    count = ProgramCount()
    before = tracecache.STATS["traced"] + tracecache.STATS["loaded"]

    def on_event(name, **kw):
        if name == "/jax/compilation_cache/compile_requests_use_cache":
            count.executables += 1

    jax.monitoring.register_event_listener(on_event)
    try:
        yield count
    finally:
        jax.monitoring.unregister_event_listener(on_event)
        count.programs = tracecache.STATS["traced"] + tracecache.STATS["loaded"] - before


@pytest.fixture
def programs():
    """``with programs() as n: ...`` then ``n.programs``, ``n.executables`` (see ``ProgramCount``)."""
    return count_programs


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
