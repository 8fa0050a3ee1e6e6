"""Gradient calibration (``mjxleg.calibrate``): known optimum, recompile guard, bounds, bad input, FD.

Reference of the recovery test: a synthetic one made by the model itself.  The isolated CN 50th
male limb (shape 1, ``DURATION``) is simulated at ``TRUTH`` (buttock mass 3 kg, ligament
stiffness scale 1.3); its smooth peaks of the 10 seed-004 metrics (femur-up/mid/low and
tibia-up/midup/midlow/low moments, MCL/ACL/PCL elongations: ``soft_<key>`` of
``rollout.finalize``) are the reference.  Calibration starts from ``STARTS`` (two points on either
side of the truth, in one compiled run) and must recover both values within ``RECOVERY_TOL``
(tolerance 2 %).  It uses the damped Gauss-Newton recipe (``loss="mse_rel"``,
``GAUSS_NEWTON_OPTIMIZER``, ``gauss_newton=GAUSS_NEWTON_DAMPING``): the two parameters are
correlated (both raise the femur moments; the elasticities d ln m / d ln x of the 10 metrics have
singular values 4.5 and 0.13), and plain adam on the gradient (lr 0.1, cosine decay) recovered only
its best start within 2 % in 40 steps (the other stopped at 2.2 kg).

Every test shares one compiled update step (same scenario, free names, 2 starts, metric names,
loss and optimizer), so the module compiles once; ``test_second_call_does_not_recompile`` checks it.
"""

import numpy as np
import pytest

import mjxleg
from mjxleg.calibration import (
    GAUSS_NEWTON_DAMPING,
    GAUSS_NEWTON_OPTIMIZER,
    CalibrationResult,
    calibrate,
    loss_and_grad,
)
from mjxleg.errors import ParamError
from mjxleg.model import published
from mjxleg.model.published import SEED004_METRICS
from mjxleg.sweeps import results

DURATION = 0.02     # s (200 steps at 1e-4 s): buttock mass and ligament stiffness both move these peaks
SCENARIO = mjxleg.Scenario(anthropometry="cn50m", setup="isolated", frontend="shape1", duration=DURATION)
FREE = ("butt_mass", "lig_stiffness_scale")
TRUTH = np.array([3.0, 1.3])                 # kg, -
STARTS = np.array([[1.0, 1.0], [6.0, 1.6]])  # two starts, one on each side of the truth
STEPS = 12
RECIPE = dict(loss="mse_rel", optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=GAUSS_NEWTON_DAMPING)
RECOVERY_TOL = 0.02  # recovered within 2 % of the truth, from every start
_COLUMN_KEY = {col: key for key, (col, _) in results.METRIC_COLUMNS.items()}
METRICS = tuple(f"soft_{_COLUMN_KEY[c]}" for c in SEED004_METRICS)

FD_POINT = np.array([1.0, 1.0])  # away from the optimum
FD_REL_STEP = np.array([3e-3, 1e-3])  # per parameter: float32 round-off vs truncation (buttock mass is the weak one)
# Measured with the wobbling flesh (issue 34), float64, before ae9b3a0: the loss jumped by -1.5e-4 (0.5 %) between a
# buttock mass of 0.993 and 0.997 kg (the femur-low peak by +0.41 N m), so a central difference of step 1e-2
# straddled it and read -0.0101 against the derivative -0.00258; steps of 3e-3 and 1e-3 gave -0.0025833 in float64
# (equal to forward mode to 1e-6) and -0.00265 / -0.00249 in float32.  The jump came from the slab behind a
# front-end part's axis pushing in +x at once; ae9b3a0 made the force laws continuous (tests/test_continuity.py).
FD_DAMAGE_WIDTH = 0.02   # the rupture mask's calibration width, as tests/test_gradient.py (calibrate starts there)
# Measured at 2743cb2 (the shipped set), float32: at the sharp reporting width (0.002) central differences of step
# 3e-3 / 1e-3 / 1e-2 disagree with forward mode by 8.5 / 12.7 / 7.9 % (buttock mass) and 25 / 1.2 / 10 % (ligament
# stiffness): the loss is rough at that scale (the medial condyle lifts off its plateau near 11 ms,
# tests/test_continuity.py); at 0.02 they agree to 0.9 / 4.0 / 0.25 % and 0.05 / 0.8 / 6.2 %.
FD_REL_TOL = 0.05    # float32 forward-mode gradient against central differences of the same float32 loss
# (mjxleg.gradcheck / tests/test_gradient.py check the rollout Jacobian in float64 to 5 %)


