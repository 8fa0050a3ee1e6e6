"""A sweep's folder on disk: the run record, chunk files written atomically, the lock, resume."""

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
import warnings
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.sweeps import config as config_lib

# ----------------------------------------------------------------------------------------------
# The sweep directory: chunks/, histories/, run.json, .lock
# ----------------------------------------------------------------------------------------------
RUN_FORMAT = 1
VERSIONED_PACKAGES = ("mjxleg", "jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy", "pandas", "pyarrow", "scipy",
                      "dask", "distributed", "tqdm")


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
    pkg = Path(__file__).resolve().parents[1]   # the mjxleg package (this module is mjxleg/sweeps/store.py)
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


def plan_fingerprint(scenario: Scenario, cols: Mapping[str, np.ndarray], base: P.Params, chunk_size: int) -> dict:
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


def _write_atomic(df: pd.DataFrame, path: Path) -> None:
    """Write ``df`` to ``path`` so that ``path`` is either absent or complete, even under ``kill -9``."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        df.to_parquet(f, index=False)
        f.flush()
        os.fsync(f.fileno())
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


class SweepDir:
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

    def write(self, ci: int, df: pd.DataFrame, hist: pd.DataFrame | None) -> None:
        if self.histories is not None and hist is not None:
            _write_atomic(hist, self.history_path(ci))
        _write_atomic(df, self.chunk_path(ci))   # the summary chunk is the "done" mark: last

    def finish(self, counts: dict) -> None:
        self.info["finished"] = {"at": _now(), "status_counts": counts}
        _write_json_atomic(self.info, self.run_json)
