"""The benchmark's other measurements: gradients, the calibration step, start-up, accuracy and the profile.

Those that need a fresh process (empty caches, float64) run ``python -m mjxleg.bench --probe NAME SPEC``
(:func:`probe_main`), which prints one JSON line.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mjxleg.bench.common import (
    ACCURACY_TOL,
    FINE_TIMESTEP,
    GRAD_BATCH,
    OUR_TIMESTEPS,
    REFERENCE_CHECK_TIMESTEP,
    REPEATS,
    max_relerr,
    pick_timestep,
    reference_check,
    timed_calls,
    variant_params,
)


def gradients(sc, batch: int = GRAD_BATCH) -> dict:
    """Gradients/s of a calibration loss (``calibrate.mse_rel`` over four seed-004 metrics against a
    reference variant) with respect to buttock mass and ligament stiffness scale, three ways:

    - ``grad_per_s_1``, ``grad_per_s_<batch>``: reverse mode, ``vmap`` of ``value_and_grad`` of the
      unbatched rollout with each step checkpointed (what this key always measured);
    - ``grad_forward_unbatched_per_s_<batch>``: forward mode as ``mjxleg.calibrate`` computes it today, the
      two tangents ``vmap``-ed over a ``jvp`` of the unbatched rollout, ``vmap``-ed over the variants;
    - ``grad_forward_batched_per_s_<batch>``: forward mode through the batched forward rollout
      (``rollout.run_batch``, the path sweeps run): one ``jvp`` per free parameter, its tangent set
      for every variant at once (the variants are independent), the two ``vmap``-ed.

    ``grad_per_s_batch64`` is the fastest of the three at the batch (``grad_method_batch64`` names it) and
    ``grad_methods_max_relerr`` the largest relative difference between their gradients."""
    import jax
    import jax.numpy as jnp

    from mjxleg import rollout
    from mjxleg.calibration import mse_rel
    from mjxleg.rollout import tracecache

    lm = sc.model()
    m0 = rollout.base_model(lm, sc)
    keys = ("femur_mid_moment", "tibia_up_moment", "acl_elongation", "pcl_elongation")
    base = variant_params(sc, 1)
    base = jax.tree_util.tree_map(lambda x: x[0], base)
    ref_p = base.replace(butt_mass=jnp.asarray(3.0, base.butt_mass.dtype))
    ref = jax.jit(lambda p: jnp.stack([rollout.run_one(lm, sc, m0, p)[0][k] for k in keys]))(ref_p)

    def loss(x, checkpoint=True):
        p = base.replace(butt_mass=x[0], lig_stiffness_scale=x[1])
        met, _ = rollout.run_one(lm, sc, m0, p, checkpoint=checkpoint)
        return mse_rel(jnp.stack([met[k] for k in keys]), ref)

    def forward_unbatched(x):
        along = lambda t: jax.jvp(lambda z: loss(z, False), (x,), (t,))  # noqa: E731
        val, dv = jax.vmap(along, out_axes=(None, 0))(jnp.eye(2, dtype=x.dtype))
        return val, dv

    def batched_losses(xb):
        pb = variant_params(sc, xb.shape[0]).replace(butt_mass=xb[:, 0], lig_stiffness_scale=xb[:, 1])
        met, _ = rollout.run_batch(lm, sc, m0, pb)
        return jax.vmap(mse_rel, in_axes=(0, None))(jnp.stack([met[k] for k in keys], -1), ref)

    def forward_batched(xb):
        basis = jnp.broadcast_to(jnp.eye(2, dtype=xb.dtype)[:, None, :], (2,) + xb.shape)
        val, dv = jax.vmap(lambda t: jax.jvp(batched_losses, (xb,), (t,)), out_axes=(None, 0))(basis)
        return val, dv.T

    def timed(f, x):
        # compile, one untimed call (its first execution costs more), then the median of REPEATS calls
        t = time.perf_counter()
        exe = tracecache.jit(f).lower(x).compile()
        comp = time.perf_counter() - t
        _, g = jax.block_until_ready(exe(x))
        runs, _ = timed_calls(lambda: jax.block_until_ready(exe(x)), REPEATS)
        return comp, float(np.median(runs)), np.asarray(g)

    out, grads = {}, {}
    for nb in (1, batch):
        x = jnp.stack([jnp.linspace(1.0, 6.0, nb), jnp.linspace(0.8, 1.2, nb)], -1).astype(ref.dtype)
        methods = {"reverse": jax.vmap(jax.value_and_grad(loss))}
        if nb == batch:
            methods.update(forward_unbatched=jax.vmap(forward_unbatched), forward_batched=forward_batched)
        for name, f in methods.items():
            comp, run, g = timed(f, x)
            prefix = "grad" if name == "reverse" else f"grad_{name}"
            out[f"{prefix}_compile_s_{nb}"] = comp
            out[f"{prefix}_per_s_{nb}"] = nb / run
            out[f"{prefix}_finite_{nb}"] = bool(np.all(np.isfinite(g)))
            grads[name] = g
    rates = {name: out[f"{'grad' if name == 'reverse' else f'grad_{name}'}_per_s_{batch}"] for name in grads}
    out["grad_method_batch64"] = max(rates, key=rates.get)
    out["grad_per_s_batch64"] = rates[out["grad_method_batch64"]]
    g0 = grads["reverse"]
    out["grad_methods_max_relerr"] = float(max(np.max(np.abs(g - g0)) / np.max(np.abs(g0)) for g in grads.values()))
    return out


def startup(out_dir: Path) -> dict:
    """Cold and warm wall time of ``mjxleg run quickstart`` (empty, then filled caches in one temporary folder).

    ``cold_start_s`` is the first run; ``warm_start_s`` the median of ``REPEATS`` later runs (all in
    ``warm_start_runs_s``), as every other timing of the bench: single warm runs here spread over
    3.8-5.8 s within minutes (2026-12-17)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, MJXLEG_CACHE_DIR=cache)

        def run(tag: str) -> float:
            t = time.perf_counter()
            p = subprocess.run([sys.executable, "-m", "mjxleg.cli", "run", "quickstart", "--out",
                                str(out_dir / f"startup_{tag}")], env=env, capture_output=True, text=True)
            if p.returncode != 0:
                raise RuntimeError(f"mjxleg run quickstart failed:\n{p.stderr[-3000:]}")
            return time.perf_counter() - t

        cold = run("cold")
        warm = [run("warm") for _ in range(REPEATS)]
    return dict(cold_start_s=cold, warm_start_s=float(np.median(warm)), warm_start_runs_s=warm)


