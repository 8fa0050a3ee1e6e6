"""The seed-004 full-body fit (``mjxleg.studies.seed004_fit``) and its fitter (``mjxleg.calibration.lsq``).

References:
* seed 004 Tables A1/A2 (``mjxleg/model/data/seed004_tables_A1_A2.csv``): the fit must read only their ``full``
  rows.  Changing every isolated value of a copy must leave the fitted values bit-identical (tolerance
  0); changing a fitted full-body value must move them (the test's negative control, so it can fail).
* a known optimum: the fitter recovers the force scale that produced a synthetic reference, from a
  start 2.5x away, to 1 % (forward differences of step 1e-2 limit it to about that).
"""

from __future__ import annotations

import numpy as np
import pytest

from mjxleg import rollout
from mjxleg.calibration.lsq import calibrate_batched
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model import paramsets, published
from mjxleg.studies import seed004_fit


@pytest.fixture(scope="module")
def quick_fits():
    tab = published.seed004_tables()
    iso = tab["model"] == "isolated"
    changed_iso = tab.copy()
    metrics = list(published.SEED004_METRICS)
    changed_iso.loc[iso, metrics] = changed_iso.loc[iso, metrics] * 1.7 + 5.0
    changed_full = tab.copy()
    changed_full.loc[(tab["model"] == "full") & (tab["shape"] == "shape1"), "femur_mid_moment_Nm"] *= 1.5
    # what the fit reads does not depend on the model it simulates, and the isolated limb's program compiles
    # faster than the full body's
    return {name: seed004_fit.fit(t, quick=True, verbose=False, setup="isolated")
            for name, t in (("orig", tab), ("iso", changed_iso), ("full", changed_full))}


def test_reference_rows_are_the_full_rows_only():
    tab = published.seed004_tables()
    rows = seed004_fit.reference_rows(tab)
    assert len(rows) == 2
    for s, row in zip(seed004_fit.FIT_SHAPES, rows):
        want = tab[(tab["model"] == "full") & (tab["shape"] == s)].iloc[0]
        assert list(row.index) == list(seed004_fit.FIT_COLUMNS)
        moments = list(seed004_fit.FIT_METRICS)
        np.testing.assert_array_equal(row[moments].to_numpy(), want[moments].to_numpy(dtype=float))
        # seed 004 Sec. 4.1: the MCL ruptures at 20 ms (Shape 1) and 22.5 ms (Shape 2)
        assert row[seed004_fit.RUPTURE_TARGET] == {"shape1": 0.020, "shape2": 0.0225}[s]


@pytest.mark.slow
def test_fit_ignores_the_isolated_columns(quick_fits):
    a, b = quick_fits["orig"], quick_fits["iso"]
    assert a.values == b.values
    np.testing.assert_array_equal(a.final_values, b.final_values)


@pytest.mark.slow
def test_fit_follows_the_full_body_columns(quick_fits):
    """Negative control: the same change to a fitted full-body value moves the result."""
    a, c = quick_fits["orig"], quick_fits["full"]
    assert any(abs(a.values[k] - c.values[k]) > 1e-4 * abs(a.values[k]) for k in a.values)


@pytest.mark.slow
def test_fit_records_its_cost(quick_fits):
    r = quick_fits["orig"]
    assert r.batch_size == len(seed004_fit.FIT_SHAPES) * (len(seed004_fit.FREE) + 1)
    assert r.n_simulations == r.n_evaluations * r.batch_size
    assert list(r.history.columns[:2]) == ["start", "evaluation"]
    assert np.isfinite(r.loss) and r.loss >= 0


@pytest.mark.slow
def test_known_optimum_is_recovered():
    """Synthetic reference from bumper_stiffness_scale = 0.4 on a short isolated impact; start at 1.0.

    The reference comes from the fitter's own compiled batch (size ncase x (nfree + 1) = 2), so the
    test compiles one rollout."""
    sc = seed004_fit.scenario(quick=True, setup="isolated")
    base = seed004_fit.case_params("shape1")
    truth = base.replace(bumper_stiffness_scale=0.4)
    met, _ = rollout.compiled_rollout(sc)(P.stack([truth, truth]))
    # two peaks monotonic in the bumper scale; the knee shear peak is not (on the vivaplus knee its minimum lies
    # near x1, the start: 4.8 mm at x0.4, 1.3 mm at x1, 4.4 mm at x1.4), a local minimum for any fitter
    keys = ("tibia_up_moment", "tibia_midup_moment")
    ref = {k: float(met[k][0]) for k in keys}
    r = calibrate_batched(sc, P.stack([base]), free=["bumper_stiffness_scale"], reference=ref,
                          bounds={"bumper_stiffness_scale": (0.1, 2.0)}, starts=[[1.0]], max_nfev=15, verbose=False)
    np.testing.assert_allclose(r.values["bumper_stiffness_scale"], 0.4, rtol=0.01)
    assert r.loss < 1e-4


