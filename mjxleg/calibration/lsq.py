"""Batched least-squares calibration: trust-region least squares whose Jacobian is one batched rollout.

``mjxleg.calibrate`` differentiates the rollout in forward mode.  For the full-body pedestrian that is
expensive on a CPU, because the unbatched, differentiated rollout of the 40-DOF tree runs without the batched
path's fused solves, while its batched forward rollout is cheap (the measurements:
docs/calibration.md).  ``calibrate_batched`` uses the batched forward rollout:

* the free parameters are optimised in ``z = log(x)`` between log bounds (they are positive scales);
* each evaluation runs, in **one** compiled batched call, every case at ``z`` and at ``z + h e_j`` for
  each free parameter ``j`` (forward differences, relative step ``h``), so the residuals and their
  Jacobian come together and the Jacobian costs no further call;
* the step is ``scipy.optimize.least_squares`` (trust-region reflective, bounded), on the relative
  residuals :math:`r_k = (m_k - \\hat m_k) / |\\hat m_k|` of every (case, metric) pair;
* several starts run one after another; the start with the lowest cost is kept.

The batch has a fixed size, ``ncase * (nfree + 1)``, so the rollout compiles once per fit structure.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import scipy.optimize

from mjxleg import rollout
from mjxleg.calibration.resolve import resolve_references
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario

DEFAULT_FD_STEP = 0.01   # relative (log) step of the forward differences: far above float32 rounding of peaks
DEFAULT_MAX_NFEV = 20    # batched evaluations per start


@dataclasses.dataclass
class BatchedFitResult:
    """Outcome of :func:`calibrate_batched` (SI units).

    Attributes:
      values: free name -> fitted value (best start).
      params: the cases' ``Params`` (batched over the cases) at the fitted values.
      free: the free names; ``bounds``: name -> (low, high).
      start_values: ``(nstart, nfree)``; ``final_values``: ``(nstart, nfree)``.
      final_losses: ``(nstart,)`` mean squared relative residual of each start; ``loss`` the best.
      mean_relerr: mean absolute relative residual at the best fit.
      best_start: index of the best start.
      history: one row per batched evaluation: start, evaluation, the free values, loss (mse_rel) and
        mean_relerr at ``z``.
      metrics: ``(ncase, nmetric)`` model values at the best fit (SI), in ``metric_names`` order.
      reference: ``(ncase, nmetric)`` reference values (SI).
      metric_names: the ``rollout.finalize`` names compared.
      n_evaluations: batched calls; ``n_simulations``: variants simulated (padding included).
      batch_size: variants per call; ``compile_s``: the first call's excess over a later call;
        ``wall_s``: total seconds.
    """

    values: dict
    params: P.Params
    free: tuple
    bounds: dict
    start_values: np.ndarray
    final_values: np.ndarray
    final_losses: np.ndarray
    loss: float
    mean_relerr: float
    best_start: int
    history: pd.DataFrame
    metrics: np.ndarray
    reference: np.ndarray
    metric_names: tuple
    n_evaluations: int
    n_simulations: int
    batch_size: int
    compile_s: float
    wall_s: float


def _check_free(free, bounds, starts) -> tuple:
    if isinstance(free, str) or not free:
        raise ParamError("free must be a non-empty list of Params field names")
    free = tuple(free)
    for name in free:
        if name not in P.SCALAR_FIELDS:
            raise ParamError(f"free parameter {name!r} is not a scalar Params field; "
                             f"known: {', '.join(P.SCALAR_FIELDS)}")
        if name not in (bounds or {}):
            raise ParamError(f"free parameter {name!r} needs bounds (low, high) > 0")
    b = {}
    for name in free:
        lo, hi = (float(v) for v in bounds[name])
        rlo, rhi, unit, _ = P.RANGES[name]
        if not (0 < lo < hi) or lo < rlo or hi > rhi:
            raise ParamError(f"bounds of {name} must satisfy 0 < low < high inside [{rlo:g}, {rhi:g}] {unit}; "
                             f"got ({lo:g}, {hi:g})")
        b[name] = (lo, hi)
    s = np.atleast_2d(np.asarray(starts, dtype=float))
    if s.shape[1] != len(free):
        raise ParamError(f"starts must have shape (nstart, {len(free)}), got {s.shape}")
    for j, name in enumerate(free):
        lo, hi = b[name]
        if np.any(s[:, j] <= lo) or np.any(s[:, j] >= hi):
            raise ParamError(f"every start of {name} must lie strictly inside its bounds ({lo:g}, {hi:g})")
    return free, b, s


def calibrate_batched(scenario: Scenario, params0: P.Params, *, free: Sequence[str], reference,
                      bounds: Mapping[str, tuple], starts, metrics: Sequence[str] | None = None,
                      fd_step: float = DEFAULT_FD_STEP, max_nfev: int = DEFAULT_MAX_NFEV,
                      verbose: bool = True) -> BatchedFitResult:
    """Fit positive scalar ``Params`` fields to reference metrics of several cases at once.

    Args:
      scenario: the static structure (all cases share it).
      params0: ``Params`` batched over the cases (``params.stack``); the fixed leaves.
      free: scalar Params fields to fit; each is positive and fitted in log coordinates.
      reference: a DataFrame or list of dicts/Series, one row per case (SI ``finalize`` names or
        edge-unit columns, as ``mjxleg.calibrate``); one dict for a single case.
      bounds: ``{name: (low, high)}``, ``0 < low < high`` inside ``params.RANGES``.
      starts: ``(nstart, nfree)`` SI starting values, strictly inside the bounds.
      metrics: optional subset of the reference's columns to fit.
      fd_step: relative step of the forward differences (in ``log x``).
      max_nfev: batched evaluations per start (``scipy.optimize.least_squares``'s ``max_nfev``).
      verbose: print one line per evaluation.

    Returns:
      A :class:`BatchedFitResult`.

    Raises:
      ParamError: bad free names, bounds, starts, reference, or params0 not batched over the cases.
    """
    t_start = time.perf_counter()
    free, b, s = _check_free(free, bounds, starts)
    refs, multi = resolve_references(scenario, reference, metrics)
    ncase = len(refs)
    names = tuple(refs[0])
    ref = np.array([[r[k] for k in names] for r in refs])
    lead = {np.shape(getattr(params0, f))[:1] for f in P.SCALAR_FIELDS}
    if lead != {(ncase,)}:
        raise ParamError(f"params0 must be batched over the {ncase} case(s) (params.stack), every scalar leaf of "
                         f"shape ({ncase},)")
    if not (0 < fd_step < 0.5):
        raise ParamError(f"fd_step must be in (0, 0.5), got {fd_step}")
    if not (isinstance(max_nfev, int) and max_nfev >= 1):
        raise ParamError(f"max_nfev must be an integer >= 1, got {max_nfev!r}")
    nfree = len(free)
    lo = np.log([b[n][0] for n in free])
    hi = np.log([b[n][1] for n in free])
    fn = rollout.compiled_rollout(scenario)
    batch_size = ncase * (nfree + 1)
    host0 = jax.tree_util.tree_map(np.asarray, params0)
    case_idx = np.tile(np.arange(ncase), nfree + 1)
    times: list[float] = []
    cache: dict = {}
    hist: list[dict] = []
    state = {"start": 0, "eval": 0}

    def evaluate(z):
        key = tuple(np.round(z, 12))
        if key in cache:
            return cache[key]
        zs = np.repeat(np.vstack([z, z + fd_step * np.eye(nfree)]), ncase, axis=0)   # (batch, nfree)
        batch = jax.tree_util.tree_map(lambda a: a[case_idx], host0)
        batch = batch.replace(**{n: np.exp(zs[:, j]) for j, n in enumerate(free)})
        t0 = time.perf_counter()
        met, _ = fn(batch)
        m = np.stack([np.asarray(met[k], dtype=float) for k in names], -1).reshape(nfree + 1, ncase, -1)
        times.append(time.perf_counter() - t0)
        res = ((m - ref) / np.abs(ref)).reshape(nfree + 1, -1)
        f0 = res[0]
        jac = ((res[1:] - f0) / fd_step).T
        if not np.all(np.isfinite(f0)):
            f0 = np.where(np.isfinite(f0), f0, 1e3)
            jac = np.nan_to_num(jac)
        cache[key] = (f0, jac, m[0])
        loss, mre = float(np.mean(f0 ** 2)), float(np.mean(np.abs(f0)))
        hist.append({"start": state["start"], "evaluation": state["eval"],
                     **{n: float(np.exp(z[j])) for j, n in enumerate(free)}, "loss_mse_rel": loss,
                     "mean_relerr": mre, "call_s": times[-1]})
        if verbose:
            vals = ", ".join(f"{n}={math.exp(z[j]):.4g}" for j, n in enumerate(free))
            print(f"  start {state['start']} eval {state['eval']:2d}: mean |relerr| {100 * mre:6.1f} %  "
                  f"mse_rel {loss:.4f}  ({vals})  {times[-1]:.1f} s", flush=True)
        state["eval"] += 1
        return cache[key]

    finals, losses = [], []
    for i, x0 in enumerate(s):
        state.update(start=i, eval=0)
        sol = scipy.optimize.least_squares(lambda z: evaluate(z)[0], np.log(x0), jac=lambda z: evaluate(z)[1],
                                           bounds=(lo, hi), method="trf", max_nfev=max_nfev, x_scale=1.0)
        finals.append(np.exp(sol.x))
        losses.append(float(np.mean(sol.fun ** 2)))
    best = int(np.argmin(losses))
    zb = np.log(finals[best])
    f0, _, mb = evaluate(zb)
    values = {n: float(finals[best][j]) for j, n in enumerate(free)}
    fitted = params0.replace(**{n: np.full(ncase, v) for n, v in values.items()})
    compile_s = max(0.0, times[0] - float(np.median(times[1:]))) if len(times) > 1 else 0.0
    return BatchedFitResult(
        values=values, params=fitted, free=free, bounds=b, start_values=s, final_values=np.array(finals),
        final_losses=np.array(losses), loss=losses[best], mean_relerr=float(np.mean(np.abs(f0))), best_start=best,
        history=pd.DataFrame(hist), metrics=mb, reference=ref, metric_names=names, n_evaluations=len(times),
        n_simulations=len(times) * batch_size, batch_size=batch_size, compile_s=compile_s,
        wall_s=time.perf_counter() - t_start)


@dataclasses.dataclass
class FunctionFitResult:
    """Outcome of :func:`calibrate_function` (SI units).

    Attributes:
      values: free name -> fitted value; ``bounds``: name -> (low, high); ``start``: name -> start value.
      params: ``params0`` with the fitted values.
      residuals: the residual vector at the fit; ``loss``: their mean square.
      on_bound: free names whose fitted value lies within 2 % (in log) of a bound: a finding about the model.
      n_evaluations: residual evaluations (each with its jax Jacobian); ``wall_s``: total seconds.
    """

    values: dict
    bounds: dict
    start: dict
    params: P.Params
    residuals: np.ndarray
    loss: float
    on_bound: tuple
    n_evaluations: int
    wall_s: float


BOUND_LOG_MARGIN = 0.02   # a fitted value within 2 % (in log) of its bound counts as on the bound (issue standard)


def on_bound(values: Mapping[str, float], bounds: Mapping[str, tuple]) -> tuple:
    """The names of ``values`` that lie within ``BOUND_LOG_MARGIN`` (in log) of their ``bounds`` (low, high): a
    fitted value there is a finding about the model, not a result."""
    return tuple(n for n, v in values.items()
                 if min(math.log(v / bounds[n][0]), math.log(bounds[n][1] / v)) < BOUND_LOG_MARGIN)


def calibrate_function(residuals, params0: P.Params, *, free: Sequence[str], bounds: Mapping[str, tuple],
                       starts: Mapping[str, float] | None = None,
                       max_nfev: int = DEFAULT_MAX_NFEV) -> FunctionFitResult:
    """Fit ``Params`` fields so that ``residuals(params)`` (a jax function, e.g. a component rig against its
    test) is least squares: the rig counterpart of :func:`calibrate_batched`.

    The free fields are optimised in ``z = log(x)`` between log bounds by ``scipy.optimize.least_squares``
    (trust-region reflective); the Jacobian is ``jax.jacfwd`` of the residuals (forward mode, one pass per
    free field), not finite differences.

    Raises:
      ParamError: a free name that is not a scalar field, bounds outside ``params.RANGES`` or a start outside
        its bounds.
    """
    t0 = time.perf_counter()
    start = {n: float(getattr(params0, n)) for n in free} if starts is None else dict(starts)
    free, b, s = _check_free(free, bounds, [[start[n] for n in free]])
    lo = np.log([b[n][0] for n in free])
    hi = np.log([b[n][1] for n in free])

    def at(z):
        return params0.replace(**{n: jnp.exp(z[j]) for j, n in enumerate(free)})

    fun = jax.jit(lambda z: residuals(at(z)))
    jac = jax.jit(jax.jacfwd(lambda z: residuals(at(z))))
    count = [0]

    def f(z):
        count[0] += 1
        return np.asarray(fun(jnp.asarray(z)), float)

    sol = scipy.optimize.least_squares(f, np.log(s[0]), jac=lambda z: np.asarray(jac(jnp.asarray(z)), float),
                                       bounds=(lo, hi), method="trf", max_nfev=max_nfev, x_scale=1.0)
    values = {n: float(np.exp(sol.x[j])) for j, n in enumerate(free)}
    return FunctionFitResult(values=values, bounds=b, start=start, params=params0.replace(**values),
                             residuals=np.asarray(sol.fun), loss=float(np.mean(sol.fun ** 2)),
                             on_bound=on_bound(values, b),
                             n_evaluations=count[0], wall_s=time.perf_counter() - t0)
