"""Importing mjxleg changes nothing in the process (house rule): checked in a fresh interpreter.

Reference: the interpreter's state before the import.  Exact: the environment, every JAX setting, the
standard streams, matplotlib's backend and the private JAX cache class must be identical after
``import mjxleg`` and after loading every subpackage; only ``enable_caches`` turns the caches on.
"""

import json
import os
import subprocess
import sys

CHILD = r"""
import io, json, os, sys, contextlib
# what third-party imports do by themselves happens before the snapshot: mujoco.mjx prints a notice
# about its optional warp backend, matplotlib reads its rc file
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx
import jax, matplotlib
from jax._src import lru_cache

def snapshot():
    return dict(env=dict(os.environ), jax={k: repr(v) for k, v in jax.config.values.items()},
                stdout=id(sys.stdout), stderr=id(sys.stderr), backend=dict.__getitem__(matplotlib.rcParams, "backend"),
                pyplot="matplotlib.pyplot" in sys.modules, put=id(lru_cache.LRUCache.put))

before = snapshot()
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    import mjxleg
lazy = snapshot()
with contextlib.redirect_stdout(buf):
    mjxleg.simulate, mjxleg.sweep, mjxleg.calibrate, mjxleg.Scenario, mjxleg.load
    import mjxleg.studies, mjxleg.viz.plots, mjxleg.viz.render, mjxleg.cli, mjxleg.bench, mjxleg.gradcheck
    import mjxleg.sweeps.distributed, mjxleg.calibration.lsq, mjxleg.rigs.legform
full = snapshot()
printed = buf.getvalue()
def diff(a, b):
    return {k: (a[k], b[k]) if k != "env" and k != "jax" else
            sorted(set(a[k].items()) ^ set(b[k].items())) for k in a if a[k] != b[k]}
print(json.dumps(dict(lazy=diff(before, lazy), full=diff(before, full), printed=printed,
                      heavy_on_import="jax.numpy" in sys.modules)))
"""


def _run(env_extra=None):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "MPLBACKEND", "JAX_COMPILATION_CACHE_DIR")}
    env.update(env_extra or {})
    p = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_import_changes_nothing():
    out = _run()
    assert out["lazy"] == {}, out["lazy"]
    assert out["full"] == {}, out["full"]
    assert out["printed"] == ""


def test_the_check_sees_a_change():
    """Negative control: a process that sets an environment variable and a JAX flag is caught."""
    code = CHILD.replace("    import mjxleg\nlazy", "    import mjxleg\n    os.environ['X_MJXLEG'] = '1'\n"
                         "    jax.config.update('jax_compilation_cache_dir', '/tmp/x')\nlazy")
    assert code != CHILD
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert ["X_MJXLEG", "1"] in out["lazy"]["env"]
    assert any(k == "jax_compilation_cache_dir" for k, _ in out["lazy"]["jax"])


LAZY_MJX = r"""
import sys
import mjxleg.studies, mjxleg.cli, mjxleg.calibration, mjxleg.rigs.legform, mjxleg.bench, mjxleg.sweeps.runner
from mjxleg import rollout
sc = mjxleg.Scenario(setup="isolated")
m = rollout.base_model(sc.model(), sc)
print(type(m).__name__, "mujoco.mjx" in sys.modules)
"""


def test_the_default_engine_never_imports_mjx():
    """``mujoco.mjx`` (0.8 s to import) is imported only where it is used (``mjxleg.rollout.engine``): not by
    importing the package, its studies, calibration and legform modules, nor by the default engine's model."""
    p = subprocess.run([sys.executable, "-c", LAZY_MJX], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["ModelArrays", "False"]


def test_an_entry_point_keeps_the_mjx_notice_off_stdout():
    """In an entry point's process the notice ``mujoco.mjx`` prints on stdout (its warp backend absent) never
    reaches the command's output, however late mjx is first imported."""
    code = ("from mjxleg.entry import setup_process\nfrom mjxleg.rollout.engine import import_mjx\n"
            "setup_process()\nmjx = import_mjx()\n"
            "print('only this', hasattr(mjx, 'put_model'))")
    env = dict(os.environ, MJXLEG_CACHE_DIR="off")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout == "only this True\n"
