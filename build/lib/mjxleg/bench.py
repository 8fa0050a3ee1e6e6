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
  mass and ligament stiffness scale), ``cold_start_s``/``warm_start_s`` (``mjxleg run
  quickstart`` with empty and with filled persistent caches: JAX's compiled executables and
  ``mjxleg.rollout.tracecache``'s traced programs), ``sims_per_s_1e3``
  and ``sims_per_s_1e5`` (cost growth; ``None`` when a size above ``growth_max`` was skipped),
  ``float32_vs_float64_max_relerr`` and ``dt_halving_max_relerr`` over the study's peak metrics,
  ``device_kind`` and ``versions``, and a ``profile`` of the step's most expensive XLA operations.
"""

from __future__ import annotations

import copy
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SIZES = (1, 64, 256, 1024, 8192)
GROWTH = (1_000, 100_000)
CHUNK = 512                  # variants per compiled call in the worker layout: measured here (1 core),
#                              128: 126, 512: 136-147, 2048: 102 sims/s (larger spills the 2 MB L2)
RSS_VARIANTS = 8192
REPEATS = 3                  # timed runs per measurement (median taken): runs here differ by up to ~15 %
PAIRS = 5                    # interleaved (ours, native) runs at the reference size for ``ratio`` (median)
GRAD_BATCH = 64
MASSES = np.arange(0.0, 8.0)  # the default study's buttock masses (kg), cycled over the variants
# native contact stiffness: the secant stiffness of a characteristic at this penetration, divided by
# an effective mass (MuJoCo's soft contacts take stiffness as acceleration per metre): ASSUMPTION values
NATIVE_SECANT_PEN = 0.04     # m
NATIVE_EFFECTIVE_MASS = 5.0  # kg, of the struck limb segments
NATIVE_CONDYLE_EFFECTIVE_MASS = 3.0  # kg, tibia and foot below the knee


def _log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def scenario(**kw):
    import dataclasses

    from mjxleg.studies import quickstart

    return dataclasses.replace(quickstart.scenario(), **kw)


def variant_params(sc, n: int, start: int = 0):
    """Batched Params of ``n`` variants: the default study's base, buttock mass cycling 0-7 kg."""
    import jax
    import jax.numpy as jnp

    from mjxleg.model import params as P

    base = P.default_params(sc.frontend, sc.param_set)
    pb = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(jnp.asarray(x), (n,) + jnp.shape(x)), base)
    return pb.replace(butt_mass=jnp.asarray(MASSES[(start + np.arange(n)) % len(MASSES)], pb.butt_mass.dtype))


# ----------------------------------------------------------------------------------------------
# Forward sweep: in process, and one single-threaded worker per core
# ----------------------------------------------------------------------------------------------
def forward_in_process(sc, n: int, repeat: int = 1) -> dict:
    """Compile and time ``n`` variants in this process (all XLA threads); the median of ``repeat`` runs."""
    import jax

    from mjxleg import rollout

    pb = variant_params(sc, n)
    t = time.perf_counter()
    exe = rollout.compiled_rollout(sc).lower(pb).compile()
    compile_s = time.perf_counter() - t
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = jax.block_until_ready(exe(pb))
        runs.append(time.perf_counter() - t)
    nan = int(np.sum(~np.isfinite(np.asarray(out[0]["bumper_force"]))))
    run_s = float(np.median(runs))
    return dict(n=n, compile_s=compile_s, run_s=run_s, runs_s=runs, sims_per_s=n / run_s, nan=nan)


