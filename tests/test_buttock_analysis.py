"""mjxleg.studies.buttock_analysis on hand-made tables with hand-computed answers (seed 004 Eq. (1) relative errors).

Reference values are worked out by hand in the comments; float tolerance 1e-12 (absolute) unless a
test says otherwise.
"""

import math

import numpy as np
import pandas as pd
import pytest

from mjxleg.model import published
from mjxleg.studies import buttock_analysis as buttock

TOL = 1e-12


def _iso():
    return pd.DataFrame({"butt_mass_kg": [0.0, 1.0, 2.0], "a": [50.0, 110.0, 100.0], "b": [10.0, 12.0, 5.0]})


def test_relative_errors_by_hand():
    out = buttock.relative_errors(_iso(), {"a": 100.0, "b": 10.0}, metrics=("a", "b"))
    # |50-100|/100 = 0.5, |110-100|/100 = 0.1, 0; |10-10|/10 = 0, |12-10|/10 = 0.2, |5-10|/10 = 0.5
    np.testing.assert_allclose(out["relerr_a"], [0.5, 0.1, 0.0], atol=TOL)
    np.testing.assert_allclose(out["relerr_b"], [0.0, 0.2, 0.5], atol=TOL)
    np.testing.assert_allclose(out["mean_relerr"], [0.25, 0.15, 0.25], atol=TOL)  # fractions, not %
    assert out.attrs["relerr_metrics"] == ("a", "b") and out.attrs["relerr_excluded"] == {}
    assert list(out.columns[:3]) == ["butt_mass_kg", "a", "b"]  # input columns kept
    # a negative reference: |(-50) - (-100)| / |-100| = 0.5; a Series works as the reference
    neg = buttock.relative_errors(pd.DataFrame({"a": [-50.0]}), pd.Series({"a": -100.0}), metrics=("a",))
    assert neg["relerr_a"].iloc[0] == pytest.approx(0.5, abs=TOL)


def test_relative_errors_nan_zero_and_missing():
    iso = _iso().assign(c=[1.0, 2.0, 3.0], d=[1.0, 1.0, 1.0])
    iso.loc[1, "b"] = np.nan  # a failed metric in one row
    full = {"a": 100.0, "b": 10.0, "c": 0.0, "d": np.nan}
    with pytest.warns(UserWarning, match="excluded"):
        out = buttock.relative_errors(iso, full, metrics=("a", "b", "c", "d", "e"))
    assert "relerr_c" not in out and "relerr_d" not in out and "relerr_e" not in out
    ex = out.attrs["relerr_excluded"]
    assert set(ex) == {"c", "d", "e"}
    assert "0.0" in ex["c"] and "nan" in ex["d"] and ex["e"] == "absent from iso"
    assert math.isnan(out["relerr_b"].iloc[1])
    # row 1: only relerr_a = 0.1 is known -> mean 0.1; other rows as in the previous test
    np.testing.assert_allclose(out["mean_relerr"], [0.25, 0.1, 0.25], atol=TOL)
    # a row with every metric NaN has a NaN mean (and no RuntimeWarning escapes)
    allnan = pd.DataFrame({"a": [np.nan], "b": [np.nan]})
    assert math.isnan(buttock.relative_errors(allnan, {"a": 1.0, "b": 1.0}, metrics=("a", "b"))["mean_relerr"][0])
    # a metric missing from the reference
    out2 = buttock.relative_errors(_iso(), {"a": 100.0}, metrics=("a", "b"))
    assert out2.attrs["relerr_excluded"] == {"b": "absent from full"}
    np.testing.assert_allclose(out2["mean_relerr"], [0.5, 0.1, 0.0], atol=TOL)


def test_grid_optimal_ties_nan_and_errors():
    # unsorted masses; exact tie of 0.1 at 3 kg and 1 kg -> the smaller mass, 1 kg; NaN row ignored
    df = pd.DataFrame({"butt_mass_kg": [3.0, 1.0, 2.0, 0.0], "mean_relerr": [0.1, 0.1, 0.3, np.nan]})
    assert buttock.grid_optimal(df) == 1.0
    assert math.isnan(buttock.grid_optimal(df.assign(mean_relerr=np.nan)))
    with pytest.raises(ValueError, match="relative_errors"):
        buttock.grid_optimal(df.drop(columns="mean_relerr"))
    with pytest.raises(ValueError, match="one front-end"):
        buttock.grid_optimal(pd.concat([df, df]))
    assert buttock.grid_optimal(df.rename(columns={"butt_mass_kg": "m"}), mass_col="m") == 1.0


