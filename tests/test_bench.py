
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
    np.testing.assert_allclose(m.jnt_stiffness[m.dof_jntid[limb.bend_dof]], limb.bend_stiffness)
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
    err, where = bench._max_relerr(a, b)
    assert where == "y" and err == pytest.approx(1.0 / 9.0)


@pytest.mark.slow
def test_worker_layout_runs_every_variant():
    """The first worker traces (or loads) the program alone; the second loads it, tracing nothing."""
    r = bench.forward_workers({"duration": 0.002}, 4, workers=2, chunk=2)
    assert r["n"] == 4 and r["workers"] == 2 and r["nan"] == 0
    assert r["sims_per_s"] > 0 and r["peak_rss_mb"] > 0
    first, second = r["programs"]
    assert first["traced"] + first["loaded"] == 1
    assert second == {"traced": 0, "loaded": 1}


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
