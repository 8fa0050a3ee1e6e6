"""Sweep plans and chunks: a grid or table of variants as batched ``Params``, run one chunk at a time."""

from __future__ import annotations

import dataclasses
from typing import Iterator, Mapping

import jax
import numpy as np
import pandas as pd

from mjxleg import rollout
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.sweeps import results


# ----------------------------------------------------------------------------------------------
# Plans: a grid of SI parameter columns
# ----------------------------------------------------------------------------------------------
def grid_columns(grid) -> dict[str, np.ndarray]:
    """The columns of a grid (DataFrame or dict of equal-length arrays), names and lengths checked."""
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
    return cols


def float_columns(cols: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for k, v in cols.items():
        try:
            out[k] = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParamError(f"{k} must be a number or an array of numbers, got {v!r}") from None
    return out


def check_plan(scenario: Scenario, cols: Mapping[str, np.ndarray], base: P.Params) -> None:
    """Validate a whole plan without building its batch: each varying column and the base."""
    P.validate(dataclasses.replace(base, **cols), scenario.hip_height)


def grid_to_params(scenario: Scenario, grid, base: P.Params | None = None) -> tuple[P.Params, int]:
    """A batched Params from a DataFrame or dict of equal-length arrays (SI parameter names)."""
    cols = grid_columns(grid)
    n = len(next(iter(cols.values())))
    base = base if base is not None else P.default_params(scenario.frontend, scenario.param_set)
    batch = P.broadcast(base, n)
    batch = batch.replace(**cols)
    P.validate(batch, scenario.hip_height)
    return batch, n


# ----------------------------------------------------------------------------------------------
# One chunk: the unit of work, in-process or as a dask task
# ----------------------------------------------------------------------------------------------
def run_blocks(scenario: Scenario, batch: P.Params):
    """The rollout of a batch of any size as blocks of ``scenario.batch_size`` variants, the scenario's one batched
    program (``rollout.compiled_rollout``): the batch is padded to whole blocks by repeating its last row, and the
    padding is cut from the results.

    Returns:
      (metrics dict of (n,) arrays, records dict of (n, nrec, ...) arrays), ``n`` the batch's size.
    """
    batch = results.to_host(batch)   # host arrays: the blocks are cut without a device program
    n = int(np.shape(batch.butt_mass)[0])
    size = scenario.batch_size
    fn = rollout.compiled_rollout(scenario)
    outs = []
    for lo in range(0, n, size):
        idx = np.arange(lo, lo + size).clip(max=n - 1)
        block = jax.tree_util.tree_map(lambda x: x[idx], batch)   # noqa: B023 - used at once
        outs.append(results.to_host(fn(block)))
    metrics, recs = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0)[:n], *outs)
    return metrics, recs


def run_chunk(scenario: Scenario, columns: Mapping[str, np.ndarray], base: P.Params, chunk_size: int,
              start: int) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Simulate variants ``start .. start + m - 1`` of a plan, as blocks of the scenario's one compiled program.

    The chunk runs through :func:`run_blocks` (blocks of ``scenario.batch_size`` variants, the last padded), so
    every chunk of a sweep, whatever its ``chunk_size``, and ``simulate`` on the same Scenario reuse one compiled
    rollout (``rollout.compiled_rollout`` is cached per process and Scenario: a dask worker compiles once).

    Args:
      scenario: the static structure.
      columns: the chunk's plan, name -> (m,) SI values, ``m <= chunk_size``.
      base: the Params every row starts from (unbatched).
      chunk_size: the sweep's variants per chunk (the unit of resumption).
      start: the variant number of the first row.

    Returns:
      (summary rows with ``variant`` first, time histories in long format or ``None`` when the
      scenario records nothing).
    """
    m = len(next(iter(columns.values())))
    if not 1 <= m <= chunk_size:
        raise ParamError(f"a chunk has {m} rows; allowed 1 to chunk_size = {chunk_size}")
    batch, _ = grid_to_params(scenario, {k: np.asarray(v) for k, v in columns.items()}, base)
    metrics, recs = run_blocks(scenario, batch)
    variants = np.arange(start, start + m, dtype=np.int64)
    df = results.rows(batch, metrics, results.scenario_defaults(scenario.frontend, scenario.param_set))
    df.insert(0, "variant", variants)
    hist = results.history_rows(recs, variants) if scenario.record else None
    return df, hist


def local_chunks(scenario, cols, base, chunk_size, todo) -> Iterator:
    for ci, lo, hi in todo:
        df, hist = run_chunk(scenario, {k: v[lo:hi] for k, v in cols.items()}, base, chunk_size, lo)
        yield ci, df, hist