def _worker_main(spec: dict) -> None:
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
    workers = workers or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count())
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
        cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(workers))

        def wait_ready():
            while not all(r.exists() for r in readies):
                if any(p.poll() not in (None, 0) for p in procs):
                    return
                time.sleep(0.05)

        for w in range(workers):
            ready = Path(tmp) / f"ready{w}"
            readies.append(ready)
            spec = dict(n=per, chunk=chunk, start=w * per, core=cores[w % len(cores)], scenario=sc_kw,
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


def _first_run_workers(n: int, repeats: int) -> dict:
    """``forward_workers`` into empty caches, as a first run: its peak memory and compile time."""
    with tempfile.TemporaryDirectory() as cache:
        return forward_workers({}, n, cache_dir=cache, repeats=repeats)


# ----------------------------------------------------------------------------------------------
# Native MuJoCo C baseline
# ----------------------------------------------------------------------------------------------
def native_models(sc):
    """The closest native MuJoCo model of ``sc``, one per buttock mass, and its initial state.

    Same MJCF; contacts and constraints on; the 3 front-end parts against the 9 bone segments and
    the two condyles against a plateau box as explicit contact pairs; the ligaments' spatial
    tendons as springs with the dead band [0, rest length]; bending hinges, knee and ankle as joint
    springs and dampers.  Returns (list of MjModel, initial full-physics state)."""
    import jax
    import mujoco

    from mjxleg import constants as C
    from mjxleg import rollout
    from mjxleg.model import params as P
    from mjxleg.model.build import buttock_inertia
    from mjxleg.physics import forces as F
    from mjxleg.physics import knee

    lm = sc.model()
    base = P.default_params(sc.frontend, sc.param_set)
    spec = mujoco.MjSpec.from_string(lm.xml)
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    limb = lm.limbs[0]
    tib = spec.body("tibia_1")
    pz = float(limb.plateau_point[2])
    tib.add_geom(name="plateau_native", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, pz - 0.005],
                 size=[0.045, 0.035, 0.005], contype=0, conaffinity=0)
    seg_names = ["femur_1", "femur_2", "femur_3", "femur_4", "tibia_1", "tibia_2", "tibia_3", "tibia_4", "tibia_5"]
    curves = [(base.bumper_curve, base.bumper_stiffness_scale), (base.ble_curve, base.ble_stiffness_scale),
              (base.lbs_curve, base.lbs_stiffness_scale)]
    mu = float(base.car_friction)
    for part, (curve, scale) in zip(("bumper", "ble", "lbs"), curves):
        c = np.asarray(curve, float)
        f = float(F.piecewise_linear(np.float64(NATIVE_SECANT_PEN), c[0], c[1])) * float(scale)
        k = f / NATIVE_SECANT_PEN / NATIVE_EFFECTIVE_MASS
        for g in seg_names:
            spec.add_pair(geomname1=part, geomname2=g, condim=3, friction=[mu, mu, 0.005, 1e-4, 1e-4],
                          solref=[-k, -2.0 * np.sqrt(k) * 0.2])
    kc = float(base.condyle_stiffness) / NATIVE_CONDYLE_EFFECTIVE_MASS
    for g in ("condyle_medial", "condyle_lateral"):
        spec.add_pair(geomname1=g, geomname2="plateau_native", condim=1, solref=[-kc, -2.0 * np.sqrt(kc) * 0.2])
    m = spec.compile()
    rest = np.asarray(lm.ligaments.rest_length, float)
    m.tendon_stiffness[:] = np.asarray(lm.ligaments.stiffness, float) * float(base.lig_stiffness_scale) / rest
    m.tendon_lengthspring[:, 0] = 0.0
    m.tendon_lengthspring[:, 1] = rest
    m.tendon_damping[:] = float(base.lig_damping)
    for dof, k, b in zip(limb.bend_dof, limb.bend_stiffness, limb.bend_damping):
        m.jnt_stiffness[m.dof_jntid[dof]] = k
        m.dof_damping[dof] = b
    kd = [float(C.KNEE_TRANS_DAMPING)] * 3 + [float(C.KNEE_ROT_DAMPING)] * 3
    for dof, k, b in zip(limb.knee_dof, knee.KNEE_SOFT_TISSUE_K, kd):
        m.jnt_stiffness[m.dof_jntid[dof]] = k
        m.dof_damping[dof] = b
    for dof in limb.ankle_dof:
        m.jnt_stiffness[m.dof_jntid[dof]] = float(C.ANKLE_STIFFNESS)
        m.dof_damping[dof] = float(C.ANKLE_DAMPING)
    # the initial state of our rollout: settled knee, limb at the impact speed, front-end at the gap
    from mujoco import mjx

    m0 = mjx.put_model(lm.mj, impl="jax")
    c0 = jax.jit(lambda p: rollout.initial_carry(lm, sc, rollout.variant_model(lm, m0, p), p))(base)
    m.body_pos[lm.mj.body("vehicle").id, 0] = float(c0.fs.veh_x)
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(c0.d.qpos)
    d.qvel[:] = np.asarray(c0.d.qvel)
    state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    models = []
    b = lm.buttock_body
    for mass in MASSES:
        mc = copy.copy(m)
        mc.body_mass[b] = mass
        mc.body_inertia[b] = buttock_inertia(mass)
        models.append(mc)
    return models, state


