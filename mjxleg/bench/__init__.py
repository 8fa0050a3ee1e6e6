"""``mjxleg bench --out DIR``: throughput, start-up, memory, gradients and accuracy on this machine.

Everything is measured on the default study's impact (``studies/quickstart``: the seed-004
isolated Chinese 50th-male limb at 40 km/h into the Shape 1 front-end, 50 ms at the default
timestep, buttock mass cycling 0-7 kg over the variants) and written to ``DIR/bench.json``:

- ``mjxleg_sims_per_s``: the batched forward sweep in its best layout, one single-threaded XLA
  worker process per core (each pinned to its core, the variants split between them), at the
  largest size of ``sizes`` (1024 variants or more); the in-process multi-threaded number too;
- ``mujoco_c_sims_per_s``: native MuJoCo C (``mujoco.rollout``, one thread per core) on the
  closest native model: the same MJCF, ligaments as tendon springs with a dead band, bone
  bending hinges and the knee's soft tissue as joint springs, and the front-end and condyles as
  MuJoCo contacts (explicit pairs, stiffness from our characteristics), no rupture;
- ``ratio`` = ours / native at the same size, on the same cores, in the same run: the median of
  ``PAIRS`` ratios of back-to-back runs (and ``mjxleg_sims_per_s``/``mujoco_c_sims_per_s`` the
  medians of their sides), as this shared machine's speed drifts;
- ``compile_s`` (trace and compile of one chunk into empty caches, in the first worker at
  ``rss_variants``; ``compile_s_in_process`` may be a cache hit), ``peak_rss_mb`` (all worker
  processes together, at ``rss_variants``, as a first run: empty caches),
  ``grad_per_s_1`` and ``grad_per_s_batch64`` (the calibration loss with respect to buttock
  mass and ligament stiffness scale; at the batch, the fastest of reverse mode, forward mode as
  ``mjxleg.calibrate`` runs it, and forward mode through the batched rollout: ``probes.gradients``),
  ``cold_start_s``/``warm_start_s`` (``mjxleg run quickstart`` with empty and with filled persistent
  caches: JAX's compiled executables and ``mjxleg.rollout.tracecache``'s traced programs; the warm one the
  median of 3 runs, each in ``warm_start_runs_s``), ``sims_per_s_1e3``
  and ``sims_per_s_1e5`` (cost growth; ``None`` when a size above ``growth_max`` was skipped),
  ``float32_vs_float64_max_relerr`` and ``dt_halving_max_relerr`` over the study's peak metrics,
  ``device_kind`` and ``versions``, and a ``profile`` of the step's most expensive XLA operations;
- equal accuracy (``common.FINE_TIMESTEP``, ``common.ACCURACY_TOL``): ``timestep_s``, the timestep ours is
  timed at, the largest of ``OUR_TIMESTEPS`` whose peak metrics stay within 1 % of our own 6.25 µs run
  (``max_relerr_vs_fine``, ``relerr_by_timestep``, ``within_tol``); ``native_timestep_s`` and
  ``native_max_relerr_vs_fine`` the same for native MuJoCo C over ``NATIVE_TIMESTEPS`` (its peak metrics
  from sensors, ``native.native_metrics``); each side's reference checked against its own run at
  ``common.REFERENCE_CHECK_TIMESTEP`` (3.125 µs): ``fine_vs_finer_max_relerr`` and
  ``relerr_vs_finer_by_timestep`` (every candidate against the finer run), ``native_``-prefixed for native;
- ``calib_step_s`` and ``calib_compile_s``: one step of the seed-004 full-body fit and the compile
  before it, in a fresh process with empty caches (``probes.calibration_step``), with ``calib_batch``;
- ``cold_readme_example_s``: a fresh interpreter with empty caches runs the README's Python example end to end
  (``probes.cold_readme_example``): what a newcomer waits.
- ``cold_simulate_s``: ``mjxleg.simulate`` on a new Scenario in a fresh process with empty caches, and
  ``recompile_on_new_batch_size``: whether a second sweep of another number of variants on it obtained
  a new program (``probes.cold_simulate``).

The parts live in ``common`` (the impact, its variants, the settings), ``workers`` (our forward sweep),
``native`` (the MuJoCo C baseline) and ``probes`` (the rest); ``python -m mjxleg.bench`` runs a worker
or a probe process.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from mjxleg.bench.common import (
    ACCURACY_TOL,
    CHUNK,
    FINE_TIMESTEP,
    GRAD_BATCH,
    GROWTH,
    MASSES,
    NATIVE_TIMESTEPS,
    NATIVE_TIMESTEPS_ALSO,
    OUR_TIMESTEPS,
    PAIRS,
    REFERENCE_CHECK_TIMESTEP,
    REPEATS,
    RSS_VARIANTS,
    SIZES,
    cores,
    log,
    max_relerr,
    reference_check,
    scenario,
    timestep_tag,
    variant_params,
)
from mjxleg.bench.native import native_accuracy, native_metrics, native_models, native_run
from mjxleg.bench.probes import (
    accuracy,
    calibration_step,
    cold_readme_example,
    cold_simulate,
    gradients,
    profile,
    startup,
    study_metrics,
    versions,
)
from mjxleg.bench.workers import first_run_workers, forward_in_process, forward_workers, peak_rss_mb

__all__ = ["ACCURACY_TOL", "CHUNK", "FINE_TIMESTEP", "GRAD_BATCH", "GROWTH", "MASSES", "NATIVE_TIMESTEPS",
           "NATIVE_TIMESTEPS_ALSO", "OUR_TIMESTEPS", "PAIRS", "REFERENCE_CHECK_TIMESTEP", "REPEATS", "RSS_VARIANTS",
           "SIZES", "accuracy", "calibration_step", "cold_readme_example", "cold_simulate", "first_run_workers",
           "forward_in_process", "forward_workers", "gradients", "max_relerr", "native_accuracy", "native_metrics",
           "native_models", "native_run", "peak_rss_mb", "plot", "print_table", "profile", "reference_check", "run",
           "scenario", "startup", "study_metrics", "variant_params", "versions"]


def run(out_dir: str | Path, *, sizes=SIZES, growth=GROWTH, growth_max: int = max(GROWTH),
        rss_variants: int = RSS_VARIANTS, quick: bool = False) -> dict:
    """Run the whole benchmark and write ``out_dir/bench.json``; returns the dict.

    ``quick``: tiny sizes and a 5 ms impact, to check that every part runs (its numbers mean nothing)."""
    import dataclasses

    import jax

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    reps = REPEATS
    duration = None
    if quick:
        sizes, growth, growth_max, rss_variants, reps, duration = (1, 8), (16,), 16, 16, 1, 0.005
    sc = scenario() if duration is None else scenario(duration=duration)
    res: dict = dict(study="quickstart", duration_s=sc.duration, default_timestep_s=sc.timestep,
                     device_kind=jax.devices()[0].device_kind, platform=jax.devices()[0].platform,
                     cores=cores(),
                     versions=versions())
    t_all = time.perf_counter()
    # equal accuracy first: it picks the timestep each side is timed at
    log(f"accuracy: ours at {OUR_TIMESTEPS} s against {FINE_TIMESTEP} s (checked at {REFERENCE_CHECK_TIMESTEP} s), "
        "float64, halved timestep")
    res.update(accuracy(duration=duration))
    log(f"accuracy: native MuJoCo C at {NATIVE_TIMESTEPS} s against {FINE_TIMESTEP} s "
        f"(checked at {REFERENCE_CHECK_TIMESTEP} s)")
    acc_native = native_accuracy(sc)
    res.update({k: v for k, v in acc_native.items() if k != "native_fine_metrics"})
    kw = {} if duration is None else {"duration": duration}
    if res["timestep_s"] != sc.timestep:
        kw["timestep"] = res["timestep_s"]
    sc = dataclasses.replace(sc, **kw)
    res["nstep"] = sc.nstep
    fwd = {}
    for n in sizes:
        log(f"forward sweep, {n} variants")
        fwd[str(n)] = dict(in_process=forward_in_process(sc, n, repeat=reps)) if n <= 1024 else {}
        if n == rss_variants:
            fwd[str(n)]["workers"] = first_run_workers(n, reps, kw)
        elif n >= 256 or quick:
            fwd[str(n)]["workers"] = forward_workers(kw, n, repeats=reps)
    res["forward"] = fwd
    big = [n for n in sizes if n >= 1024] or [max(sizes)]
    n_ref = big[0]
    layouts = fwd[str(n_ref)]
    best_layout = max(layouts, key=lambda k: layouts[k]["sims_per_s"])
    res["mjxleg_sims_per_s_variants"] = n_ref
    res["mjxleg_layout"] = best_layout
    log(f"peak memory and compile time of a first run, {rss_variants} variants")
    rss = fwd[str(rss_variants)]["workers"] if str(rss_variants) in fwd else first_run_workers(rss_variants, 1, kw)
    res["peak_rss_mb"] = rss["peak_rss_mb"]
    res["peak_rss_variants"] = rss["n"]
    # the worker that traced and compiled into empty caches; the in-process compiles above may
    # have hit the persistent caches
    res["compile_s"] = rss["compile_s"]
    res["compile_s_in_process"] = layouts["in_process"]["compile_s"]
    # ours and native, one after the other, PAIRS times: this shared machine's speed drifts by up to
    # ~40 % within minutes, so each ratio compares runs seconds apart; the keys take the medians
    npairs = PAIRS if not quick else 1
    log(f"ours ({sc.timestep:g} s) and native MuJoCo C ({res['native_timestep_s']:g} s), {n_ref} variants, "
        f"{npairs} interleaved pairs")
    built = native_models(sc)
    pairs = []
    for _ in range(npairs):
        ours = (forward_workers(kw, n_ref) if best_layout == "workers" else forward_in_process(sc, n_ref))
        nat = native_run(sc, n_ref, built=built, timestep=res["native_timestep_s"])
        pair = dict(mjxleg_sims_per_s=ours["sims_per_s"], mujoco_c_sims_per_s=nat["sims_per_s"],
                    ratio=ours["sims_per_s"] / nat["sims_per_s"])
        for dt in NATIVE_TIMESTEPS_ALSO:   # native at a named step, whatever its accuracy there
            also = native_run(sc, n_ref, built=built, timestep=dt)
            pair[f"mujoco_c_sims_per_s_at_{timestep_tag(dt)}"] = also["sims_per_s"]
            pair[f"ratio_native_at_{timestep_tag(dt)}"] = ours["sims_per_s"] / also["sims_per_s"]
        pairs.append(pair)
    res["pairs"] = pairs
    res["native"] = nat
    for key in pairs[0]:
        res[key] = float(np.median([pr[key] for pr in pairs]))
    log("cost growth")
    grow = {}
    for n in growth:
        if n > growth_max:
            grow[str(n)] = None
            continue
        grow[str(n)] = forward_workers(kw, n, repeats=reps if n * reps <= 10_000 else 1)
    res["growth"] = grow
    res["sims_per_s_1e3"] = (grow.get("1000") or {}).get("sims_per_s")
    res["sims_per_s_1e5"] = (grow.get("100000") or {}).get("sims_per_s")
    dur = {}
    for d in ((0.025, 0.1) if not quick else ()):
        r = forward_workers(dict(kw, duration=d), 1024)
        dur[str(d)] = dict(sims_per_s=r["sims_per_s"], steps_per_s=r["sims_per_s"] * round(d / sc.timestep))
    res["duration_growth"] = dur
    log("gradients")
    res.update(gradients(sc, batch=GRAD_BATCH if not quick else 2))
    log("calibration step: the seed-004 full-body fit, fresh process, empty caches")
    res.update(calibration_step(quick=quick))
    log("start-up: mjxleg run quickstart, cold and warm; mjxleg.simulate cold, then two sweeps")
    res.update(startup(out))
    res.update(cold_simulate())
    log("the README's Python example, fresh process, empty caches")
    res.update(cold_readme_example())
    log("profile")
    res["profile"] = profile(sc, n=1024 if not quick else 8, steps=50 if not quick else 5)
    res["bench_wall_s"] = time.perf_counter() - t_all
    (out / "bench.json").write_text(json.dumps(res, indent=2, default=float))
    plot(res, out / "bench.png")
    print_table(res)
    return res


def plot(res: dict, path: Path) -> None:
    """Throughput against the number of variants: our layouts, and native MuJoCo C."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.subplots()
    for layout, style in (("in_process", "o-"), ("workers", "s-")):
        pts = sorted((int(n), r[layout]["sims_per_s"]) for n, r in res.get("forward", {}).items() if layout in r)
        pts += sorted((int(n), r["sims_per_s"]) for n, r in (res.get("growth") or {}).items()
                      if r and layout == "workers" and int(n) > max(int(k) for k in res["forward"]))
        if pts:
            label = {"in_process": "mjxleg, one process, all XLA threads",
                     "workers": "mjxleg, one 1-thread worker per core"}[layout]
            ax.plot(*zip(*pts), style, label=label)
    nat = res.get("native")
    if nat:   # the median over the interleaved pairs, as in ``mujoco_c_sims_per_s``
        ax.plot([nat["n"]], [res.get("mujoco_c_sims_per_s", nat["sims_per_s"])], "k*", ms=12,
                label=f"native MuJoCo C, {nat['nthread']} threads")
    ax.set_xscale("log")
    ax.set_xlabel("variants")
    ax.set_ylabel("simulations per second (50 ms impacts)")
    ax.set_title(f"{res.get('device_kind')}, {res.get('cores')} cores")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def print_table(res: dict) -> None:
    rows = [("forward sweep (best layout), sims/s", res.get("mjxleg_sims_per_s")),
            ("native MuJoCo C, sims/s", res.get("mujoco_c_sims_per_s")), ("ratio", res.get("ratio")),
            *((f"  ratio with native at {dt:g} s", res.get(f"ratio_native_at_{timestep_tag(dt)}"))
              for dt in NATIVE_TIMESTEPS_ALSO),
            ("compile, s", res.get("compile_s")), ("gradients/s, 1 variant", res.get("grad_per_s_1")),
            ("gradients/s, batch of 64, reverse mode", res.get(f"grad_per_s_{GRAD_BATCH}")),
            ("gradients/s, batch of 64, forward as calibrate", res.get(f"grad_forward_unbatched_per_s_{GRAD_BATCH}")),
            ("gradients/s, batch of 64, forward, batched", res.get(f"grad_forward_batched_per_s_{GRAD_BATCH}")),
            ("cold start, s", res.get("cold_start_s")), ("warm start, s", res.get("warm_start_s")),
            (f"peak RSS at {res.get('peak_rss_variants')} variants, MB", res.get("peak_rss_mb")),
            ("sims/s at 1e3 variants", res.get("sims_per_s_1e3")),
            ("sims/s at 1e5 variants", res.get("sims_per_s_1e5")),
            ("float32 vs float64, max rel. err", res.get("float32_vs_float64_max_relerr")),
            ("dt halving, max rel. err", res.get("dt_halving_max_relerr")),
            ("our timestep, s", res.get("timestep_s")),
            (f"  max rel. err against our {FINE_TIMESTEP:g} s run", res.get("max_relerr_vs_fine")),
            (f"  our {FINE_TIMESTEP:g} s run against our {REFERENCE_CHECK_TIMESTEP:g} s run",
             res.get("fine_vs_finer_max_relerr")),
            ("native timestep, s", res.get("native_timestep_s")),
            (f"  max rel. err against native's {FINE_TIMESTEP:g} s run", res.get("native_max_relerr_vs_fine")),
            (f"  native's {FINE_TIMESTEP:g} s run against its {REFERENCE_CHECK_TIMESTEP:g} s run",
             res.get("native_fine_vs_finer_max_relerr")),
            ("calibration step (seed-004 full body), s", res.get("calib_step_s")),
            ("  its compile, empty caches, s", res.get("calib_compile_s")),
            ("mjxleg.simulate, new Scenario, empty caches, s", res.get("cold_simulate_s")),
            ("README's Python example, fresh process, empty caches, s", res.get("cold_readme_example_s"))]
    print(f"mjxleg bench on {res.get('device_kind')} ({res.get('cores')} cores), {res.get('nstep')} steps per sim")
    for name, v in rows:
        print(f"  {name:44s} {'-' if v is None else format(v, '.4g')}")
    for n, r in res.get("forward", {}).items():
        print(f"  {n:>6s} variants: " + ", ".join(f"{k} {v['sims_per_s']:.1f} sims/s" for k, v in r.items()))
    print(f"  recompile on a new batch size: {res.get('recompile_on_new_batch_size')}")
    if res.get("pairs"):
        print("  interleaved pairs (ours / native sims/s): "
              + ", ".join(f"{p['mjxleg_sims_per_s']:.0f}/{p['mujoco_c_sims_per_s']:.0f}" for p in res["pairs"]))