def _probe(name: str, spec: dict, env: dict | None = None) -> dict:
    """Run probe ``name`` (:func:`probe_main`) in a fresh process; its JSON result."""
    p = subprocess.run([sys.executable, "-m", "mjxleg.bench", "--probe", name, json.dumps(spec)],
                       env=dict(os.environ, **(env or {})), capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"bench probe {name} failed:\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def study_metrics(x64: bool, timestep: float | None, duration: float | None = None, chunk_size: int = 8) -> dict:
    """The default study's peak metrics (seed-004 columns, one value per buttock mass), in a fresh process
    (float64 when ``x64``); ``timestep``/``duration`` replace the study's (s); ``chunk_size``: the sweep's."""
    return _probe("metrics", dict(timestep=timestep, duration=duration, chunk_size=chunk_size),
                  env={"JAX_ENABLE_X64": "1" if x64 else "0"})


def _metrics_probe(spec: dict) -> dict:
    import dataclasses

    from mjxleg.model import published
    from mjxleg.studies import quickstart
    from mjxleg.sweeps import runner

    spec = dict(spec)
    chunk = int(spec.pop("chunk_size", 8))
    sc = quickstart.scenario()
    sc = dataclasses.replace(sc, **{k: v for k, v in spec.items() if v is not None})
    df = runner.sweep(sc.batched(chunk), {"butt_mass": quickstart.masses()}, progress=False)
    return {c: df[c].tolist() for c in published.SEED004_METRICS}


def accuracy(candidates=OUR_TIMESTEPS, fine: float = FINE_TIMESTEP, tol: float = ACCURACY_TOL,
             duration: float | None = None, finer: float = REFERENCE_CHECK_TIMESTEP) -> dict:
    """Our side of "equal accuracy": each candidate timestep's largest relative change of the study's peak
    metrics against our run at ``fine`` (``max_relerr_vs_fine`` at the chosen ``timestep_s``, the largest
    candidate within ``tol``), the reference checked against a run at ``finer`` (``common.reference_check``),
    and, at the default timestep, float32 against float64 and the change when the timestep is halved."""
    from mjxleg import constants as C

    default = float(C.DEFAULT_TIMESTEP)
    ref = study_metrics(False, fine, duration)
    runs = {dt: study_metrics(False, dt, duration) for dt in candidates}
    errors, worst = {}, {}
    for dt, m in runs.items():
        errors[dt], worst[dt] = max_relerr(m, ref)
    dt, ok = pick_timestep(errors, tol)
    check = reference_check(runs, ref, study_metrics(False, finer, duration))
    f32 = runs[default] if default in runs else study_metrics(False, default, duration)
    half = runs[default / 2] if default / 2 in runs else study_metrics(False, default / 2, duration)
    e64, w64 = max_relerr(f32, study_metrics(True, default, duration))
    edt, wdt = max_relerr(f32, half)
    return dict(timestep_s=dt, max_relerr_vs_fine=errors[dt], worst_metric_vs_fine=worst[dt], within_tol=ok,
                relerr_by_timestep={str(k): v for k, v in errors.items()}, fine_timestep_s=fine, **check,
                float32_vs_float64_max_relerr=e64, float32_vs_float64_worst_metric=w64,
                dt_halving_max_relerr=edt, dt_halving_worst_metric=wdt)


def calibration_step(evaluations: int = 3, quick: bool = False) -> dict:
    """One step of the seed-004 full-body fit (``studies.seed004_fit``: ``calibration.lsq.calibrate_batched``),
    in a fresh process with empty caches.

    A step of that fit is one batched call: both cases at the current values and at a forward-difference
    step along each free parameter (batch ``2 x (5 + 1) = 12``), which gives the residuals and their
    Jacobian together.  ``calib_step_s`` is the median call after the first, ``calib_compile_s`` the first
    call's excess over it (tracing and compiling the full body's batched rollout).  ``quick``: the fit's
    10 ms version."""
    with tempfile.TemporaryDirectory() as cache:
        return _probe("calibration", dict(evaluations=evaluations, quick=quick), env={"MJXLEG_CACHE_DIR": cache})


def _calibration_probe(spec: dict) -> dict:
    from mjxleg.calibration.lsq import calibrate_batched
    from mjxleg.model import params as P
    from mjxleg.model import published
    from mjxleg.studies import seed004_fit as S

    p0 = P.stack([S.case_params(s) for s in S.FIT_SHAPES])
    sc = S.scenario(quick=bool(spec.get("quick")))
    r = calibrate_batched(sc, p0, free=S.FREE, reference=S.reference_rows(published.seed004_tables()),
                          bounds=S.BOUNDS, starts=S.STARTS[:1], max_nfev=int(spec["evaluations"]), fd_step=S.FD_STEP,
                          verbose=False)
    calls = r.history["call_s"].to_numpy()
    step = float(np.median(calls[1:]))
    return dict(calib_step_s=step, calib_compile_s=float(calls[0] - step), calib_batch=r.batch_size,
                calib_evaluations=len(calls), calib_setup=sc.setup, calib_duration_s=sc.duration,
                calib_method="forward differences in one batched rollout per step (calibration.lsq)")


def cold_simulate() -> dict:
    """A new user's first calls, in a fresh process with empty caches: ``mjxleg.simulate`` on a new Scenario
    (``cold_simulate_s``), then sweeps of 8 and of 20 variants on it (``sweep_N_programs``/``_executables``: what
    each obtained, traced, compiled or loaded from a cache; 0 when they share simulate's program), then
    ``simulate`` again (``warm_simulate_s``, the median of ``REPEATS``; ``simulate_after_sweep_*``).
    ``recompile_on_new_batch_size``: the second sweep obtained a program or an executable."""
    with tempfile.TemporaryDirectory() as cache:
        return _probe("cold", {}, env={"MJXLEG_CACHE_DIR": cache})


README = Path(__file__).resolve().parents[2] / "README.md"   # the checkout's README (absent in a wheel install)


def readme_example(readme: Path = README) -> str:
    """The README's Python example: its first fenced ``python`` block, as it stands.

    Raises:
      FileNotFoundError: no README beside the package (an installed wheel); ValueError: it has no python block.
    """
    text = readme.read_text()
    start = text.find("```python\n")
    if start < 0:
        raise ValueError(f"{readme} has no ```python block")
    start += len("```python\n")
    return text[start:text.index("```", start)]


def cold_readme_example(readme: Path = README) -> dict:
    """What a newcomer waits: a fresh interpreter with empty caches runs the README's Python example end to end, in
    an empty working folder (``cold_readme_example_s``, the wall time of the whole process, its start and imports
    included).  ``None`` where the README is not beside the package."""
    try:
        code = readme_example(readme)
    except FileNotFoundError:
        return dict(cold_readme_example_s=None)
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
        t = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", code], cwd=work, capture_output=True, text=True,
                           env=dict(os.environ, MJXLEG_CACHE_DIR=cache))
        wall = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"the README's Python example failed:\n{p.stderr[-3000:]}")
    return dict(cold_readme_example_s=wall)


