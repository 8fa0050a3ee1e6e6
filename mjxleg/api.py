"""Public entry points: ``simulate`` and ``sweep``."""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Mapping

import jax
import numpy as np
import pandas as pd

from . import params as P
from . import results, rollout
from .errors import ParamError
from .scenario import Scenario

DEFAULT_CHUNK = 64


@dataclasses.dataclass
class SimResult:
    """One simulated variant.

    Attributes:
      metrics: SI scalar metrics (``rollout.finalize`` keys).
      records: recorded channels, each ``(nrec, ...)``, plus ``time`` (s).
      row: the tidy row (edge units) as a pandas Series, with ``status``.
    """

    metrics: dict
    records: dict
    row: pd.Series

    @property
    def status(self) -> str:
        return self.row["status"]


def _params_from(scenario: Scenario, params: P.Params | Mapping[str, Any] | None, overrides) -> P.Params:
    if params is None:
        p = P.default_params(scenario.frontend)
    elif isinstance(params, P.Params):
        p = params
    elif isinstance(params, Mapping):
        p = P.default_params(scenario.frontend).replace(**dict(params))
    else:
        raise ParamError(f"params must be a Params, a mapping or None, got {type(params).__name__}")
    if overrides:
        p = p.replace(**overrides)
    return P.validate(p, scenario.hip_height)


def simulate(scenario: Scenario | None = None, params=None, **overrides) -> SimResult:
    """Simulate one impact.

    Args:
      scenario: static structure (default ``Scenario()``: isolated US 50th male leg, shape1).
      params: a ``Params``, a mapping of parameter overrides, or None for the defaults.
      **overrides: further parameter overrides (SI units), e.g. ``butt_mass=3.0``.

    Returns:
      A :class:`SimResult`.

    Raises:
      ParamError: an unknown name or a value out of its allowed range.

    Example:
      >>> r = simulate(Scenario(duration=0.02), butt_mass=2.0)   # doctest: +SKIP
      >>> r.row["femur_mid_moment_Nm"]                           # doctest: +SKIP
    """
    scenario = scenario or Scenario()
    p = _params_from(scenario, params, overrides)
    fn = rollout.compiled_rollout(scenario)
    batch = P.broadcast(p, 1)
    metrics, recs = fn(batch)
    df = results.rows(batch, metrics)
    m = {k: float(np.asarray(v)[0]) for k, v in results.to_host(metrics).items()}
    r = {k: np.asarray(v)[0] for k, v in results.to_host(recs).items()}
    return SimResult(m, r, df.iloc[0])


def grid_to_params(scenario: Scenario, grid, base: P.Params | None = None) -> tuple[P.Params, int]:
    """A batched Params from a DataFrame or dict of equal-length arrays (SI parameter names)."""
    if isinstance(grid, pd.DataFrame):
        cols = {c: grid[c].to_numpy() for c in grid.columns}
    elif isinstance(grid, Mapping):
        cols = {k: np.atleast_1d(np.asarray(v)) for k, v in grid.items()}
    else:
        raise ParamError(f"grid must be a DataFrame or a dict of arrays, got {type(grid).__name__}")
    if not cols:
        raise ParamError("grid is empty: give at least one parameter column")
    lengths = {k: len(v) for k, v in cols.items()}
    n = next(iter(lengths.values()))
    if n == 0:
        raise ParamError("grid is empty: it has no rows")
    if any(v != n for v in lengths.values()):
        raise ParamError(f"grid columns differ in length: {lengths}")
    for k in cols:
        if k not in P.SCALAR_FIELDS:
            raise ParamError(f"unknown parameter {k!r} in grid; known: {', '.join(P.SCALAR_FIELDS)}")
    base = base if base is not None else P.default_params(scenario.frontend)
    batch = P.broadcast(base, n)
    batch = batch.replace(**cols)
    P.validate(batch, scenario.hip_height)
    return batch, n


def _take(batch: P.Params, idx: np.ndarray) -> P.Params:
    return jax.tree_util.tree_map(lambda x: x[idx], batch)


def _write_atomic(df: pd.DataFrame, path: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    os.close(fd)
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def sweep(scenario: Scenario | None, grid, *, chunk_size: int = DEFAULT_CHUNK, base: P.Params | None = None,
          out_dir: str | Path | None = None, progress: bool = True) -> pd.DataFrame:
    """Run one variant per grid row, in fixed-size chunks of one compiled call each.

    Args:
      scenario: static structure (default ``Scenario()``).
      grid: DataFrame or dict of equal-length arrays; columns are ``Params`` field names (SI).
      chunk_size: variants per compiled call.  The last chunk is padded, so every chunk has
        the same shape and nothing recompiles between chunks.
      base: the Params every row starts from (default: the scenario's defaults).
      out_dir: if given, each finished chunk is written atomically to
        ``out_dir/chunks/chunk-NNNNN.parquet`` and a re-run skips finished chunks.
      progress: print one line per chunk, with rate and ETA, to stderr.

    Returns:
      Tidy DataFrame, one row per variant in grid order: ``variant``, params and metrics in
      edge units, and ``status`` (``ok`` or why it failed: nan, exploded, penetration).
      A failed variant never stops its chunk or the sweep.
    """
    scenario = scenario or Scenario()
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParamError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    batch, n = grid_to_params(scenario, grid, base)
    fn = rollout.compiled_rollout(scenario)
    nchunk = -(-n // chunk_size)
    chunk_dir = None
    if out_dir is not None:
        chunk_dir = Path(out_dir) / "chunks"
        chunk_dir.mkdir(parents=True, exist_ok=True)
    frames = []
    t0 = time.time()
    done_variants = 0
    for ci in range(nchunk):
        lo, hi = ci * chunk_size, min((ci + 1) * chunk_size, n)
        path = chunk_dir / f"chunk-{ci:05d}.parquet" if chunk_dir else None
        if path is not None and path.exists():
            frames.append(pd.read_parquet(path))
            continue
        idx = np.arange(lo, lo + chunk_size).clip(max=hi - 1)
        pb = _take(batch, idx)
        metrics, _ = fn(pb)
        df = results.rows(pb, metrics).iloc[: hi - lo].copy()
        df.insert(0, "variant", np.arange(lo, hi))
        if path is not None:
            _write_atomic(df, path)
        frames.append(df)
        done_variants += hi - lo
        if progress:
            el = time.time() - t0
            rate = done_variants / el if el > 0 else float("nan")
            eta = (n - hi) / rate if rate > 0 else float("nan")
            print(f"[mjxleg] chunk {ci + 1}/{nchunk}: {hi}/{n} variants, {rate:.1f} variants/s, "
                  f"ETA {eta:.0f} s", file=sys.stderr, flush=True)
    out = pd.concat(frames, ignore_index=True)
    if progress:
        counts = out["status"].str.split(":").str[0].value_counts().to_dict()
        print(f"[mjxleg] done: {n} variants, status {counts}", file=sys.stderr, flush=True)
    return out
