"""The forward sweep's timings: in this process, and one single-threaded, core-pinned worker process per core."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mjxleg.bench.common import CHUNK, core_ids, cores, scenario, timed_calls, variant_params


def forward_in_process(sc, n: int, repeat: int = 1) -> dict:
    """Compile and time ``n`` variants in this process (all XLA threads); the median of ``repeat`` runs."""
    import jax

    from mjxleg import rollout

    pb = variant_params(sc, n)
    t = time.perf_counter()
    exe = rollout.compiled_rollout(sc).lower(pb).compile()
    compile_s = time.perf_counter() - t
    runs, out = timed_calls(lambda: jax.block_until_ready(exe(pb)), repeat)
    nan = int(np.sum(~np.isfinite(np.asarray(out[0]["bumper_force"]))))
    run_s = float(np.median(runs))
    return dict(n=n, compile_s=compile_s, run_s=run_s, runs_s=runs, sims_per_s=n / run_s, nan=nan)


def worker_main(spec: dict) -> None:
    """One worker process: pin to its core, compile its chunk shape, wait for all, run, report."""
    if spec.get("core") is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {spec["core"]})
    import jax

    from mjxleg import rollout
    from mjxleg.rollout import tracecache

    sc = scenario(**spec.get("scenario", {}))
    n, chunk, start = spec["n"], spec["chunk"], spec["start"]
    t = time.perf_counter()
    exe = rollout.compiled_rollout(sc).lower(variant_params(sc, chunk)).compile()
    compile_s = time.perf_counter() - t
    chunks = [variant_params(sc, chunk, start + lo) for lo in range(0, n, chunk)]
    Path(spec["ready"]).touch()
    while not Path(spec["go"]).exists():
        time.sleep(0.01)
    runs = []
    for _ in range(spec.get("repeats", 1)):
        t = time.perf_counter()
        nan = 0
        for pb in chunks:
            out = jax.block_until_ready(exe(pb))
            nan += int(np.sum(~np.isfinite(np.asarray(out[0]["bumper_force"]))))
        runs.append(time.perf_counter() - t)
    print(json.dumps(dict(n=len(chunks) * chunk, compile_s=compile_s, runs_s=runs, peak_rss_mb=peak_rss_mb(),
                          nan=nan, programs=dict(tracecache.STATS))))


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB: ``VmHWM`` of ``/proc/self/status`` where there is one.

    Not ``getrusage``'s ``ru_maxrss``: on Linux it survives ``fork`` and ``exec``, so a worker
    started by a large parent reports the parent's size (the first bench, with 2150 MB for every
    worker, read the parent's)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def forward_workers(sc_kw: dict, n: int, workers: int | None = None, chunk: int = CHUNK,
                    cache_dir: str | None = None, repeats: int = 1) -> dict:
    """``n`` variants split over one single-threaded, core-pinned worker process per core.

    The first worker traces and compiles alone; the others start once it is ready and load its
    program and executable from the persistent caches (``mjxleg.rollout.tracecache`` and JAX's).  An XLA
    compile of the unrolled step peaks at ~2.1 GB, loading one at ~1.0 GB, so the processes'
    summed peak grows by a loading worker, not a compile, per extra core.  ``cache_dir`` (for
    example an empty folder, to measure a first run) replaces ``MJXLEG_CACHE_DIR``.  With
    ``repeats`` > 1 every worker runs its variants that many times; a repeat's time is the slowest
    worker's, and ``sims_per_s`` is from the median repeat.
    """
    workers = workers or cores()
    per = int(np.ceil(n / workers))
    chunk = min(chunk, 1 << (per - 1).bit_length())   # power-of-two chunks: the shapes other sizes compiled
    per = int(np.ceil(per / chunk) * chunk)
    env = dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false"
                                      " intra_op_parallelism_threads=1").strip())
    if cache_dir is not None:
        env["MJXLEG_CACHE_DIR"] = str(cache_dir)
    with tempfile.TemporaryDirectory() as tmp:
        go = Path(tmp) / "go"
        procs, readies = [], []
        ids = core_ids()

        def wait_ready():
            while not all(r.exists() for r in readies):
                if any(p.poll() not in (None, 0) for p in procs):
                    return
                time.sleep(0.05)

        for w in range(workers):
            ready = Path(tmp) / f"ready{w}"
            readies.append(ready)
            spec = dict(n=per, chunk=chunk, start=w * per, core=ids[w % len(ids)], scenario=sc_kw,
                        ready=str(ready), go=str(go), repeats=repeats)
            procs.append(subprocess.Popen([sys.executable, "-m", "mjxleg.bench", "--worker", json.dumps(spec)],
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True))
            if w == 0:
                wait_ready()   # the first worker fills the caches the others load from
        wait_ready()
        go.touch()
        outs = []
        for p in procs:
            so, se = p.communicate()
            if p.returncode != 0:
                raise RuntimeError(f"bench worker failed:\n{se[-3000:]}")
            outs.append(json.loads(so.strip().splitlines()[-1]))
    total = sum(o["n"] for o in outs)
    runs = [max(r) for r in zip(*(o["runs_s"] for o in outs))]
    run_s = float(np.median(runs))
    return dict(n=total, workers=workers, chunk=chunk, compile_s=outs[0]["compile_s"],
                load_s=max((o["compile_s"] for o in outs[1:]), default=None), run_s=run_s, runs_s=runs,
                sims_per_s=total / run_s, peak_rss_mb=sum(o["peak_rss_mb"] for o in outs),
                peak_rss_mb_per_worker=[o["peak_rss_mb"] for o in outs], nan=sum(o["nan"] for o in outs),
                programs=[o["programs"] for o in outs])


def first_run_workers(n: int, repeats: int, sc_kw: dict | None = None) -> dict:
    """``forward_workers`` into empty caches, as a first run: its peak memory and compile time."""
    with tempfile.TemporaryDirectory() as cache:
        return forward_workers(sc_kw or {}, n, cache_dir=cache, repeats=repeats)