def test_mass_all_within():
    df = pd.DataFrame({"butt_mass_kg": [3.0, 2.0, 1.0, 0.0],
                       "relerr_a": [0.05, 0.2, 0.1, 0.5],
                       "relerr_b": [np.nan, 0.2, 0.25, 0.1],
                       "mean_relerr": [0.05, 0.2, 0.175, 0.3]})
    # 0 kg: a = 0.5 > 0.2; 1 kg: b = 0.25 > 0.2; 2 kg: both exactly 0.2 (inclusive) -> 2 kg
    assert buttock.mass_all_within(df, tol=0.2) == 2.0
    assert buttock.mass_all_within(df) == 2.0  # default: seed 004's 20 %
    assert buttock.mass_all_within(df, tol=0.3) == 1.0
    # 3 kg has every known error <= 0.19 but a NaN one: it does not qualify -> no mass within 19 %
    assert math.isnan(buttock.mass_all_within(df, tol=0.19))
    with pytest.raises(ValueError, match="relerr"):
        buttock.mass_all_within(df[["butt_mass_kg", "mean_relerr"]])


def test_seed004_tables_through_eq1():
    """Seed 004's own Tables A1/A2 through Eq. (1), hand-checked cells (tolerance 1e-12)."""
    e = buttock.seed004_relative_errors()
    assert len(e) == 16 and e["mean_relerr"].notna().all()
    s1 = e[e["shape"] == "shape1"]
    s2 = e[e["shape"] == "shape2"]
    row = s1[s1["butt_mass_kg"] == 1.0].iloc[0]
    # Table A1, 1 kg: femur-mid |170.84 - 139.51| / 139.51 = 31.33 / 139.51 = 0.22457 (seed: "lower than 22%")
    assert row["relerr_femur_mid_moment_Nm"] == pytest.approx(31.33 / 139.51, abs=TOL)
    # so under the strict 20 % criterion no Shape 1 mass qualifies; at 23 % the seed's 1 kg does
    assert math.isnan(buttock.mass_all_within(s1, 0.20))
    assert buttock.mass_all_within(s1, 0.23) == 1.0
    assert buttock.grid_optimal(s1) == 1.0  # mean 6.4 % (next best 2 kg: 15.0 %)
    # Table A2: 3 kg is the first mass with all errors <= 20 % (max: PCL |11.99 - 14.78| / 14.78 = 0.1888)
    r3 = s2[s2["butt_mass_kg"] == 3.0].iloc[0]
    assert r3["relerr_pcl_elongation_mm"] == pytest.approx(2.79 / 14.78, abs=TOL)
    assert buttock.mass_all_within(s2) == 3.0  # = seed 004's optimum for Shape 2
    # ... but the smallest *mean* error is at 4 kg (8.2 % against 10.0 % at 3 kg)
    assert buttock.grid_optimal(s2) == 4.0
    opt = buttock.optimal_by_shape(e).set_index("shape")
    assert opt.loc["shape1", "bleh_mm"] == pytest.approx(664.0) and opt.loc["shape2", "bleh_mm"] == pytest.approx(754.0)
    assert opt.loc["shape2", "within_tol_kg"] == 3.0 and opt.loc["shape2", "grid_optimal_kg"] == 4.0
    assert opt.loc["shape1", "min_mean_relerr"] == pytest.approx(s1["mean_relerr"].min(), abs=TOL)


@pytest.mark.parametrize("kind, coef", [("linear", (-20.0, 30.0)),
                                        ("quadratic", (5.0, -40.0, 50.0)),
                                        ("exponential", (0.01, 7.0))])
