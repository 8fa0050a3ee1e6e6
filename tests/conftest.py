"""Shared fixtures.  Compiled rollouts are cached per Scenario within a test module; the persistent
compilation cache makes a later module's first call a cheap load, not a compile.  Keep the number of
distinct scenarios small."""

import collections
import contextlib
import gc
import importlib
import os
import shutil
import tempfile

import pytest

# The test run's own cache folder, never the user's ~/.cache: ``$MJXLEG_TEST_CACHE_DIR`` when it is set
# (.ci/run sets one fresh folder for both tiers and the pytest-xdist workers inherit it), else a new
# temporary folder, removed when the run ends.  ``MJXLEG_CACHE_DIR`` points there, so the subprocesses of
# the tests (the CLI, the kill/resume children, the notebooks) use it too.
TEST_CACHE_ENV = "MJXLEG_TEST_CACHE_DIR"
_OWN_CACHE = not os.environ.get(TEST_CACHE_ENV)
if _OWN_CACHE:
    os.environ[TEST_CACHE_ENV] = tempfile.mkdtemp(prefix="mjxleg-test-cache-")
CACHE_DIR = os.environ[TEST_CACHE_ENV]
os.environ["MJXLEG_CACHE_DIR"] = CACHE_DIR

import mjxleg  # noqa: E402
from mjxleg.entry import setup_process  # noqa: E402

# The test run is an entry point, as the mjxleg command is: the headless GL backend, the persistent caches
# (importing mjxleg does neither).
setup_process()


MAX_WORKERS = 4   # pytest-xdist's -n auto (pyproject.toml): each worker holds ~2 GB of compiled programs


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker per core, at most ``MAX_WORKERS``."""
    return max(1, min(os.cpu_count() or 1, MAX_WORKERS))


# The slow tier is a few long, compile-bound modules.  pytest-xdist starts the modules with the most tests
# first, which starts these few-test ones last and leaves one worker alone with one of them at the end; the
# slow tier starts them first instead, longest first (their worker times: docs/validation.md#the-two-tiers).
SLOW_TIER_LONGEST_FIRST = ("test_seed004_fit.py", "test_gradient.py", "test_engine_stages.py", "test_full_body.py")


def _slow_tier(config) -> bool:
    return config.getoption("markexpr", "") == "slow"


def pytest_configure(config):
    if _slow_tier(config) and hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False     # keep the order below (pytest-xdist --no-loadscope-reorder)


def pytest_collection_modifyitems(config, items):
    if _slow_tier(config):
        rank = {name: i for i, name in enumerate(SLOW_TIER_LONGEST_FIRST)}
        items.sort(key=lambda item: rank.get(item.path.name, len(rank)))   # stable: each module keeps its order


def pytest_sessionfinish(session, exitstatus):
    """Remove the temporary cache folder this run made, not one given in ``$MJXLEG_TEST_CACHE_DIR`` (a
    pytest-xdist worker inherits the controller's folder in that variable, so only the controller removes it)."""
    if _OWN_CACHE:
        shutil.rmtree(CACHE_DIR, ignore_errors=True)

# The short scenario the MJX-vs-C, sweep and recompile tests share: 20 ms, every step recorded.
SHORT = mjxleg.Scenario(anthropometry="us50m", setup="isolated", frontend="shape1", duration=0.020,
                        record=("qpos", "part_force", "lig_force"), record_every=1)


def random_state(mj, rng, joint_sd: float):
    """A perturbed state of the MjModel ``mj`` drawn from the numpy Generator ``rng``: every joint moved
    (free joints by 0.05 m and a quaternion off identity, ball joints off identity, hinges and slides by
    ``joint_sd`` rad or m), random velocities (1 rad/s or m/s), applied generalised forces (20 N m or N)
    and body wrenches (50 N, N m; none on the world).  Returns float64 (qpos, qvel, qfrc, xfrc); ``rng``
    is left after these draws, for a caller's further ones."""
    import mujoco
    import numpy as np

    qpos = np.array(mj.qpos0, float)
    for j in range(mj.njnt):
        a, t = mj.jnt_qposadr[j], mj.jnt_type[j]
        if t == mujoco.mjtJoint.mjJNT_FREE:
            qpos[a:a + 3] += rng.normal(0.0, 0.05, 3)                  # m
            q = np.array([1.0, *rng.normal(0.0, 0.1, 3)])
            qpos[a + 3:a + 7] = q / np.linalg.norm(q)
        elif t == mujoco.mjtJoint.mjJNT_BALL:
            q = np.array([1.0, *rng.normal(0.0, 0.1, 3)])
            qpos[a:a + 4] = q / np.linalg.norm(q)
        else:
            qpos[a] += rng.normal(0.0, joint_sd)                      # rad or m
    qvel = rng.normal(0.0, 1.0, mj.nv)                                 # rad/s or m/s
    qfrc = rng.normal(0.0, 20.0, mj.nv)                                # N m or N
    xfrc = rng.normal(0.0, 50.0, (mj.nbody, 6))                        # N, N m
    xfrc[0] = 0.0
    return qpos, qvel, qfrc, xfrc


class ProgramCount:
    """What a block of code made this process obtain: ``programs``, rollout programs traced or loaded from
    mjxleg's trace cache (``tracecache.STATS``), and ``executables``, XLA executables compiled or loaded
    from JAX's persistent cache (the public ``jax.monitoring`` event every cache-using compile request
    records), and ``traces``, the jaxprs traced, by function name (the public ``jax.monitoring`` duration
    event of every ``jit`` trace).  A recompile guard on ``programs`` and ``executables`` sees a program
    that came from a cache, which a count of traces does not."""

    def __init__(self):
        self.programs = 0
        self.executables = 0
        self.traces: collections.Counter = collections.Counter()


@contextlib.contextmanager
def count_programs():
    import jax

    from mjxleg.rollout import tracecache

    count = ProgramCount()
    before = tracecache.STATS["traced"] + tracecache.STATS["loaded"]

    def on_event(name, **kw):
        if name == "/jax/compilation_cache/compile_requests_use_cache":
            count.executables += 1

    def on_duration(name, secs, **kw):
        if name == "/jax/core/compile/jaxpr_trace_duration":
            count.traces[kw.get("fun_name", "?")] += 1

    jax.monitoring.register_event_listener(on_event)
    jax.monitoring.register_event_duration_secs_listener(on_duration)
    try:
        yield count
    finally:
        jax.monitoring.unregister_event_listener(on_event)
        jax.monitoring.unregister_event_duration_listener(on_duration)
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
