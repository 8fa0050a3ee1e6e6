"""The inputs of a calibration checked and resolved: references, free names, bounds, starts."""

from __future__ import annotations

import functools
import math
from typing import Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from mjxleg import rollout
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.sweeps import results

DEFAULT_SPREAD = 1.0              # logit units between the extreme starts of an int ``starts``
BOUND_EPS = 1e-4                  # starts on a bound are moved this fraction of the span inside





def first_case_value(x) -> float:
    """The first case's value of a leaf (the leaf itself for one case)."""
    return float(np.asarray(x).reshape(-1)[0])


def to_z(x, lo, hi):
    u = (np.asarray(x, float) - lo) / (hi - lo)
    return np.log(u) - np.log1p(-u)


def from_z(z, lo, hi):
    return lo + (hi - lo) / (1.0 + np.exp(-np.asarray(z, float)))


# ----------------------------------------------------------------------------------------------
# Inputs
# ----------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=32)
def metric_keys(scenario: Scenario) -> tuple:
    """The SI metric names ``rollout.finalize`` returns for ``scenario`` (from an abstract trace)."""
    lm = scenario.model()
    m0 = rollout.base_model(lm, scenario)
    p = P.default_params(scenario.frontend, scenario.param_set)
    shapes = jax.eval_shape(lambda pp: rollout.run_one(lm, scenario, m0, pp)[0], p)
    return tuple(shapes)


def _column_to_key() -> dict:
    cols = {**results.METRIC_COLUMNS, **results.OPTIONAL_METRIC_COLUMNS}
    return {col: (key, fac) for key, (col, fac) in cols.items()}


def resolve_references(scenario: Scenario, reference, metrics: Sequence[str] | None):
    """(list of SI reference dicts, one per case; multi-case?) from a row or from rows.

    A dict or a Series is one case; a DataFrame or a list/tuple of dicts/Series gives one case per row,
    every row with the same metric names."""
    if isinstance(reference, pd.DataFrame):
        rows = [r for _, r in reference.iterrows()]
    elif isinstance(reference, (list, tuple)):
        rows = list(reference)
    else:
        return [_resolve_reference(scenario, reference, metrics)], False
    if not rows:
        raise ParamError("reference has no rows: give one mapping of metric values per case")
    refs = [_resolve_reference(scenario, r, metrics) for r in rows]
    for i, r in enumerate(refs[1:], 1):
        if tuple(r) != tuple(refs[0]):
            raise ParamError(f"reference row {i} has the metrics {', '.join(r)}; every row must have those of row 0: "
                             f"{', '.join(refs[0])}")
    return refs, True


def _resolve_reference(scenario: Scenario, reference, metrics: Sequence[str] | None) -> dict:
    """SI reference ``{finalize key: value}`` from SI keys or edge-unit column names (one case)."""
    if isinstance(reference, pd.Series):
        items = dict(reference.items())
    elif isinstance(reference, Mapping):
        items = dict(reference)
    else:
        raise ParamError("reference must be a dict or a pandas Series of metric values, "
                         f"got {type(reference).__name__}")
    if metrics is not None:
        if isinstance(metrics, str):
            metrics = [metrics]
        missing = [k for k in metrics if k not in items]
        if missing:
            raise ParamError(f"metric {missing[0]!r} is not in the reference; it has: {', '.join(map(str, items))}")
        items = {k: items[k] for k in metrics}
    if not items:
        raise ParamError("reference is empty: give at least one metric, e.g. {'femur_mid_moment': 450.0} (N m)")
    known = metric_keys(scenario)
    cols = _column_to_key()
    out, seen = {}, {}
    for k, v in items.items():
        if not isinstance(k, str):
            raise ParamError(f"reference keys must be metric names, got {k!r}")
        if k in known:
            key, fac = k, 1.0
        elif k in cols:
            key, fac = cols[k]
        else:
            raise ParamError(f"unknown reference metric {k!r}; known SI metrics: {', '.join(known)}; "
                             f"or edge-unit columns: {', '.join(cols)}")
        try:
            val = float(v)
        except (TypeError, ValueError):
            raise ParamError(f"reference value of {k} must be a number, got {v!r}") from None
        if not math.isfinite(val):
            raise ParamError(f"reference value of {k} must be finite, got {val}")
        if key in seen:
            raise ParamError(f"reference gives {key} twice (as {seen[key]!r} and {k!r})")
        seen[key] = k
        out[key] = val / fac
    return out


def resolve_free(free, transform=None) -> tuple:
    if isinstance(free, str):
        free = [free]
    free = tuple(free)
    if not free:
        raise ParamError(f"free is empty: name at least one parameter; known: {', '.join(P.SCALAR_FIELDS)}")
    for name in free:
        if name in P.CURVE_FIELDS:
            raise ParamError(f"{name} is a curve and cannot be free; free parameters must be scalars: "
                             f"{', '.join(P.SCALAR_FIELDS)}")
        if not isinstance(name, str) or not name.isidentifier():
            raise ParamError(f"free parameter names must be identifiers, got {name!r}")
        if name not in P.FIELDS and transform is None:
            raise ParamError(f"unknown free parameter {name!r}; known Params fields: {', '.join(P.SCALAR_FIELDS)} "
                             f"(other names need a transform, see calibrate)")
        if name == "damage_width":
            raise ParamError("damage_width cannot be free: calibration anneals it (see the damage_width argument)")
    if len(set(free)) != len(free):
        raise ParamError(f"free names a parameter twice: {list(free)}")
    return free