def native_run(sc, n: int, nthread: int | None = None, repeats: int = 1, built=None) -> dict:
    """``n`` variants with ``mujoco.rollout`` on ``nthread`` threads (default: all cores); ``sims_per_s``
    from the median of ``repeats`` runs, as for ours; ``built``: ``native_models(sc)``, made once."""
    import mujoco
    from mujoco import rollout as mjr

    models, state = built or native_models(sc)
    nthread = nthread or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count())
    model_list = [models[i % len(models)] for i in range(n)]
    init = np.tile(state, (n, 1))
    datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
    with mjr.Rollout(nthread=nthread) as r:
        r.rollout(model_list[:min(n, 8)], datas, init[:min(n, 8)], nstep=10)  # warm the thread pool
        runs = []
        for _ in range(repeats):
            t = time.perf_counter()
            st, _ = r.rollout(model_list, datas, init, nstep=sc.nstep)
            runs.append(time.perf_counter() - t)
    run_s = float(np.median(runs))
    # the impact happened: the limb's speed along x at the end, against -speed at the start
    nq = models[0].nq
    vx_end = st[:, -1, 1 + nq]
    return dict(n=n, nthread=nthread, run_s=run_s, runs_s=runs, sims_per_s=n / run_s, nstep=sc.nstep,
                root_vx_start=float(state[1 + nq]), root_vx_end_mean=float(np.mean(vx_end)),
                ncon_model_pairs=int(models[0].npair))


# ----------------------------------------------------------------------------------------------
# Gradients, start-up, accuracy, profile
# ----------------------------------------------------------------------------------------------
def gradients(sc, batch: int = GRAD_BATCH) -> dict:
    """Gradients/s of the calibration loss (``calibrate.mse_rel`` over the seed-004 metrics against
    a reference variant) with respect to buttock mass and ligament stiffness scale."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from mjxleg import rollout
    from mjxleg.calibration import mse_rel

    lm = sc.model()
    m0 = mjx.put_model(lm.mj, impl="jax")
    keys = ("femur_mid_moment", "tibia_up_moment", "acl_elongation", "pcl_elongation")
    base = variant_params(sc, 1)
    base = jax.tree_util.tree_map(lambda x: x[0], base)
    ref_p = base.replace(butt_mass=jnp.asarray(3.0, base.butt_mass.dtype))
    ref = jax.jit(lambda p: jnp.stack([rollout.run_one(lm, sc, m0, p)[0][k] for k in keys]))(ref_p)

    def loss(x):
        p = base.replace(butt_mass=x[0], lig_stiffness_scale=x[1])
        met, _ = rollout.run_one(lm, sc, m0, p, checkpoint=True)
        return mse_rel(jnp.stack([met[k] for k in keys]), ref)

    out = {}
    for nb in (1, batch):
        x = jnp.stack([jnp.linspace(1.0, 6.0, nb), jnp.linspace(0.8, 1.2, nb)], -1).astype(ref.dtype)
        f = jax.jit(jax.vmap(jax.value_and_grad(loss)))
        t = time.perf_counter()
        exe = f.lower(x).compile()
        comp = time.perf_counter() - t
        t = time.perf_counter()
        v, g = jax.block_until_ready(exe(x))
        run = time.perf_counter() - t
        out[f"grad_compile_s_{nb}"] = comp
        out[f"grad_per_s_{nb}"] = nb / run
        out[f"grad_finite_{nb}"] = bool(np.all(np.isfinite(np.asarray(g))))
    return out


def startup(out_dir: Path) -> dict:
    """Cold and warm wall time of ``mjxleg run quickstart`` (empty, then filled caches in one temporary folder)."""
    res = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, MJXLEG_CACHE_DIR=cache)
        for key in ("cold_start_s", "warm_start_s"):
            t = time.perf_counter()
            p = subprocess.run([sys.executable, "-m", "mjxleg.cli", "run", "quickstart", "--out",
                                str(out_dir / f"startup_{key[:4]}")], env=env, capture_output=True, text=True)
            res[key] = time.perf_counter() - t
            if p.returncode != 0:
                raise RuntimeError(f"mjxleg run quickstart failed:\n{p.stderr[-3000:]}")
    return res


def _study_metrics(x64: bool, timestep: float | None) -> dict:
    """The default study's peak metrics (seed-004 columns), in a fresh process."""
    code = ("import json, sys, mjxleg, numpy as np\n"
            "from mjxleg import api, published\nfrom mjxleg.studies import quickstart\n"
            "import dataclasses\nsc = quickstart.scenario()\n"
            + (f"sc = dataclasses.replace(sc, timestep={timestep!r})\n" if timestep else "")
            + "df = runner.sweep(sc, {'butt_mass': quickstart.masses()}, chunk_size=8, progress=False)\n"
            "print(json.dumps({c: df[c].tolist() for c in published.SEED004_METRICS}))\n")
    env = dict(os.environ, JAX_ENABLE_X64="1" if x64 else "0")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"study metrics run failed:\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _max_relerr(a: dict, b: dict) -> tuple[float, str]:
    worst, where = 0.0, ""
    for k in a:
        x, y = np.asarray(a[k], float), np.asarray(b[k], float)
        e = np.max(np.abs(x - y) / np.maximum(np.abs(y), 1e-12))
        if e > worst:
            worst, where = float(e), k
    return worst, where


