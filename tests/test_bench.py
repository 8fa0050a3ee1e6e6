
"""Pieces of ``mjxleg bench`` that can run in CI (the benchmark itself is ``mjxleg bench --out DIR``).

References: the native model is built from our model's own numbers (ligament stiffness and rest
lengths, bending-hinge and knee constants, front-end characteristics), checked entry by entry;
the native impact must decelerate the limb; the worker layout must return every variant.
"""

import dataclasses

import numpy as np
import pytest

from mjxleg import bench
from mjxleg import constants as C
from mjxleg.model import params as P
from mjxleg.physics import knee


@pytest.fixture(scope="module")
def native():
    # the assumed set: the deceleration bound below was set against its front-end stiffness (the calibrated,
    # softer front-end slows the limb by 2.8 m/s in 50 ms instead)
    sc = dataclasses.replace(bench.scenario(), param_set="assumed")
    models, state = bench.native_models(sc)
    return sc, models, state


def test_native_model_is_our_model_with_springs_and_contacts(native):
    sc, models, state = native
    lm = sc.model()
    m = models[0]
    assert len(models) == len(bench.MASSES)
    assert [float(mm.body_mass[lm.buttock_body]) for mm in models] == list(bench.MASSES)
    assert m.nbody == lm.mj.nbody and m.nv == lm.mj.nv
    assert m.npair == 3 * 9 + 2                      # front-end parts x bone segments, condyles x plateau
    assert not m.opt.disableflags & 1                # constraints on
    rest = np.asarray(lm.ligaments.rest_length)
    np.testing.assert_allclose(m.tendon_lengthspring[:, 1], rest)     # dead band [0, rest length]
    np.testing.assert_allclose(m.tendon_lengthspring[:, 0], 0.0)
    np.testing.assert_allclose(m.tendon_stiffness, np.asarray(lm.ligaments.stiffness) / rest, rtol=1e-12)
    limb = lm.limbs[0]
    bone = float(P.default_params(sc.frontend, sc.param_set).bone_stiffness_scale)
    np.testing.assert_allclose(m.jnt_stiffness[m.dof_jntid[limb.bend_dof]], np.asarray(limb.bend_stiffness) * bone)
    np.testing.assert_allclose(m.dof_damping[limb.bend_dof], np.asarray(limb.bend_damping) * np.sqrt(bone))
    np.testing.assert_allclose(m.jnt_stiffness[m.dof_jntid[limb.knee_dof]], knee.KNEE_SOFT_TISSUE_K)
    np.testing.assert_allclose(m.dof_damping[limb.ankle_dof], float(C.ANKLE_DAMPING))


def test_native_impact_decelerates_the_limb(native):
    sc, _, _ = native
    r = bench.native_run(sc, 8, nthread=1)
    assert r["n"] == 8 and r["sims_per_s"] > 0
    assert r["root_vx_start"] < -10.0                      # 40 km/h towards the front-end
    assert r["root_vx_start"] + 3.0 < r["root_vx_end_mean"] < 0.0   # slowed by the contacts, still moving


def test_max_relerr_names_the_worst_metric():
    a = {"x": [1.0, 2.0], "y": [10.0, 10.0]}
    b = {"x": [1.0, 2.1], "y": [10.0, 9.0]}
    err, where = bench.max_relerr(a, b)
    assert where == "y" and err == pytest.approx(1.0 / 9.0)
    # a floor keeps a near-zero reference from dividing by ~0; a non-finite value is an infinite error
    assert bench.max_relerr({"z": [0.02]}, {"z": [0.01]}, {"z": 1.0}) == (pytest.approx(0.01), "z")
    assert bench.max_relerr({"x": [1.0], "z": [np.nan]}, {"x": [1.0], "z": [1.0]}) == (np.inf, "z")


def test_pick_timestep_takes_the_largest_within_tolerance():
    from mjxleg.bench.common import pick_timestep

    assert pick_timestep({5e-4: 0.2, 2e-4: 0.009, 1e-4: 0.001}, 0.01) == (2e-4, True)
    assert pick_timestep({1e-4: 0.02, 5e-5: 0.011}, 0.01) == (5e-5, False)   # none: the smallest, flagged


def test_reference_check_compares_the_reference_and_every_candidate_with_the_finer_run():
    """Reference: the relative errors written out by hand (exact); ``prefix`` names native's keys."""
    finer = {"m": [100.0, 200.0]}
    ref = {"m": [101.0, 200.0]}                        # the 25 us run: 1 % from the finer run
    runs = {1e-4: {"m": [98.0, 204.0]}, 5e-5: {"m": [100.5, 200.0]}}
    out = bench.reference_check(runs, ref, finer, prefix="native_")
    assert out["native_fine_vs_finer_max_relerr"] == pytest.approx(0.01)
    assert out["native_fine_vs_finer_worst_metric"] == "m"
    assert out["native_relerr_vs_finer_by_timestep"] == {"0.0001": pytest.approx(0.02), "5e-05": pytest.approx(0.005)}


