"""Public entry points: ``simulate``, ``sweep`` and ``sweep_config``."""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import os
import platform
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Iterator, Mapping

import jax
import numpy as np
import pandas as pd

from . import config as config_lib
from . import params as P
from . import results, rollout
from .errors import ParamError
from .scenario import Scenario

DEFAULT_CHUNK = config_lib.DEFAULT_CHUNK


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
    p = P.from_spec(scenario.frontend, params, "params", scenario.param_set)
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


# ----------------------------------------------------------------------------------------------
# Plans: a grid of SI parameter columns
# ----------------------------------------------------------------------------------------------
def _grid_columns(grid) -> dict[str, np.ndarray]:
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


def _float_columns(cols: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for k, v in cols.items():
        try:
            out[k] = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParamError(f"{k} must be a number or an array of numbers, got {v!r}") from None
    return out


def _check_plan(scenario: Scenario, cols: Mapping[str, np.ndarray], base: P.Params) -> None:
    """Validate a whole plan without building its batch: each varying column and the base."""
    P.validate(dataclasses.replace(base, **cols), scenario.hip_height)


def grid_to_params(scenario: Scenario, grid, base: P.Params | None = None) -> tuple[P.Params, int]:
    """A batched Params from a DataFrame or dict of equal-length arrays (SI parameter names)."""
    cols = _grid_columns(grid)
    n = len(next(iter(cols.values())))
    base = base if base is not None else P.default_params(scenario.frontend, scenario.param_set)
    batch = P.broadcast(base, n)
    batch = batch.replace(**cols)
    P.validate(batch, scenario.hip_height)
    return batch, n


# ----------------------------------------------------------------------------------------------
# One chunk: the unit of work, in-process or as a dask task
# ----------------------------------------------------------------------------------------------
def run_chunk(scenario: Scenario, columns: Mapping[str, np.ndarray], base: P.Params, chunk_size: int,
              start: int, *, validate: bool = True) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Simulate variants ``start .. start + m - 1`` of a plan in one compiled call.

    The chunk is padded to ``chunk_size`` by repeating its last row, so every chunk of a sweep
    has the same shape and reuses the same compiled rollout (``rollout.compiled_rollout`` is
    cached per process and Scenario: a dask worker compiles once).

    Args:
      scenario: the static structure.
      columns: the chunk's plan, name -> (m,) SI values, ``m <= chunk_size``.
      base: the Params every row starts from (unbatched).
      chunk_size: the compiled batch size.
      start: the variant number of the first row.
      validate: check the values (``False`` only for tests that inject NaN).

    Returns:
      (summary rows with ``variant`` first, time histories in long format or ``None`` when the
      scenario records nothing).
    """
    m = len(next(iter(columns.values())))
    if not 1 <= m <= chunk_size:
        raise ParamError(f"a chunk has {m} rows; allowed 1 to chunk_size = {chunk_size}")
    idx = np.arange(chunk_size).clip(max=m - 1)
    padded = {k: np.asarray(v)[idx] for k, v in columns.items()}
    if validate:
        batch, _ = grid_to_params(scenario, padded, base)
    else:
        batch = P.broadcast(base, chunk_size).replace(**padded)
    metrics, recs = rollout.compiled_rollout(scenario)(batch)
    variants = np.arange(start, start + m, dtype=np.int64)
    df = results.rows(batch, metrics).iloc[:m].copy()
    df.insert(0, "variant", variants)
    hist = results.history_rows(recs, variants) if scenario.record else None
    return df, hist


def _local_chunks(scenario, cols, base, chunk_size, todo, validate) -> Iterator:
    for ci, lo, hi in todo:
        df, hist = run_chunk(scenario, {k: v[lo:hi] for k, v in cols.items()}, base, chunk_size, lo,
                             validate=validate)
        yield ci, df, hist


# ----------------------------------------------------------------------------------------------
# The sweep directory: chunks/, histories/, run.json, .lock
# ----------------------------------------------------------------------------------------------
RUN_FORMAT = 1
VERSIONED_PACKAGES = ("mjxleg", "jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy", "pandas", "pyarrow", "scipy",
                      "dask", "distributed", "tqdm")
# test hook: seconds to wait between writing a chunk's temporary file and renaming it into place,
# so a test can SIGKILL a sweep with a half-finished chunk on disk
WRITE_DELAY_ENV = "MJXLEG_TEST_WRITE_DELAY_S"


def package_versions() -> dict:
    """Versions of Python and of the packages a result depends on (``None`` if not installed)."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_revision() -> tuple[str | None, bool | None]:
    """(``git rev-parse HEAD``, whether tracked files differ from it) of the mjxleg checkout, or (None, None)."""
    pkg = Path(__file__).resolve().parent
    try:
        top = subprocess.run(["git", "-C", str(pkg), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, timeout=10)
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != pkg.parent:
            return None, None   # an installed copy, not a checkout
        rev = subprocess.run(["git", "-C", str(pkg), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return None, None
        st = subprocess.run(["git", "-C", str(pkg), "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=10)
        return rev.stdout.strip(), (bool(st.stdout.strip()) if st.returncode == 0 else None)
    except (OSError, subprocess.SubprocessError):
        return None, None


def _plan_fingerprint(scenario: Scenario, cols: Mapping[str, np.ndarray], base: P.Params, chunk_size: int) -> dict:
    h = hashlib.sha256()
    for k in sorted(cols):
        h.update(k.encode())
        h.update(np.ascontiguousarray(cols[k], dtype=np.float64).tobytes())
    for k in P.FIELDS:
        h.update(k.encode())
        h.update(np.ascontiguousarray(np.asarray(getattr(base, k)), dtype=np.float64).tobytes())
    n = len(next(iter(cols.values())))
    fp = {"scenario": dataclasses.asdict(scenario), "chunk_size": chunk_size, "n_variants": n,
          "n_chunks": -(-n // chunk_size), "columns": list(cols), "plan_sha256": h.hexdigest()}
    return json.loads(json.dumps(fp))


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_atomic(df: pd.DataFrame, path: Path, delay: float = 0.0) -> None:
    """Write ``df`` to ``path`` so that ``path`` is either absent or complete, even under ``kill -9``."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        df.to_parquet(f, index=False)
        f.flush()
        os.fsync(f.fileno())
    if delay > 0:
        time.sleep(delay)
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _write_json_atomic(obj, path: Path) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2, default=str, allow_nan=False)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _SweepDir:
    """The on-disk layout of a persisted sweep (see ``sweep``)."""

    def __init__(self, out_dir: str | Path, record: bool):
        self.root = Path(out_dir)
        self.chunks = self.root / "chunks"
        self.histories = self.root / "histories" if record else None
        self.run_json = self.root / "run.json"
        self.lock = self.root / ".lock"
        self.info: dict | None = None

    def chunk_path(self, ci: int) -> Path:
        return self.chunks / f"chunk-{ci:05d}.parquet"

    def history_path(self, ci: int) -> Path:
        return self.histories / f"chunk-{ci:05d}.parquet"

    def is_done(self, ci: int) -> bool:
        return self.chunk_path(ci).exists() and (self.histories is None or self.history_path(ci).exists())

    def open(self, fingerprint: dict, config: dict | None, executor: str) -> None:
        """Take the lock, drop stale temporary files, and write or check ``run.json``."""
        self.root.mkdir(parents=True, exist_ok=True)
        self._acquire()
        try:
            for d in (self.chunks, self.histories, self.root):
                if d is not None and d.exists():
                    for tmp in d.glob("*.tmp"):
                        tmp.unlink(missing_ok=True)
            self.chunks.mkdir(exist_ok=True)
            if self.histories is not None:
                self.histories.mkdir(exist_ok=True)
            self._run_json(fingerprint, config, executor)
        except BaseException:
            self.close()
            raise

    def _acquire(self) -> None:
        me = {"host": socket.gethostname(), "pid": os.getpid(), "since": _now()}
        try:
            fd = os.open(self.lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                held = json.loads(self.lock.read_text())
            except (OSError, ValueError):
                held = {}
            if held.get("host") == me["host"] and isinstance(held.get("pid"), int) and held["pid"] != me["pid"] \
                    and _pid_alive(held["pid"]):
                raise ParamError(f"{self.root} is being written by another sweep (pid {held['pid']} since "
                                 f"{held.get('since')}); wait for it to finish, or use another output "
                                 "directory") from None
            if held.get("host") not in (None, me["host"]):
                raise ParamError(f"{self.root} is locked by a sweep on host {held['host']} (pid {held.get('pid')}); "
                                 f"if no sweep is running there, delete {self.lock} and run again") from None
            self.lock.write_text(json.dumps(me))   # stale: its process is gone (e.g. kill -9)
            return
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(me))

    def close(self) -> None:
        try:
            held = json.loads(self.lock.read_text())
            if held.get("pid") == os.getpid() and held.get("host") == socket.gethostname():
                self.lock.unlink()
        except (OSError, ValueError):
            pass

    def _run_json(self, fingerprint: dict, config: dict | None, executor: str) -> None:
        rev, dirty = git_revision()
        here = {"at": _now(), "versions": package_versions(), "git_revision": rev, "git_dirty": dirty,
                "executor": executor, "command": list(sys.argv)}
        if self.run_json.exists():
            try:
                info = json.loads(self.run_json.read_text())
            except (OSError, ValueError) as e:
                raise ParamError(f"{self.run_json} cannot be read ({e}); it was not written by this version of "
                                 "mjxleg, or is damaged: use another output directory") from None
            old = info.get("sweep", {})
            diff = [k for k in fingerprint if old.get(k) != fingerprint[k]]
            if diff:
                k = diff[0]
                a, b = old.get(k), fingerprint[k]
                if k == "scenario":
                    field = next(f for f in b if (a or {}).get(f) != b[f]) if isinstance(a, dict) else None
                    what = f"scenario.{field} changed: there {a.get(field)!r}, now {b[field]!r}" if field \
                        else "the scenario changed"
                elif k == "plan_sha256":
                    what = "the plan values changed (grid, sampling or base)"
                else:
                    what = f"{k} changed: there {a!r}, now {b!r}"
                raise config_lib.ConfigError(
                    f"{self.root} holds a different sweep ({what}); resume only with the same configuration, "
                    "or give another output directory", path=self.run_json)
            if any(self.chunk_path(i).exists() for i in range(fingerprint["n_chunks"])):
                first = info.get("started", {})
                for key, label in (("versions", "package versions"), ("git_revision", "git revision")):
                    if first.get(key) != here[key]:
                        warnings.warn(f"resuming {self.root} with other {label} than it was started with "
                                      f"(see run.json); finished chunks are kept as they are", stacklevel=3)
                info.setdefault("resumes", []).append(here)
            info["finished"] = None
        else:
            info = {"format": RUN_FORMAT, "sweep": fingerprint, "config": config, "started": here,
                    "resumes": [], "finished": None}
        self.info = info
        _write_json_atomic(info, self.run_json)

    def write(self, ci: int, df: pd.DataFrame, hist: pd.DataFrame | None, delay: float = 0.0) -> None:
        if self.histories is not None and hist is not None:
            _write_atomic(hist, self.history_path(ci))
        _write_atomic(df, self.chunk_path(ci), delay)   # the summary chunk is the "done" mark: last

    def finish(self, counts: dict) -> None:
        self.info["finished"] = {"at": _now(), "status_counts": counts}
        _write_json_atomic(self.info, self.run_json)


# ----------------------------------------------------------------------------------------------
# sweep
# ----------------------------------------------------------------------------------------------
def _status_key(s: str) -> str:
    return s.split(":")[0]


def sweep(scenario: Scenario | None, grid, *, chunk_size: int = DEFAULT_CHUNK, base: P.Params | None = None,
          out_dir: str | Path | None = None, progress: bool = True, client=None, collect: bool = True,
          config: dict | None = None, _unvalidated: bool = False) -> pd.DataFrame | None:
    """Run one variant per grid row, in fixed-size chunks of one compiled call each.

    Args:
      scenario: static structure (default ``Scenario()``).  Its ``record`` channels are saved as
        time histories when ``out_dir`` is given.
      grid: DataFrame or dict of equal-length arrays; columns are ``Params`` field names (SI).
      chunk_size: variants per compiled call.  The last chunk is padded, so every chunk has
        the same shape and nothing recompiles between chunks.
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
        ``mjxleg.distributed``).  ``None`` runs in this process.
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
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParamError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    cols = _grid_columns(grid)
    base = base if base is not None else P.default_params(scenario.frontend, scenario.param_set)
    cols = _float_columns(cols)
    if not _unvalidated:
        _check_plan(scenario, cols, base)
    base = jax.tree_util.tree_map(np.asarray, base)
    n = len(next(iter(cols.values())))
    nchunk = -(-n // chunk_size)
    spans = [(ci, ci * chunk_size, min((ci + 1) * chunk_size, n)) for ci in range(nchunk)]

    store = _SweepDir(out_dir, bool(scenario.record)) if out_dir is not None else None
    executor = "in-process" if client is None else f"dask {getattr(client.scheduler, 'address', client)}"
    if store is not None:
        store.open(_plan_fingerprint(scenario, cols, base, chunk_size), config, executor)
    delay = float(os.environ.get(WRITE_DELAY_ENV, "0") or 0)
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
        validate = not _unvalidated
        if client is None:
            results_it = _local_chunks(scenario, cols, base, chunk_size, todo, validate)
        else:
            from . import distributed
            results_it = distributed.map_chunks(client, scenario, cols, base, chunk_size, todo, validate)
        try:
            for ci, df, hist in results_it:
                if store is not None:
                    store.write(ci, df, hist, delay)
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
    """Run a study configuration (a TOML file, see ``mjxleg.config``) into ``out_dir``.

    The whole configuration is validated before anything is written or simulated.  Running the
    same configuration into the same ``out_dir`` again resumes it.

    Args:
      config: the ``.toml`` path, or a :class:`~mjxleg.config.StudyConfig`.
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