def accuracy() -> dict:
    from mjxleg import constants as C

    f32 = _study_metrics(False, None)
    f64 = _study_metrics(True, None)
    half = _study_metrics(False, float(C.DEFAULT_TIMESTEP) / 2)
    e64, w64 = _max_relerr(f32, f64)
    edt, wdt = _max_relerr(f32, half)
    return dict(float32_vs_float64_max_relerr=e64, float32_vs_float64_worst_metric=w64,
                dt_halving_max_relerr=edt, dt_halving_worst_metric=wdt)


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


def run(out_dir: str | Path, *, sizes=SIZES, growth=GROWTH, growth_max: int = max(GROWTH),
        rss_variants: int = RSS_VARIANTS, quick: bool = False) -> dict:
    """Run the whole benchmark and write ``out_dir/bench.json``; returns the dict."""
    import jax

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    reps = REPEATS
    if quick:
        sizes, growth, growth_max, rss_variants, reps = (1, 8), (16,), 16, 16, 1
    sc = scenario()
    res: dict = dict(study="quickstart", duration_s=sc.duration, timestep_s=sc.timestep, nstep=sc.nstep,
                     device_kind=jax.devices()[0].device_kind, platform=jax.devices()[0].platform,
                     cores=len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
                     versions=versions())
    t_all = time.perf_counter()
    fwd = {}
    for n in sizes:
        _log(f"forward sweep, {n} variants")
        fwd[str(n)] = dict(in_process=forward_in_process(sc, n, repeat=reps)) if n <= 1024 else {}
        if n == rss_variants:
            fwd[str(n)]["workers"] = _first_run_workers(n, reps)
        elif n >= 256 or quick:
            fwd[str(n)]["workers"] = forward_workers({}, n, repeats=reps)
    res["forward"] = fwd
    big = [n for n in sizes if n >= 1024] or [max(sizes)]
    n_ref = big[0]
    layouts = fwd[str(n_ref)]
    best_layout = max(layouts, key=lambda k: layouts[k]["sims_per_s"])
    res["mjxleg_sims_per_s_variants"] = n_ref
    res["mjxleg_layout"] = best_layout
    _log(f"peak memory and compile time of a first run, {rss_variants} variants")
    rss = fwd[str(rss_variants)]["workers"] if str(rss_variants) in fwd else _first_run_workers(rss_variants, 1)
    res["peak_rss_mb"] = rss["peak_rss_mb"]
    res["peak_rss_variants"] = rss["n"]
    # the worker that traced and compiled into empty caches; the in-process compiles above may
    # have hit the persistent caches
    res["compile_s"] = rss["compile_s"]
    res["compile_s_in_process"] = layouts["in_process"]["compile_s"]
    # ours and native, one after the other, PAIRS times: this shared machine's speed drifts by up to
    # ~40 % within minutes, so each ratio compares runs seconds apart; the keys take the medians
    npairs = PAIRS if not quick else 1
    _log(f"ours and native MuJoCo C, {n_ref} variants, {npairs} interleaved pairs")
    built = native_models(sc)
    pairs = []
    for _ in range(npairs):
        ours = (forward_workers({}, n_ref) if best_layout == "workers" else forward_in_process(sc, n_ref))
        nat = native_run(sc, n_ref, built=built)
        pairs.append(dict(mjxleg_sims_per_s=ours["sims_per_s"], mujoco_c_sims_per_s=nat["sims_per_s"],
                          ratio=ours["sims_per_s"] / nat["sims_per_s"]))
    res["pairs"] = pairs
    res["native"] = nat
    for key in ("mjxleg_sims_per_s", "mujoco_c_sims_per_s", "ratio"):
        res[key] = float(np.median([pr[key] for pr in pairs]))
    _log("cost growth")
    grow = {}
    for n in growth:
        if n > growth_max:
            grow[str(n)] = None
            continue
        grow[str(n)] = forward_workers({}, n, repeats=reps if n * reps <= 10_000 else 1)
    res["growth"] = grow
    res["sims_per_s_1e3"] = (grow.get("1000") or {}).get("sims_per_s")
    res["sims_per_s_1e5"] = (grow.get("100000") or {}).get("sims_per_s")
    dur = {}
    for d in ((0.025, 0.1) if not quick else ()):
        r = forward_workers({"duration": d}, 1024)
        dur[str(d)] = dict(sims_per_s=r["sims_per_s"], steps_per_s=r["sims_per_s"] * round(d / sc.timestep))
    res["duration_growth"] = dur
    _log("gradients")
    res.update(gradients(sc, batch=GRAD_BATCH if not quick else 2))
    res["grad_per_s_batch64"] = res.get(f"grad_per_s_{GRAD_BATCH}")
    _log("start-up")
    res.update(startup(out))
    _log("accuracy")
    res.update(accuracy())
    _log("profile")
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
            ("compile, s", res.get("compile_s")), ("gradients/s, 1 variant", res.get("grad_per_s_1")),
            ("gradients/s, batch of 64", res.get("grad_per_s_batch64")),
            ("cold start, s", res.get("cold_start_s")), ("warm start, s", res.get("warm_start_s")),
            (f"peak RSS at {res.get('peak_rss_variants')} variants, MB", res.get("peak_rss_mb")),
            ("sims/s at 1e3 variants", res.get("sims_per_s_1e3")),
            ("sims/s at 1e5 variants", res.get("sims_per_s_1e5")),
            ("float32 vs float64, max rel. err", res.get("float32_vs_float64_max_relerr")),
            ("dt halving, max rel. err", res.get("dt_halving_max_relerr"))]
    print(f"mjxleg bench on {res.get('device_kind')} ({res.get('cores')} cores), {res.get('nstep')} steps per sim")
    for name, v in rows:
        print(f"  {name:44s} {'-' if v is None else format(v, '.4g')}")
    for n, r in res.get("forward", {}).items():
        print(f"  {n:>6s} variants: " + ", ".join(f"{k} {v['sims_per_s']:.1f} sims/s" for k, v in r.items()))
    if res.get("pairs"):
        print("  interleaved pairs (ours / native sims/s): "
              + ", ".join(f"{p['mjxleg_sims_per_s']:.0f}/{p['mujoco_c_sims_per_s']:.0f}" for p in res["pairs"]))


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        from mjxleg.entry import setup_process

        setup_process()   # a worker is an entry point: the same caches as the mjxleg command
        _worker_main(json.loads(sys.argv[2]))