def test_native_metrics_are_the_hinge_moments_and_ligament_elongations(native):
    """``native_metrics`` (``mujoco.rollout`` and sensors) against a plain ``mj_step`` loop on the same
    model, reading ``qpos`` and ``ten_length``: the peak of stiffness x angle of each bending hinge and the
    peak of tendon length past rest, to 1e-9 relative (the same C steps; each reads the state at the start
    of a step, as a sensor does: ``qpos`` before ``mj_step``, ``ten_length`` from the step's forward pass)."""
    import mujoco

    from mjxleg.bench.native import NATIVE_LIGAMENTS

    sc, _, _ = native
    sc = dataclasses.replace(sc, duration=0.01)
    built = bench.native_models(sc, sensors=True)
    got = bench.native_metrics(sc, sc.timestep, built)
    assert len(got) == 10 and all(len(v) == len(bench.MASSES) for v in got.values())
    lm = sc.model()
    limb = lm.limbs[0]
    m = built[0][3]                                   # buttock mass MASSES[3]
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, built[1], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    qadr = [m.jnt_qposadr[m.dof_jntid[dof]] for dof in limb.bend_dof]
    k = m.jnt_stiffness[m.dof_jntid[limb.bend_dof]]
    tid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, t) for t in NATIVE_LIGAMENTS.values()]
    rest = np.asarray(lm.ligaments.rest_length)[tid]
    moment, elong = np.zeros(len(qadr)), np.zeros(len(tid))
    for _ in range(sc.nstep):
        q = d.qpos[qadr].copy()
        mujoco.mj_step(m, d)
        moment = np.maximum(moment, np.abs(k * q))
        elong = np.maximum(elong, 1e3 * (d.ten_length[tid] - rest))
    names = [lm.mj.joint(int(lm.mj.dof_jntid[dof])).name for dof in limb.bend_dof]
    assert [f"{n}_moment_Nm" for n in names] == list(got)[:7]
    assert names[0] == "femur_up" and names[-1] == "tibia_low"
    np.testing.assert_allclose([got[f"{n}_moment_Nm"][3] for n in names], moment, rtol=1e-9)
    np.testing.assert_allclose([got[c][3] for c in NATIVE_LIGAMENTS], elong, rtol=1e-9, atol=1e-9)
    assert max(moment) > 10.0       # the impact loads the bones within 10 ms


@pytest.mark.slow
def test_worker_layout_runs_every_variant():
    """The first worker traces (or loads) the program alone; the second loads it, tracing nothing."""
    r = bench.forward_workers({"duration": 0.002}, 4, workers=2, chunk=2)
    assert r["n"] == 4 and r["workers"] == 2 and r["nan"] == 0
    assert r["sims_per_s"] > 0 and r["peak_rss_mb"] > 0
    first, second = r["programs"]
    assert first["traced"] + first["loaded"] == 1
    assert second == {"traced": 0, "loaded": 1}


@pytest.mark.slow
def test_metrics_probe_is_the_study_in_a_fresh_process():
    """``bench.study_metrics`` (the accuracy keys' runs, in a subprocess) against the same sweep in this
    process: equal to 1e-6 relative.  The 2 ms impact in chunks of 2 is the program the worker test above
    compiled, so both load it from the test cache."""
    from mjxleg.model import published
    from mjxleg.studies import quickstart
    from mjxleg.sweeps import runner

    got = bench.study_metrics(False, None, duration=0.002, chunk_size=2)
    sc = dataclasses.replace(quickstart.scenario(), duration=0.002)
    df = runner.sweep(sc.batched(2), {"butt_mass": quickstart.masses()}, progress=False)
    assert list(got) == list(published.SEED004_METRICS)
    for col in published.SEED004_METRICS:
        np.testing.assert_allclose(got[col], df[col].to_numpy(), rtol=1e-6, err_msg=col)


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/status"), reason="needs Linux /proc")
def test_worker_peak_memory_is_its_own_not_its_parents():
    """A child of a parent holding 1.2 GB: ``ru_maxrss`` inherits the parent's size across fork/exec,
    ``bench.peak_rss_mb`` (VmHWM) must not.  Reference: the child imports mjxleg only (< 800 MB)."""
    import subprocess
    import sys

    big = np.ones(150_000_000)            # 1.2 GB, touched
    code = ("import resource; from mjxleg.bench import peak_rss_mb; "
            "print(peak_rss_mb(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    del big
    assert out.returncode == 0, out.stderr[-2000:]
    own, inherited = map(float, out.stdout.split())
    assert own < 800.0, (own, inherited)   # ru_maxrss here reads ~1200 MB: the parent's, as the first bench did


def test_the_cold_readme_probe_runs_the_readme_as_it_stands(tmp_path):
    """``probes.readme_example`` is the README's first python block, unchanged (reference: the README's text); a
    README without one is an error, not an empty timing."""
    from mjxleg.bench import probes

    code = probes.readme_example()
    assert code in probes.README.read_text() and "mjxleg.simulate(" in code and "mjxleg.sweep(" in code
    bare = tmp_path / "README.md"
    bare.write_text("# no example\n")
    with pytest.raises(ValueError, match="python block"):
        probes.readme_example(bare)