@pytest.fixture(scope="module")
def reference():
    """The model's own smooth metrics at TRUTH (and the first use of the shared compiled step)."""
    dummy = {k: 1.0 for k in METRICS}
    ev = loss_and_grad(SCENARIO, free=FREE, reference=dummy, at=np.stack([TRUTH, FD_POINT]), **RECIPE)
    ref = {k: float(v[0]) for k, v in ev.metrics.items()}
    assert all(np.isfinite(v) and v > 0 for v in ref.values()), ref
    return ref


@pytest.fixture(scope="module")
def fit(reference) -> CalibrationResult:
    return calibrate(SCENARIO, free=FREE, reference=reference, starts=STARTS, steps=STEPS, **RECIPE)


@pytest.mark.slow
def test_recovers_known_buttock_mass_and_ligament_stiffness(fit):
    """Reference: the model at TRUTH; tolerance RECOVERY_TOL relative, for each of the 2 starts."""
    print("\n" + fit.per_start().to_string())
    print(f"best start {fit.best_start}: {fit.values}, loss {fit.loss:.3g}, {fit.n_simulations} rollouts, "
          f"compile {fit.compile_s:.0f} s, wall {fit.wall_s:.0f} s")
    rel = np.abs(fit.final_values / TRUTH - 1.0)
    print(f"relative error per start (rows) and parameter {FREE}:\n{rel}")
    assert fit.final_values.shape == (2, 2)
    assert np.all(rel <= RECOVERY_TOL), rel
    for j, name in enumerate(FREE):
        assert abs(fit.values[name] / TRUTH[j] - 1.0) <= RECOVERY_TOL
        assert float(getattr(fit.params, name)) == pytest.approx(fit.values[name])
    assert float(fit.params.damage_width) == pytest.approx(float(mjxleg.default_params().damage_width))
    assert fit.loss_history.shape == fit.grad_norm_history.shape == (STEPS,)
    assert fit.loss_history_all.shape == (STEPS, 2)
    assert np.all(np.isfinite(fit.loss_history_all)) and np.all(np.isfinite(fit.grad_norm_history_all))
    assert fit.loss < 1e-3 * fit.loss_history[0]
    assert fit.n_simulations == (STEPS + 1) * 2
    w = fit.damage_width_history   # annealed geometrically from wide to sharp
    assert w[0] > w[-1] and np.all(np.diff(w) <= 0)
    assert np.all(fit.values_history >= 0) and set(fit.metrics) == set(METRICS)


@pytest.mark.slow
def test_second_call_does_not_recompile(fit, reference, programs):
    """Same structure, other starts, bounds and reference values: nothing is traced or compiled again.

    The reference fixture (dummy reference values), the fit (the real ones) and this call (other
    bounds and starts) share one compiled step: the fit found it compiled (``compile_s`` 0, the step is
    traced only when it is compiled), and this call neither traces a jaxpr nor compiles or loads an
    executable (``conftest.ProgramCount``).  Also the bounds: the truth (3 kg) lies above the user
    bound 2.5 kg, so the buttock mass climbs towards the bound and every iterate stays inside it.
    """
    assert fit.compile_s == 0.0
    bounds = {"butt_mass": (0.5, 2.5), "lig_stiffness_scale": (0.5, 2.0)}
    with programs() as n:
        r = calibrate(SCENARIO, free=FREE, reference=reference, starts=[[2.0, 1.2], [2.4, 1.4]], steps=5,
                      bounds=bounds, verbose=False, **RECIPE)
    assert (n.executables, sum(n.traces.values())) == (0, 0), (n.executables, n.traces)
    assert r.compile_s == 0.0
    xs = r.values_history   # (steps + 1, nstart, nfree)
    for j, name in enumerate(FREE):
        lo, hi = bounds[name]
        assert np.all((xs[..., j] > lo) & (xs[..., j] < hi)), (name, xs[..., j])
    assert np.all(r.final_values[:, 0] > r.start_values[:, 0])   # pushed towards the upper bound