def resolve_bounds(scenario: Scenario, free: tuple, bounds: Mapping | None) -> dict:
    bounds = dict(bounds or {})
    unknown = [k for k in bounds if k not in free]
    if unknown:
        raise ParamError(f"bounds given for {unknown[0]!r}, which is not free; free: {', '.join(free)}")
    out = {}
    for name in free:
        if name not in P.FIELDS:   # a parameter of the transform: its bounds are its range
            if name not in bounds:
                raise ParamError(f"bounds must be given for {name!r}: it is not a Params field (the transform's "
                                 f"parameter), so it has no range in params.RANGES")
            lo_r, hi_r, unit = -math.inf, math.inf, ""
        else:
            lo_r, hi_r, unit, _ = P.RANGES[name]
        if name in P.HIP_BOUNDED:
            hi_r = min(hi_r, scenario.hip_height)
        if name in bounds:
            try:
                lo, hi = (float(x) for x in bounds[name])
            except (TypeError, ValueError):
                raise ParamError(f"bounds of {name} must be a pair (low, high), got {bounds[name]!r}") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ParamError(f"bounds of {name} must be finite with low < high, got ({lo:g}, {hi:g})")
            if lo < lo_r or hi > hi_r:
                raise ParamError(f"bounds of {name} ({lo:g}, {hi:g}) {unit} are outside its allowed range "
                                 f"[{lo_r:g}, {hi_r:g}] {unit}")
        else:
            lo, hi = lo_r, hi_r
        out[name] = (lo, hi)
    return out


def resolve_params0(scenario: Scenario, params0, ncase: int | None = None) -> P.Params:
    """One unbatched Params (``ncase`` None), or a Params batched over ``ncase`` cases (leading axis)."""
    p = jax.tree_util.tree_map(jnp.asarray, P.from_spec(scenario.frontend, params0, "params0", scenario.param_set))
    ref = P.default_params(scenario.frontend, scenario.param_set)
    for name in P.FIELDS:
        shape, nd = jnp.shape(getattr(p, name)), jnp.ndim(getattr(ref, name))
        if ncase is None and len(shape) != nd:
            raise ParamError(f"params0 must be one unbatched Params; {name} has shape {shape} (a batched params0 "
                             f"needs one reference row per case)")
        if ncase is not None and (len(shape) != nd + 1 or shape[0] != ncase):
            raise ParamError(f"params0 must be batched over the {ncase} reference rows (leading axis {ncase}, "
                             f"e.g. params.stack); {name} has shape {shape}")
    return P.validate(p, scenario.hip_height)


def resolve_starts(starts, params0: P.Params, free: tuple, bounds: dict) -> np.ndarray:
    lo = np.array([bounds[n][0] for n in free])
    hi = np.array([bounds[n][1] for n in free])
    if isinstance(starts, (int, np.integer, type(None))) and not isinstance(starts, bool):
        derived = [n for n in free if n not in P.FIELDS]
        if derived:
            raise ParamError(f"starts must be an array (nstart, {len(free)}) of values: {derived[0]!r} is a parameter "
                             f"of the transform, so params0 holds no start value for it")
        # the first case's value (the free leaves of a batched params0 are overwritten by the fit)
        x0 = np.array([first_case_value(getattr(params0, n)) for n in free])
    if starts is None:
        starts = 1
    if isinstance(starts, (int, np.integer)) and not isinstance(starts, bool):
        n = int(starts)
        if n < 1:
            raise ParamError(f"starts must be >= 1 (or an array (nstart, nfree)), got {n}")
        for j, name in enumerate(free):
            if not lo[j] <= x0[j] <= hi[j]:
                raise ParamError(f"params0.{name} = {x0[j]:g} is outside the bounds [{lo[j]:g}, {hi[j]:g}]")
        if n == 1:
            return x0[None, :]
        z0 = to_z(np.clip(x0, lo + BOUND_EPS * (hi - lo), hi - BOUND_EPS * (hi - lo)), lo, hi)
        offs = np.linspace(-DEFAULT_SPREAD / 2, DEFAULT_SPREAD / 2, n)
        z = np.stack([z0[j] + (offs if j % 2 == 0 else offs[::-1]) for j in range(len(free))], axis=1)
        return from_z(z, lo, hi)
    try:
        arr = np.asarray(starts, dtype=float)
    except (TypeError, ValueError):
        raise ParamError(f"starts must be an int or an array (nstart, nfree) of numbers, got {starts!r}") from None
    if arr.ndim == 1 and len(free) == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[1] != len(free) or arr.shape[0] < 1:
        raise ParamError(f"starts must have shape (nstart, {len(free)}) (columns {', '.join(free)}), got {arr.shape}")
    for j, name in enumerate(free):
        col = arr[:, j]
        bad = ~np.isfinite(col) | (col < lo[j]) | (col > hi[j])
        if np.any(bad):
            unit = P.RANGES[name][2]
            raise ParamError(f"start value {name} = {col[bad][0]:g} {unit} is outside its bounds "
                             f"[{lo[j]:g}, {hi[j]:g}] {unit}")
    return arr
