"""Multi-case calibration and the ``transform`` hook of ``mjxleg.calibrate`` against a known optimum.

Reference: a synthetic one made by the model itself.  Two cases of the isolated CN 50th male limb
(shape 1, ``DURATION``) differ in impact speed (``SPEEDS``).  The free parameter is not a Params field:
``log2_bumper_stiffness`` (``x``), which ``_transform`` turns into ``bumper_stiffness_scale = 2**x``.
At ``TRUTH`` each case's hard peak bumper force is the reference (one row per case); the fit starts
from ``STARTS`` (one on each side) and must recover ``TRUTH`` within ``RECOVERY_TOL`` (absolute, in
log2 units: 0.3 % of the scale).  The case order and the transform are checked against an
independent path: a plain batched rollout at ``bumper_stiffness_scale = 2**TRUTH`` gives the same
peaks (float32, ``SAME_PATH_REL``).
"""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

import mjxleg
from mjxleg import rollout
from mjxleg.calibration import GAUSS_NEWTON_DAMPING, GAUSS_NEWTON_OPTIMIZER, calibrate, loss_and_grad
from mjxleg.model import params as P
from mjxleg.sweeps import results

DURATION = 0.008    # s: the bumper force peaks inside it at both speeds
SCENARIO = mjxleg.Scenario(anthropometry="cn50m", setup="isolated", frontend="shape1", duration=DURATION)
SPEEDS = (30.0 / 3.6, 40.0 / 3.6)   # m/s
FREE = ("log2_bumper_stiffness",)
BOUNDS = {"log2_bumper_stiffness": (-2.0, 2.0)}
TRUTH = 0.5
STARTS = np.array([[-0.5], [1.5]])
STEPS = 8
RECIPE = dict(loss="mse_rel", optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=GAUSS_NEWTON_DAMPING, smooth=False)
RECOVERY_TOL = 0.004      # log2 units: 2**0.004 - 1 = 0.3 %
SAME_PATH_REL = 1e-4      # float32: the same rollout reached through calibrate and through compiled_rollout


def _transform(p, values):
    return dataclasses.replace(p, bumper_stiffness_scale=2.0 ** values["log2_bumper_stiffness"])


@pytest.fixture(scope="module")
def cases():
    return P.stack([mjxleg.default_params("shape1").replace(speed=v) for v in SPEEDS])


@pytest.fixture(scope="module")
def reference(cases):
    dummy = [{"bumper_force": 1.0}, {"bumper_force": 1.0}]
    ev = loss_and_grad(SCENARIO, cases, free=FREE, reference=dummy, at=[[TRUTH], [0.0]], bounds=BOUNDS,
                       transform=_transform, **RECIPE)
    assert ev.metrics["bumper_force"].shape == (2, 2)            # (nstart, ncase)
    assert ev.metrics_jac.shape == (2, 2, 1, 1)                  # (nstart, ncase, nmetric, nfree)
    f = ev.metrics["bumper_force"][0]
    assert np.all(np.isfinite(f)) and f[1] > f[0] > 0            # faster impact, higher peak
    return [{"bumper_force": float(v)} for v in f]


@pytest.mark.slow
def test_transform_and_case_order_match_a_plain_rollout(cases, reference):
    """Reference: rollout.compiled_rollout of the two cases with bumper_stiffness_scale = 2**TRUTH set directly;
    tolerance SAME_PATH_REL."""
    p = dataclasses.replace(cases, bumper_stiffness_scale=jnp.full(2, 2.0 ** TRUTH, jnp.float32))
    m, _ = rollout.compiled_rollout(SCENARIO)(p)
    df = results.rows(p, m)
    got = 1e-3 * np.array([r["bumper_force"] for r in reference])
    assert df["bumper_force_kN"].to_numpy(float) == pytest.approx(got, rel=SAME_PATH_REL)


@pytest.mark.slow
def test_multicase_fit_recovers_the_known_optimum(cases, reference):
    """Reference: the model at TRUTH in both cases; tolerance RECOVERY_TOL (log2 units) from each start."""
    r = calibrate(SCENARIO, cases, free=FREE, reference=reference, starts=STARTS, steps=STEPS, bounds=BOUNDS,
                  transform=_transform, verbose=False, **RECIPE)
    print("\n" + r.per_start().to_string())
    assert np.all(np.abs(r.final_values[:, 0] - TRUTH) <= RECOVERY_TOL), r.final_values
    assert r.values["log2_bumper_stiffness"] == pytest.approx(TRUTH, abs=RECOVERY_TOL)
    assert r.metrics["bumper_force"].shape == (2,)
    assert r.metrics["bumper_force"] == pytest.approx([c["bumper_force"] for c in reference], rel=1e-3)
    assert isinstance(r.reference, list) and len(r.reference) == 2
    # the fitted Params: both cases, the transform applied, the speeds kept
    assert np.asarray(r.params.bumper_stiffness_scale) == pytest.approx([2.0 ** r.values[FREE[0]]] * 2, rel=1e-6)
    assert np.asarray(r.params.speed) == pytest.approx(SPEEDS, rel=1e-6)
    assert r.loss < 1e-4