def _cold_probe(spec: dict) -> dict:
    t0 = time.perf_counter()
    import jax

    import mjxleg
    from mjxleg.rollout import tracecache

    mjxleg.enable_caches()
    t_import = time.perf_counter() - t0
    sc = mjxleg.Scenario()
    t = time.perf_counter()
    mjxleg.simulate(sc, butt_mass=2.0)
    t_sim = time.perf_counter() - t
    compiles = []
    jax.monitoring.register_event_listener(
        lambda name, **kw: compiles.append(name) if name == "/jax/compilation_cache/compile_requests_use_cache"
        else None)
    out = dict(cold_import_s=t_import, cold_simulate_s=t_sim)

    def obtained() -> tuple[int, int]:   # programs (traced or loaded) and executables so far in this process
        return tracecache.STATS["traced"] + tracecache.STATS["loaded"], len(compiles)

    for n in (8, 20):
        programs, executables = obtained()
        t = time.perf_counter()
        mjxleg.sweep(sc, {"butt_mass": np.linspace(0.0, 7.0, n)}, progress=False)
        out[f"sweep_{n}_s"] = time.perf_counter() - t
        out[f"sweep_{n}_programs"] = obtained()[0] - programs
        out[f"sweep_{n}_executables"] = obtained()[1] - executables
    out["recompile_on_new_batch_size"] = bool(out["sweep_20_programs"] or out["sweep_20_executables"])
    programs, executables = obtained()
    runs, _ = timed_calls(lambda: mjxleg.simulate(sc, butt_mass=3.0), REPEATS)
    out["warm_simulate_s"] = float(np.median(runs))          # a simulate after the sweeps: one padded block
    out["warm_simulate_runs_s"] = runs
    out["simulate_after_sweep_programs"] = obtained()[0] - programs
    out["simulate_after_sweep_executables"] = obtained()[1] - executables
    return out