def test_fit_mass_law_recovers_coefficients(kind, coef):
    h = np.array([0.609, 0.664, 0.754, 0.869, 0.95])  # m
    m = coef[0] * np.exp(coef[1] * h) if kind == "exponential" else np.polynomial.polynomial.polyval(h, coef)
    law = buttock.fit_mass_law(h * 1e3, m, kind=kind)
    # exact synthetic points: coefficients back to round-off (relative 1e-9)
    np.testing.assert_allclose(law.coefficients, coef, rtol=1e-9)
    assert law.kind == kind and law.n_points == 5 and law.rms_residual_kg < 1e-9
    np.testing.assert_allclose(law(h * 1e3), m, rtol=1e-9)
    assert isinstance(law(700.0), float)
    assert "h = BLEH [m]" in law.formula


def test_fit_mass_law_formula_and_errors():
    law = buttock.fit_mass_law([600.0, 800.0], [1.0, 5.0])  # slope 4 kg / 0.2 m = 20 kg/m, m(0.6) = 1 -> c0 = -11
    assert law.coefficients == pytest.approx((-11.0, 20.0), abs=1e-9)
    assert law.formula == "m [kg] = -11 + 20 h, h = BLEH [m]"
    assert law(700.0) == pytest.approx(3.0, abs=1e-9)
    with pytest.raises(ValueError, match="at least 2"):
        buttock.fit_mass_law([700.0], [1.0])
    with pytest.raises(ValueError, match="at least 3"):
        buttock.fit_mass_law([600.0, 700.0], [1.0, 2.0], kind="quadratic")
    with pytest.raises(ValueError, match="distinct"):  # three points but two BLE heights
        buttock.fit_mass_law([600.0, 600.0, 700.0], [1.0, 2.0, 3.0], kind="quadratic")
    with pytest.raises(ValueError, match="NaN"):  # NaN pairs dropped, then too few
        buttock.fit_mass_law([600.0, 700.0], [1.0, np.nan])
    with pytest.raises(ValueError, match="> 0"):
        buttock.fit_mass_law([600.0, 700.0], [0.0, 1.0], kind="exponential")
    with pytest.raises(ValueError, match="kind"):
        buttock.fit_mass_law([600.0, 700.0], [1.0, 2.0], kind="cubic")
    with pytest.raises(ValueError, match="equal length"):
        buttock.fit_mass_law([600.0, 700.0], [1.0])
    # a NaN pair is dropped: the two remaining points define the line exactly
    law2 = buttock.fit_mass_law([600.0, 700.0, 800.0], [1.0, np.nan, 5.0])
    assert law2.n_points == 2 and law2.coefficients == pytest.approx((-11.0, 20.0), abs=1e-9)


def test_fit_to_seed004_fig14_is_increasing():
    o = published.seed004_optimal_mass()
    law = buttock.fit_mass_law(o["bleh_mm"], o["optimal_mass_kg"], kind="linear")
    assert law.coefficients[1] > 0  # the seed's "positive correlation trend"
    assert law.rms_residual_kg < 0.5  # the four points lie close to a line (hand fit: rms ~ 0.3 kg)


def _is_png(path):
    return path.exists() and path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plots_write_png(tmp_path):
    e = buttock.seed004_relative_errors()
    p1 = buttock.plot_error_vs_mass(e, tmp_path / "err.png")
    assert _is_png(p1)
    # one shape, no shape column, and a shape with no mass within 20 %
    assert _is_png(buttock.plot_error_vs_mass(e[e["shape"] == "shape1"].drop(columns="shape"), tmp_path / "one.png"))
    opt = buttock.optimal_by_shape(e).assign(gradient_optimal_kg=[1.2, 3.4])
    pub = published.seed004_optimal_mass()
    laws = [buttock.fit_mass_law(pub["bleh_mm"], pub["optimal_mass_kg"], kind=k) for k in ("linear", "exponential")]
    assert _is_png(buttock.plot_optimal_mass(opt, pub, laws, tmp_path / "opt.png"))
    assert _is_png(buttock.plot_optimal_mass(None, pub, laws[0], tmp_path / "opt_pub.png"))
    assert _is_png(buttock.plot_optimal_mass(opt, None, None, tmp_path / "opt_only.png"))
