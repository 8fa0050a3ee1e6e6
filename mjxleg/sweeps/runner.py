"""``sweep`` and ``sweep_config``: a plan run chunk by chunk, in this process or on dask, into a folder."""

from __future__ import annotations

import sys
from pathlib import Path

import jax
import numpy as np
import pandas as pd

from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.sweeps import config as config_lib
from mjxleg.sweeps.chunks import check_plan, float_columns, grid_columns, local_chunks
from mjxleg.sweeps.store import SweepDir, plan_fingerprint


# ----------------------------------------------------------------------------------------------
# sweep
# ----------------------------------------------------------------------------------------------
def _status_key(s: str) -> str:
    return s.split(":")[0]


def sweep(scenario: Scenario | None, grid, *, chunk_size: int | None = None, base: P.Params | None = None,
          out_dir: str | Path | None = None, progress: bool = True, client=None, collect: bool = True,
          config: dict | None = None) -> pd.DataFrame | None:
    """Run one variant per grid row, in chunks, each run as blocks of the scenario's one compiled program.

    Args:
      scenario: static structure (default ``Scenario()``).  Its ``record`` channels are saved as
        time histories when ``out_dir`` is given.
      grid: DataFrame or dict of equal-length arrays; columns are ``Params`` field names (SI).
      chunk_size: variants per chunk, the unit that is stored and resumed (default the scenario's
        ``batch_size``).  Each chunk runs as blocks of ``scenario.batch_size`` variants, the last one padded
        (``chunks.run_blocks``), so no chunk size recompiles, and ``simulate`` on the same Scenario reuses the
        same program.
      base: the Params every row starts from (default: the scenario's defaults).
      out_dir: if given, the sweep is persisted and resumable:

        - ``chunks/chunk-NNNNN.parquet``: the summary rows of each finished chunk, written
          atomically (temporary file, then rename), so a run killed at any point (``kill -9``
          included) loses at most its unfinished chunks; a re-run skips finished chunks and
          deletes stale ``*.tmp`` files;
        - ``histories/chunk-NNNNN.parquet``: the recorded channels in long format (columns
          ``variant, time_s, channel, index, value``; SI), if the scenario records any;
        - ``run.json``: the plan's fingerprint, the config, package versions and git revision.
          A re-run into a directory that holds a different plan raises ``ConfigError``.
      progress: a progress bar over variants with rate and ETA on stderr (only when stderr is a
        terminal), and a count by status at the end.
      client: a ``dask.distributed.Client``: each chunk becomes one task on its workers (see
        ``mjxleg.sweeps.distributed``).  ``None`` runs in this process.
      collect: return the summary; ``False`` returns ``None`` and keeps memory flat (results are
        then read back with ``mjxleg.load(out_dir)``).
      config: what to record in ``run.json`` as the configuration (``sweep_config`` passes the file).

    Returns:
      Tidy DataFrame, one row per variant in grid order: ``variant``, params and metrics in
      edge units, and ``status`` (``ok`` or why it failed: nan, exploded, penetration).
      A failed variant never stops its chunk or the sweep.

    Raises:
      ParamError: a bad grid, base or chunk size, before anything is compiled or simulated;
        ``ConfigError`` if ``out_dir`` holds another sweep.
    """
    scenario = scenario or Scenario()
    chunk_size = scenario.batch_size if chunk_size is None else chunk_size
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParamError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    cols = grid_columns(grid)
    base = base if base is not None else P.default_params(scenario.frontend, scenario.param_set)
    cols = float_columns(cols)
    check_plan(scenario, cols, base)
    base = jax.tree_util.tree_map(np.asarray, base)
    n = len(next(iter(cols.values())))
    nchunk = -(-n // chunk_size)
    spans = [(ci, ci * chunk_size, min((ci + 1) * chunk_size, n)) for ci in range(nchunk)]

    store = SweepDir(out_dir, bool(scenario.record)) if out_dir is not None else None
    executor = "in-process" if client is None else f"dask {getattr(client.scheduler, 'address', client)}"
    if store is not None:
        store.open(plan_fingerprint(scenario, cols, base, chunk_size), config, executor)
    frames: dict[int, pd.DataFrame] = {}
    counts: dict[str, int] = {}
    try:
        todo = []
        done = 0
        for ci, lo, hi in spans:
            if store is not None and store.is_done(ci):
                df = pd.read_parquet(store.chunk_path(ci), columns=None if collect else ["status"])
                if collect:
                    frames[ci] = df
                for k, c in df["status"].map(_status_key).value_counts().items():
                    counts[k] = counts.get(k, 0) + int(c)
                done += hi - lo
            else:
                todo.append((ci, lo, hi))
        from tqdm import tqdm

        bar = tqdm(total=n, initial=done, unit="variant", desc="mjxleg sweep", file=sys.stderr,
                   disable=None if progress else True, dynamic_ncols=True, smoothing=0.05)
        if client is None:
            results_it = local_chunks(scenario, cols, base, chunk_size, todo)
        else:
            from mjxleg.sweeps import distributed
            results_it = distributed.map_chunks(client, scenario, cols, base, chunk_size, todo)
        try:
            for ci, df, hist in results_it:
                if store is not None:
                    store.write(ci, df, hist)
                if collect:
                    frames[ci] = df
                for k, c in df["status"].map(_status_key).value_counts().items():
                    counts[k] = counts.get(k, 0) + int(c)
                bar.update(len(df))
        finally:
            bar.close()
            close = getattr(results_it, "close", None)
            if close is not None:
                close()
        if store is not None:
            store.finish(counts)
    finally:
        if store is not None:
            store.close()
    if progress:
        print(f"[mjxleg] done: {n} variants, status {counts}", file=sys.stderr, flush=True)
    if not collect:
        return None
    return pd.concat([frames[ci] for ci, _, _ in spans], ignore_index=True)


def sweep_config(config: str | Path | config_lib.StudyConfig, out_dir: str | Path | None = None, *, client=None,
                 progress: bool = True, collect: bool = True) -> pd.DataFrame | None:
    """Run a study configuration (a TOML file, see ``mjxleg.sweeps.config``) into ``out_dir``.

    The whole configuration is validated before anything is written or simulated.  Running the
    same configuration into the same ``out_dir`` again resumes it.

    Args:
      config: the ``.toml`` path, or a :class:`~mjxleg.sweeps.config.StudyConfig`.
      out_dir: the sweep directory (see ``sweep``); ``None`` keeps everything in memory.
      client: a ``dask.distributed.Client``, or ``None`` to run in this process.
      progress: progress bar (on a terminal) and the final count by status.
      collect: return the summary DataFrame (``False``: return ``None``).

    Returns:
      The summary, as ``sweep``.

    Raises:
      ConfigError: the configuration is invalid, or ``out_dir`` holds another sweep.

    Example:
      >>> df = sweep_config("studies/configs/buttock_mass_grid.toml", "out/bm")   # doctest: +SKIP
    """
    cfg = config if isinstance(config, config_lib.StudyConfig) else config_lib.load_config(config)
    return sweep(cfg.scenario, cfg.plan, chunk_size=cfg.chunk_size, base=cfg.base_params(), out_dir=out_dir,
                 progress=progress, client=client, collect=collect, config=cfg.record_dict())