@pytest.mark.slow
def test_loss_gradient_matches_central_differences(reference):
    """Reference: central differences of the same loss (relative step FD_REL_STEP); tolerance FD_REL_TOL."""
    truth = loss_and_grad(SCENARIO, free=FREE, reference=reference, at=np.stack([TRUTH, FD_POINT]), **RECIPE)
    assert truth.loss[0] == pytest.approx(0.0, abs=1e-10)   # the model reproduces its own reference
    center = loss_and_grad(SCENARIO, free=FREE, reference=reference, at=np.stack([FD_POINT, TRUTH]),
                           damage_width=FD_DAMAGE_WIDTH, **RECIPE)
    g = center.grad[0]
    assert np.all(np.isfinite(center.grad)) and np.all(np.isfinite(center.grad_z))
    g_fd = np.zeros(2)
    for j in range(2):
        h = FD_REL_STEP[j] * FD_POINT[j]
        e = np.zeros(2)
        e[j] = h
        ev = loss_and_grad(SCENARIO, free=FREE, reference=reference, at=np.stack([FD_POINT + e, FD_POINT - e]),
                           damage_width=FD_DAMAGE_WIDTH, **RECIPE)
        g_fd[j] = (ev.loss[0] - ev.loss[1]) / (2 * h)
    rel = np.abs(g - g_fd) / np.abs(g_fd)
    print(f"\ndloss/dx at {FD_POINT}: forward mode {g}, central FD {g_fd}, relative error {rel}")
    assert np.all(np.abs(g_fd) > 0)
    assert np.all(rel <= FD_REL_TOL), rel


# ---- bad input: every check runs before anything compiles ---------------------------------------
REF_OK = {"soft_femur_up_moment": 500.0}


@pytest.mark.parametrize("kwargs, match", [
    (dict(free=["butt_mas"]), r"unknown free parameter 'butt_mas'.*known Params fields: .*butt_mass"),
    (dict(free=["bumper_curve"]), r"bumper_curve is a curve"),
    (dict(free=[]), r"free is empty"),
    (dict(free=["butt_mass", "butt_mass"]), r"twice"),
    (dict(free=["damage_width"]), r"damage_width cannot be free"),
    (dict(bounds={"butt_mass": (-1.0, 5.0)}), r"bounds of butt_mass .* outside its allowed range \[0, 60\] kg"),
    (dict(bounds={"butt_mass": (5.0, 1.0)}), r"low < high"),
    (dict(bounds={"speed": (1.0, 5.0)}), r"not free"),
    (dict(reference={}), r"reference is empty"),
    (dict(reference={"femur_moment": 1.0}), r"unknown reference metric 'femur_moment'.*femur_mid_moment"),
    (dict(reference={"femur_mid_moment": float("nan")}), r"must be finite"),
    (dict(reference={"femur_mid_moment": 0.0}), r"is 0"),
    (dict(reference={"femur_mid_moment": 1.0, "femur_mid_moment_Nm": 1.0}), r"twice"),
    (dict(starts=[[70.0]]), r"butt_mass = 70 kg is outside its bounds \[0, 60\] kg"),
    (dict(starts=[[2.0]], bounds={"butt_mass": (0.5, 1.5)}), r"butt_mass = 2 kg is outside its bounds \[0.5, 1.5\]"),
    (dict(starts=[[1.0, 2.0]]), r"shape \(nstart, 1\)"),
    (dict(steps=0), r"steps must be an integer >= 1"),
    (dict(loss="l2"), r"loss must be one of"),
    (dict(optimizer="adam"), r"optax.GradientTransformation"),
    (dict(free=["log_k"]), r"unknown free parameter 'log_k'.*other names need a transform"),
    (dict(free=["log_k"], transform=lambda p, v: p), r"bounds must be given for 'log_k'"),
    (dict(free=["log_k"], transform=lambda p, v: p, bounds={"log_k": (-1.0, 1.0)}),
     r"starts must be an array \(nstart, 1\).*'log_k' is a parameter of the transform"),
    (dict(transform="exp"), r"transform must be None or a callable"),
    (dict(reference=[]), r"reference has no rows"),
    (dict(reference=[REF_OK, {"femur_mid_moment": 1.0}]), r"reference row 1 has the metrics femur_mid_moment"),
    (dict(reference=[REF_OK, REF_OK]), r"params0 must be batched over the 2 reference rows"),
])
def test_bad_input_raises_param_error(kwargs, match, programs):
    args = dict(free=["butt_mass"], reference=REF_OK, steps=3, verbose=False)
    args.update(kwargs)
    with programs() as n, pytest.raises(ParamError, match=match):
        calibrate(SCENARIO, **args)
    assert "update" not in n.traces, n.traces                    # raised before the step was traced


def test_reference_in_edge_units_matches_si():
    """A published-table row (edge units, seed 004 Table A1) converts with the METRIC_COLUMNS factors."""
    from mjxleg.calibration.resolve import _resolve_reference

    row = published.seed004_tables().iloc[0]
    ref = _resolve_reference(SCENARIO, row, list(SEED004_METRICS))
    assert ref["femur_mid_moment"] == pytest.approx(row["femur_mid_moment_Nm"])
    assert ref["amcl_elongation"] == pytest.approx(row["mcl_elongation_mm"] * 1e-3)
    with pytest.raises(ParamError, match="unknown reference metric 'shape'"):
        _resolve_reference(SCENARIO, row, None)