@pytest.mark.parametrize("kw, match", [
    (dict(free=[]), "non-empty list"),
    (dict(free=["bumper_curve"]), "not a scalar Params field"),
    (dict(bounds={}), "needs bounds"),
    (dict(bounds={"bumper_stiffness_scale": (0.0, 2.0)}), "0 < low < high"),
    (dict(bounds={"bumper_stiffness_scale": (0.1, 500.0)}), "0 < low < high"),
    (dict(starts=[[5.0]]), "strictly inside its bounds"),
    (dict(starts=[[1.0, 1.0]]), r"starts must have shape \(nstart, 1\)"),
])
def test_bad_input_names_the_field(kw, match):
    sc = seed004_fit.scenario(quick=True, setup="isolated")
    args = dict(free=["bumper_stiffness_scale"], reference={"tibia_up_moment_Nm": 100.0},
                bounds={"bumper_stiffness_scale": (0.1, 2.0)}, starts=[[1.0]])
    args.update(kw)
    with pytest.raises(ParamError, match=match):
        calibrate_batched(sc, P.stack([P.default_params("shape1", paramsets.ASSUMED)]), **args)


def test_params_not_batched_over_the_cases_is_refused():
    sc = seed004_fit.scenario(quick=True, setup="isolated")
    with pytest.raises(ParamError, match="batched over the 2 case"):
        calibrate_batched(sc, P.stack([P.default_params("shape1", paramsets.ASSUMED)]),
                          free=["bumper_stiffness_scale"], reference=[{"tibia_up_moment_Nm": 1.0}] * 2,
                          bounds={"bumper_stiffness_scale": (0.1, 2.0)}, starts=[[1.0]])


@pytest.mark.slow
def test_checked_in_set_equals_a_fresh_fit():
    """Acceptance of the calibrated model: the fit ``mjxleg run seed004_fit`` makes (``seed004_fit.fit`` on
    seed 004's tables, then ``param_set_of``, as ``seed004_fit.run`` does) reproduces the checked-in
    ``seed004_fullbody`` set, every value to 1 % relative, and the winning start's recorded final loss to 1e-3.

    Run from the winning start of the record only: the starts are fitted one after another and independently
    (``calibrate_batched``), so that start's fit is the study's.  What this leaves unchecked is the choice
    among the six starts; ``mjxleg run seed004_fit`` reruns all six.  The study's tables, predictions and plot
    after the fit are left to the study run."""
    shipped = paramsets.load(paramsets.DEFAULT)
    prov = shipped.provenance
    best = int(np.argmin(prov["final_losses"]))
    r = seed004_fit.fit(published.seed004_tables(), verbose=False, starts=[prov["starts"][best]])
    np.testing.assert_allclose(r.loss, prov["final_losses"][best], rtol=1e-3)
    fresh = paramsets.from_json(seed004_fit.param_set_of(r, quick=False).to_json())   # the file format
    assert [e.name for e in fresh.entries] == [e.name for e in shipped.entries]
    for a, b in zip(fresh.entries, shipped.entries):
        np.testing.assert_allclose(a.value, b.value, rtol=0.01, err_msg=a.name)


def test_predictions_on_a_hand_made_case():
    """predictions(): an isolated limb at exactly 1.1 x the seed's isolated values gives +10 % on every metric and
    a mean of 10 %; the grid optimum is the mass whose row equals our full body (exact)."""
    tab = published.seed004_tables()
    metrics = list(seed004_fit.METRICS)
    iso = tab[tab["model"] == "isolated"][["shape", "butt_mass_kg", *metrics]].copy()
    iso[metrics] = iso[metrics] * 1.1
    fb = iso[iso["butt_mass_kg"] == 3.0].drop(columns="butt_mass_kg").assign(rupture=True)
    pred = seed004_fit.predictions(iso.reset_index(drop=True), fb.reset_index(drop=True), tab)
    per = pred[pred["kind"] == "isolated"]
    assert len(per) == 2 * 8 * len(metrics)
    np.testing.assert_allclose(per["relerr"], 0.1, rtol=1e-9)
    np.testing.assert_allclose(pred.loc[pred["kind"] == "isolated_mean", "ours"], 0.1, rtol=1e-9)
    opt = pred[pred["kind"] == "optimal_mass"].set_index("shape")
    assert list(opt.index) == ["shape1", "shape2"]
    np.testing.assert_array_equal(opt["ours"], [3.0, 3.0])
    np.testing.assert_array_equal(opt["seed"], [1.0, 3.0])