PROBES = {"metrics": _metrics_probe, "calibration": _calibration_probe, "cold": _cold_probe}


def probe_main(name: str, spec: dict) -> None:
    print(json.dumps(PROBES[name](spec), default=float))


def profile(sc, n: int = 1024, steps: int = 50, top: int = 12) -> list:
    """The most expensive XLA operations of ``steps`` steps of ``n`` variants (jax.profiler)."""
    import collections
    import dataclasses
    import glob
    import gzip

    import jax

    from mjxleg import rollout

    scp = dataclasses.replace(sc, duration=steps * sc.timestep)
    pb = variant_params(scp, n)
    f = rollout.compiled_rollout(scp)
    jax.block_until_ready(f(pb))
    with tempfile.TemporaryDirectory() as tmp:
        with jax.profiler.trace(tmp, create_perfetto_trace=True):
            jax.block_until_ready(f(pb))
        files = glob.glob(f"{tmp}/**/*.trace.json.gz", recursive=True)
        if not files:
            return []
        ev = json.load(gzip.open(files[0]))
    evs = ev["traceEvents"] if isinstance(ev, dict) else ev
    tot = collections.Counter()
    for e in evs:
        name = e.get("name", "")
        if e.get("ph") == "X" and not name.startswith(("$", "Thunk", "Slinky")):
            tot[name] += e.get("dur", 0)
    total = sum(tot.values())
    return [dict(op=k, us_per_step=v / steps, share=v / total) for k, v in tot.most_common(top)]


def versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("mjxleg", "jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


