"""What every part of the benchmark shares: the measured impact, its variants and the bench's settings."""

from __future__ import annotations

import sys
import time

import numpy as np

SIZES = (1, 64, 256, 1024, 8192)
GROWTH = (1_000, 100_000)
CHUNK = 512                  # variants per compiled call in the worker layout, the fastest of those measured
#                              (docs/performance.md)
RSS_VARIANTS = 8192
REPEATS = 3                  # timed runs per measurement (median taken): runs here differ by up to ~15 %
PAIRS = 5                    # interleaved (ours, native) runs at the reference size for ``ratio`` (median)
GRAD_BATCH = 64
MASSES = np.arange(0.0, 8.0)  # the default study's buttock masses (kg), cycled over the variants
# "equal accuracy" (the speed goal's definition): every peak metric of the default study within
# ACCURACY_TOL relative of a run of the same model at FINE_TIMESTEP; each side is timed at the largest of
# its candidate timesteps that meets it.  Ours: the studies run at constants.DEFAULT_TIMESTEP (1e-4 s); the
# explicit step stays stable up to 2e-4 s, so the candidates reach that far.  FINE_TIMESTEP was 25 us until
# the reference check found native's 25 us run 1.38 % from its 6.25 us run (both integrators are first order;
# ours was 0.99 % off through a ligament metric that diverged with the step, since mended):
# docs/performance.md#is-the-reference-converged.  The reference is itself checked against a run at
# REFERENCE_CHECK_TIMESTEP (:func:`reference_check`).
FINE_TIMESTEP = 6.25e-6      # s
REFERENCE_CHECK_TIMESTEP = FINE_TIMESTEP / 2   # s
ACCURACY_TOL = 0.01
OUR_TIMESTEPS = (2e-4, 1.5e-4, 1.25e-4, 1e-4, 5e-5)   # s, largest first
# native: 500, 200 and 100 µs as the speed goal names them, and 50, 25 and 12.5 µs, so that a native model
# which needs a finer step for 1 % gets one (the ratio is also reported with native at each of
# NATIVE_TIMESTEPS_ALSO, whatever its accuracy there)
NATIVE_TIMESTEPS = (5e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5)   # s, largest first
NATIVE_TIMESTEPS_ALSO = (1e-4, 5e-5)                           # s: ``ratio_native_at_1e_4``, ``..._5e_5``


def timestep_tag(dt: float) -> str:
    """The key suffix of a timestep: ``1e_4`` for 1e-4 s, ``5e_5`` for 5e-5 s.

    >>> timestep_tag(1e-4), timestep_tag(5e-5), timestep_tag(1.25e-5)
    ('1e_4', '5e_5', '1.25e_5')
    """
    m, e = f"{dt:e}".split("e")
    return f"{float(m):g}e_{-int(e)}"


def core_ids() -> list[int]:
    """The ids of the cores this process may run on, sorted (its affinity where the OS has one)."""
    import os

    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(os.cpu_count()))


def cores() -> int:
    """How many cores this process may run on (:func:`core_ids`)."""
    return len(core_ids())


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def timed_calls(call, repeats: int):
    """Call ``call()`` ``repeats`` times: the wall time of each call (s) and the last call's result."""
    runs, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = call()
        runs.append(time.perf_counter() - t)
    return runs, out


def scenario(**kw):
    """The default study's Scenario (``studies.quickstart``), with ``kw`` replaced."""
    import dataclasses

    from mjxleg.studies import quickstart

    return dataclasses.replace(quickstart.scenario(), **kw)


def variant_params(sc, n: int, start: int = 0):
    """Batched Params of ``n`` variants: the default study's base, buttock mass cycling 0-7 kg."""
    import jax
    import jax.numpy as jnp

    from mjxleg.model import params as P

    base = P.default_params(sc.frontend, sc.param_set)
    pb = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(jnp.asarray(x), (n,) + jnp.shape(x)), base)
    return pb.replace(butt_mass=jnp.asarray(MASSES[(start + np.arange(n)) % len(MASSES)], pb.butt_mass.dtype))


def max_relerr(a: dict, b: dict, floor: dict | None = None) -> tuple[float, str]:
    """The largest ``|a - b| / max(|b|, floor)`` over every metric (a dict of lists) and its metric's name.

    ``floor`` (metric -> the same unit) keeps a metric near zero in the reference from dividing by ~0;
    default 1e-12 for all.  A non-finite value in ``a`` or ``b`` gives an infinite error."""
    worst, where = 0.0, ""
    for k in a:
        x, y = np.asarray(a[k], float), np.asarray(b[k], float)
        den = np.maximum(np.abs(y), (floor or {}).get(k, 1e-12))
        e = np.max(np.where(np.isfinite(x) & np.isfinite(y), np.abs(x - y) / den, np.inf))
        if e > worst:
            worst, where = float(e), k
    return worst, where


def reference_check(runs: dict, ref: dict, finer: dict, floor: dict | None = None, prefix: str = "") -> dict:
    """How converged the reference is: the ``fine`` run ``ref`` against a run at ``finer`` steps
    (``<prefix>fine_vs_finer_max_relerr`` and its worst metric), and every candidate of ``runs`` (timestep ->
    metrics) against ``finer`` (``<prefix>relerr_vs_finer_by_timestep``); ``floor`` as :func:`max_relerr`'s."""
    e, w = max_relerr(ref, finer, floor)
    return {f"{prefix}fine_vs_finer_max_relerr": e, f"{prefix}fine_vs_finer_worst_metric": w,
            f"{prefix}relerr_vs_finer_by_timestep": {str(dt): max_relerr(m, finer, floor)[0] for dt, m in runs.items()}}


def pick_timestep(errors: dict, tol: float = ACCURACY_TOL) -> tuple[float, bool]:
    """The largest timestep whose error is within ``tol`` (``errors``: timestep -> max rel. error), and
    True; or, when none is, the smallest candidate and False."""
    ok = [dt for dt, e in errors.items() if e <= tol]
    return (max(ok), True) if ok else (min(errors), False)
