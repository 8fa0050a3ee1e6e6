"""The Bunketorp car-front rig of seed 000 (``mjxleg.rigs.bunketorp``) and the study ``bunketorp1983``.

References and tolerances (each test names its own):
- the transcription of seed 000 Tables 2-6: the seed's printed numbers, exact (1e-12);
- the series combination of two characteristics: hand-computed deflections, 1e-12 m (numpy) and the
  rollout's own interpolation ``forces.piecewise_linear`` in float32, 1e-5 relative;
- the quick study: exactly the required columns, one row per configuration, the published numbers
  beside ours exactly;
- bad input: a ``ParamError`` whose message names the field (and the allowed values or range).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model import data, published
from mjxleg.physics import curves
from mjxleg.physics import forces as F
from mjxleg.rigs import bunketorp as B
from mjxleg.studies import bunketorp1983 as study

EXACT = 1e-12
F32_REL = 1e-5
F32_ABS = 1e-7     # a length in m stored as a float32 Params leaf
ORDER = ["rigid-high", "less-rigid-high", "soft-high", "less-rigid-lower"]
# the columns the study specifies, in its order
REQUIRED = ["configuration", "peak_force_kN", "peak_force_test_kN", "peak_accel_g", "peak_accel_test_g",
            "condyle_medial_force_kN", "condyle_lateral_force_kN", "mcl_strain_pct", "acl_strain_pct",
            "pcl_strain_pct", "mcl_ais", "acl_ais", "pcl_ais", "tibia_fractured", "fracture_time_ms"]


# ----------------------------------------------------------------------------------------------
# seed 000 tables
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("col, values", [
    ("bumper_level_mm", [450, 450, 450, 325]),                 # Table 2
    ("hood_edge_level_mm", [800, 800, 800, 800]),              # Table 2
    ("peak_force_test_kN", [7.4, 2.4, 2.6, 2.2]),              # Table 3, test means (N = 5)
    ("peak_force_seed_kN", [7.2, 2.5, 2.2, 2.5]),              # Table 3, simulations
    ("peak_accel_test_g", [263, 87, 68, 93]),                  # Table 4, test means
    ("peak_accel_seed_g", [520, 125, 80, 120]),                # Table 4, simulations
    ("condyle_medial_force_seed_kN", [0.20, 0.20, 0.15, 0.15]),  # Table 5, MC
    ("condyle_lateral_force_seed_kN", [6.0, 9.8, 9.1, 1.9]),   # Table 5, LC
    ("mcl_strain_seed_pct", [20, 19, 17, 6]),                  # Table 6 (rigid-high printed as ">20")
    ("acl_strain_seed_pct", [17, 6, 5, 3]),
    ("pcl_strain_seed_pct", [11, 4, 4, 2]),
])
def test_seed000_tables_transcribed(col, values):
    """Seed 000 Tables 2-6 as printed, one row per configuration in Table 2's order; exact (1e-12)."""
    tab = published.seed000_table()
    assert list(tab["configuration"]) == ORDER
    assert np.allclose(tab[col].to_numpy(float), values, rtol=0, atol=EXACT)


def test_seed000_mcl_lower_bound_and_bumper_types():
    """Table 6 prints the rigid-high MCL strain as ">20"; Table 2 names the bumper types. Exact."""
    tab = published.seed000_table().set_index("configuration")
    assert list(tab["mcl_strain_seed_relation"]) == [">", "=", "=", "="]
    assert list(tab["bumper_type"]) == ["rigid", "less-rigid", "soft", "less-rigid"]


def test_seed000_per_test_ais():
    """Seed 000 Tables 5-6, the damage of each of the 5 tests per configuration: codes as printed, "3-" -> AIS 3
    (Table 1), "[3]" = tibial fracture (less-rigid-high tests 2 and 4 only). Exact."""
    t = published.seed000_tests()
    assert len(t) == 20 and (t.groupby("configuration").size() == 5).all()

    def codes(name, col):
        return list(t.loc[t["configuration"] == name, f"{col}_code"])

    assert codes("rigid-high", "mcl_ais") == ["3"] * 5
    assert codes("rigid-high", "acl_ais") == ["0", "3", "3", "3-", "3-"]
    assert codes("rigid-high", "condyle_lateral_ais") == ["3-", "0", "3-", "0", "0"]
    assert list(t.loc[t["configuration"] == "rigid-high", "condyle_lateral_ais"]) == [3, 0, 3, 0, 0]
    assert codes("less-rigid-high", "acl_ais") == ["2", "0", "0", "0", "0"]
    assert codes("soft-high", "pcl_ais") == ["0", "3", "3", "0", "3-"]
    assert codes("less-rigid-lower", "mcl_ais") == ["3-", "3-", "3", "2", "2"]
    assert (t["condyle_medial_ais"] == 0).all()
    frac = t[t["tibia_fractured"]]
    assert list(zip(frac["configuration"], frac["test"])) == [("less-rigid-high", 2), ("less-rigid-high", 4)]
    assert list(t.loc[t["configuration"] == "less-rigid-high", "bone_damage"]) == ["(3)", "[3]", "(3)", "[3]", ""]


# ----------------------------------------------------------------------------------------------
# soft tissue in series
# ----------------------------------------------------------------------------------------------
def _force_at(curve, pen):
    """The rollout's loading law (forces.piecewise_linear, float32) on ``curve`` at penetrations ``pen`` (m)."""
    c = jnp.asarray(curve, jnp.float32)
    return np.asarray(F.piecewise_linear(jnp.asarray(pen, jnp.float32), c[0], c[1]), float)


def test_series_of_two_linear_springs():
    """Hand case: 100 N/mm in series with 300 N/mm is 75 N/mm (1/k = 1/k1 + 1/k2): 1.5 kN at 20 mm, also beyond the
    curves' last points (extrapolation). Deflections 1e-12 m; forces through forces.piecewise_linear 1e-5 relative."""
    a = ((0.0, 0.010), (0.0, 1000.0))   # 100 N/mm
    b = ((0.0, 0.010), (0.0, 3000.0))   # 300 N/mm
    c = curves.series(a, b)
    assert np.allclose(c[1], [0.0, 1000.0, 3000.0], atol=EXACT)
    assert np.allclose(c[0], [0.0, 0.010 + 0.010 / 3, 0.030 + 0.010], atol=EXACT)
    assert _force_at(c, [0.020, 0.080]) == pytest.approx([1500.0, 6000.0], rel=F32_REL)


def test_series_of_piecewise_curves_hand_case():
    """Hand case: a = 100 N/mm; b = 50 N/mm to 500 N, then 200 N/mm.  At the union of the force levels
    (0, 500, 1000, 2500 N) the deflections add: d_a = 0, 5, 10, 25 mm, d_b = 0, 10, 12.5, 20 mm, so the series curve
    is (0, 15, 22.5, 45) mm.  At 30 mm the force is 1.5 kN (d_a = d_b = 15 mm); at 60 mm, past every point,
    2.5 kN + 15 mm x (1/(1/100 + 1/200)) N/mm = 3.5 kN.  Deflections 1e-12 m; forces 1e-5 relative (float32)."""
    a = ((0.0, 0.010), (0.0, 1000.0))
    b = ((0.0, 0.010, 0.020), (0.0, 500.0, 2500.0))
    c = curves.series(a, b, names=("a", "b"))
    assert np.allclose(c[1], [0.0, 500.0, 1000.0, 2500.0], atol=EXACT)
    assert np.allclose(c[0], [0.0, 0.015, 0.0225, 0.045], atol=EXACT)
    assert _force_at(c, [0.030, 0.060]) == pytest.approx([1500.0, 3500.0], rel=F32_REL)
    # a series combination is never stiffer than either part: not the parallel (force-adding) law
    assert _force_at(c, [0.030])[0] < min(_force_at(a, [0.030])[0], _force_at(b, [0.030])[0])


def test_pad_curve_keeps_the_curve():
    """pad_curve inserts points on existing segments: the same force at any penetration, extrapolation included
    (float32 interpolation, 1e-5 relative), on exactly n points."""
    c = curves.series(C.BUNKETORP_BUMPER_CURVES["soft"], B.leg_tissue_curve())
    p = curves.pad_curve(c, c.shape[1] + 3)
    assert p.shape == (2, c.shape[1] + 3)
    pen = np.linspace(0.0, 0.4, 57)
    assert _force_at(p, pen) == pytest.approx(_force_at(c, pen), rel=F32_REL, abs=1e-3)


def test_series_curve_matches_series():
    """series_curve (JAX, fixed n_a + n_b points, traceable) is the same characteristic as series (numpy, exact):
    for every bumper structure with the leg tissue, and for the hand case above, the force through
    forces.piecewise_linear at 0-400 mm (past every point) agrees within 0.2 % + 0.5 N (float32 and the
    micrometre point offsets of series_curve on stiff segments; reference: series). A shared breakpoint force (both
    curves at 1000 N) still gives strictly increasing penetrations."""
    pen = np.linspace(0.0, 0.4, 161)
    cases = [(C.BUNKETORP_BUMPER_CURVES[t], B.leg_tissue_curve()) for t in B.BUMPER_TYPES]
    cases.append((((0.0, 0.010), (0.0, 1000.0)), ((0.0, 0.010, 0.020), (0.0, 500.0, 2500.0))))
    for a, b in cases:
        exact = curves.series(a, b)
        c = np.asarray(F.series_curve(np.asarray(a, np.float32), np.asarray(b, np.float32)), float)
        assert c.shape == (2, len(a[0]) + len(b[0]))
        assert np.all(np.diff(c[0]) > 0) and c[0, 0] == 0.0
        assert _force_at(c, pen) == pytest.approx(_force_at(exact, pen), rel=2e-3, abs=0.5)
    tie = np.asarray(F.series_curve(np.array([[0.0, 0.01], [0.0, 1000.0]]), np.array([[0.0, 0.02], [0.0, 1000.0]])))
    assert np.all(np.diff(tie[0]) > 0)
    # 100 and 50 N/mm in series: 33.3 N/mm; the point offsets (1-2 um) shift the force by <= 0.1 N at 15 mm
    assert _force_at(tie, [0.015, 0.06]) == pytest.approx([500.0, 2000.0], rel=1e-3)


def test_characteristic_scales_structure_before_the_tissue():
    """characteristic(structure, f, s): the structure's forces x f and penetrations x s, then the 10 mm leg layer
    in series (hand case against series of the scaled curve, 0.2 % + 0.5 N); f = s = 1 is bumper_leg_curve's
    start characteristic; the scales are checked against FIT_BOUNDS (ParamError naming the field)."""
    raw = np.asarray(C.BUNKETORP_BUMPER_CURVES["less-rigid"], float)
    pen = np.linspace(0.0, 0.3, 121)
    got = np.asarray(B.characteristic(B.structure_curve("less-rigid"), 0.5, 2.0), float)
    want = curves.series(np.stack([raw[0] * 2.0, raw[1] * 0.5]), B.leg_tissue_curve())
    assert _force_at(got, pen) == pytest.approx(_force_at(want, pen), rel=2e-3, abs=0.5)
    assert np.array_equal(B.bumper_leg_curve("less-rigid"), B.fitted_curve("less-rigid", None))
    with pytest.raises(ParamError, match=r"bumper_stroke_scale = 9 is out of range; allowed range \[0.2, 5\]"):
        B.bumper_leg_curve("soft", stroke_scale=9.0)


def test_calibration_transform_builds_the_configuration_curve():
    """calibration_transform on calibration_params (the structure curve in bumper_curve) gives exactly the
    bumper_curve of configuration_params with the same scales (the fit and the study run the same characteristic;
    float32, 1e-6 relative + 1e-9 m)."""
    vals = {B.FORCE_SCALE: 0.4, B.STROKE_SCALE: 1.7}
    p = B.calibration_transform(B.calibration_params("less-rigid-lower"), vals)
    want = B.configuration_params("less-rigid-lower", 0.4, 1.7)
    assert np.allclose(np.asarray(p.bumper_curve), np.asarray(want.bumper_curve), rtol=1e-6, atol=1e-9)
    q = B.calibration_transform(B.calibration_params("rigid-high"), {B.FORCE_SCALE: 0.2})  # stroke not free: 1
    assert np.allclose(np.asarray(q.bumper_curve), B.bumper_leg_curve("rigid", 0.2), rtol=1e-6, atol=1e-9)


def test_rig_characteristics():
    """Every part curve of every configuration has CURVE_POINTS points (they batch); heights are seed 000 Table 2's
    (float32 leaves, 1e-7 m); the bumper + 10 mm leg layer and hood edge + 30 mm thigh layer are softer than either
    part alone (series); the rig has no lower stiffener (zero force). Reference: seed 000 Fig. 6 and its text; the
    shared-length rule of loads.frontend_geometry."""
    tissue = B.leg_tissue_curve()
    assert tissue[1, 1] == pytest.approx(float(C.BUNKETORP_LEG_TISSUE_STIFFNESS) * 0.010, rel=EXACT)
    for name in ORDER:
        p = B.configuration_params(name)
        for f in ("bumper_curve", "ble_curve", "lbs_curve"):
            assert np.shape(getattr(p, f)) == (2, B.CURVE_POINTS), (name, f)
        assert float(p.bumper_height) == pytest.approx(0.325 if name.endswith("lower") else 0.450, abs=F32_ABS)
        assert float(p.ble_height) == pytest.approx(0.800, abs=F32_ABS)
        assert np.all(np.asarray(p.lbs_curve)[1] == 0.0)
    pen = np.array([0.005, 0.02, 0.05])
    for t in B.BUMPER_TYPES:
        comb = _force_at(B.bumper_leg_curve(t), pen)
        assert np.all(comb < _force_at(C.BUNKETORP_BUMPER_CURVES[t], pen)) and np.all(comb < _force_at(tissue, pen))
    he = _force_at(B.hood_edge_thigh_curve(), pen)
    assert np.all(he < _force_at(C.BUNKETORP_HOOD_EDGE_CURVE, pen)) and np.all(he < _force_at(B.thigh_tissue_curve(),
                                                                                               pen))


def test_standing_rig_has_pelvis_on_hood_edge_and_hood_top():
    """The standing rig (model.build body "standing") makes the buttock sphere (the specimen's pelvis part and
    body mass, radius constants.BUTTOCK_SPHERE_RADIUS) a contact body of the front-end parts and of the hood top;
    the isolated limb of seed 004 (body "limb") has neither, so its studies are unchanged. Exact."""
    import mujoco

    from mjxleg import Scenario

    lm = B.scenario().model()
    butt = mujoco.mj_name2id(lm.mj, mujoco.mjtObj.mjOBJ_BODY, "buttock")
    assert lm.setup == "standing" and butt >= 0
    assert list(lm.contact_body[:9]) == list(lm.limbs[0].segment_body) and lm.contact_body[9] == butt
    assert lm.contact_radius[9] == float(C.BUTTOCK_SPHERE_RADIUS)
    assert list(lm.bonnet_body) == [butt] and lm.bonnet_radius[0] == float(C.BUTTOCK_SPHERE_RADIUS)
    iso = Scenario(anthropometry=B.ANTHROPOMETRY, setup="isolated", frontend=B.FRONTEND).model()
    assert iso.setup == "isolated" and len(iso.contact_body) == 9 and len(iso.bonnet_body) == 0


# ----------------------------------------------------------------------------------------------
# the summary, the fracture columns, the fit record, the render plan
# ----------------------------------------------------------------------------------------------
def _fake_rows(**extra) -> pd.DataFrame:
    """Rollout rows (results.rows columns the study reads) with hand-set metrics."""
    n = len(ORDER)
    d = {"configuration": ORDER, "bumper_force_kN": [7.0, 2.5, 2.7, 2.0], "tibia_accel_g": [500.0, 120, 80, 110],
         "tibia_accel_cfc180_g": [400.0, 100, 70, 90], "condyle_medial_force_kN": [0.2] * n,
         "condyle_lateral_force_kN": [6.0, 9.0, 9.0, 2.0], "ble_force_kN": [5.0] * n, "status": ["ok"] * n,
         "mcl_strain_pct": [25.0, 13.0, 17.0, 5.0], "acl_strain_pct": [11.9, 12.0, 15.0, 20.0],
         "pcl_strain_pct": [1.0, 2.0, 3.0, 4.0]}
    d.update(extra)
    return pd.DataFrame(d)


def test_summary_ais_and_missing_fracture_columns():
    """Ligament AIS from seed 000 Table 1 (mjxleg.injury.metrics.ligament_ais): < 12 % -> 1, 12-15 % -> 2, 15-20 % -> 3,
    >= 20 % -> 3; without the rollout's fracture columns no tibia fractures (False, NaN). Exact."""
    s = study._summary(_fake_rows(), {"rigid": {B.FORCE_SCALE: 0.5}}, study._roles(False, True))
    assert list(s.columns) == study.COLUMNS
    assert list(s["mcl_ais"]) == [3, 2, 3, 1]
    assert list(s["acl_ais"]) == [1, 2, 2, 3]
    assert list(s["mcl_ais_seed"]) == [3, 3, 3, 1]           # 20 (">20"), 19, 17, 6 %
    assert list(s["tibia_fractured"]) == [False] * 4 and s["fracture_time_ms"].isna().all()
    assert list(s["bumper_fit"]) == ["fitted"] * 4   # less-rigid-lower: fitted with less-rigid-high
    assert list(s[B.FORCE_SCALE]) == [0.5, 1.0, 1.0, 1.0] and list(s[B.STROKE_SCALE]) == [1.0] * 4
    assert s["peak_force_err_pct"].iloc[0] == pytest.approx(100 * (7.0 / 7.4 - 1), rel=EXACT)
    assert list(s["bone_damage_tests"])[1] == "(3) [3] (3) [3] -"


def test_summary_reads_fracture_columns_when_present():
    """When the rollout's fracturable joints run, rows carry tibia_fractured and tibia_fracture_time_ms; the study
    reports them as they are (exact)."""
    rows = _fake_rows(tibia_fractured=[False, True, False, False],
                      tibia_fracture_time_ms=[np.nan, 12.5, np.nan, np.nan])
    s = study._summary(rows, {}, study._roles(False, False))
    assert list(s["tibia_fractured"]) == [False, True, False, False]
    assert s["fracture_time_ms"].iloc[1] == 12.5 and s["fracture_time_ms"].drop(index=1).isna().all()


def test_impact_direction_accel_and_primary_peak():
    """Hand cases: the impact-direction peak of a = (0, 100, -300, 50) m/s^2 is 100 (not |-300|); a smooth 200 ms
    bump 50 sin^2(pi t / 0.2 s) m/s^2 (content far below 180 Hz, zero at both ends) passes CFC 180 unchanged, so its
    filtered peak is 50 within 1 %; the primary peak of a force history is its maximum up to the window, not a later
    one. Exact unless stated."""
    t = np.arange(4) * 1e-4
    raw, _, first = study.impact_accel_peaks(t, np.array([0.0, 100.0, -300.0, 50.0]), window_s=1e-4)
    assert raw == 100.0 and first == 100.0
    t = np.arange(2001) * 1e-4
    raw, filt, first = study.impact_accel_peaks(t, 50.0 * np.sin(np.pi * t / 0.2) ** 2, window_s=0.05)
    assert raw == pytest.approx(50.0, rel=EXACT) and filt == pytest.approx(50.0, rel=0.01)
    assert first == pytest.approx(25.0, rel=1e-9)   # 50 sin^2(pi/4): the bump is half way up at 50 ms
    t = np.arange(0, 0.0301, 1e-3)
    f = np.where(t < 0.0105, 1000.0 * t / 0.0105, 0.0) + np.where(np.abs(t - 0.02) < 1e-9, 5000.0, 0.0)
    assert study.primary_peak(t, f, 0.015) == pytest.approx(f[10], abs=EXACT)
    assert study.primary_peak(t, f, 0.025) == 5000.0


def test_fitted_characteristics_record(tmp_path):
    """fitted_characteristics reads the fit record (comment lines = provenance; a missing scale column is 1); a
    record missing a type, or a scale out of FIT_BOUNDS, is refused, naming it. Exact."""
    f = tmp_path / "fit.csv"
    f.write_text("# provenance\nbumper_type,bumper_force_scale,bumper_stroke_scale\nrigid,0.07,1\n"
                 "less-rigid,0.3,2.5\nsoft,0.7,1\n")
    assert B.fitted_characteristics(f) == {"rigid": {B.FORCE_SCALE: 0.07, B.STROKE_SCALE: 1.0},
                                           "less-rigid": {B.FORCE_SCALE: 0.3, B.STROKE_SCALE: 2.5},
                                           "soft": {B.FORCE_SCALE: 0.7, B.STROKE_SCALE: 1.0}}
    assert B.fitted_characteristics(tmp_path / "absent.csv") is None
    f.write_text("bumper_type,bumper_force_scale\nrigid,0.07\nless-rigid,0.3\nsoft,0.7\n")
    assert B.fitted_characteristics(f)["soft"] == {B.FORCE_SCALE: 0.7, B.STROKE_SCALE: 1.0}
    f.write_text("bumper_type,bumper_force_scale\nrigid,0.07\nsoft,0.7\n")
    with pytest.raises(ParamError, match="less-rigid"):
        B.fitted_characteristics(f)
    f.write_text("bumper_type,bumper_force_scale\nrigid,0.07\nless-rigid,30\nsoft,0.7\n")
    with pytest.raises(ParamError, match="bumper_force_scale = 30"):
        B.fitted_characteristics(f)


def test_recorded_fit_meets_table3():
    """The recorded fit (mjxleg/model/data/seed000_bunketorp_fit.csv, written by the full study) reached every
    Table-3 test mean within 10 % in its calibration rollouts (its model_peak_force_kN against target_peak_force_kN,
    one value per fitted configuration), and the less-rigid bumper was fitted to both of its configurations."""
    df = pd.read_csv(data.path(B.FIT_FILE), comment="#").set_index("bumper_type")
    for t in B.BUMPER_TYPES:
        model = np.array(str(df.loc[t, "model_peak_force_kN"]).split(), float)
        target = np.array(str(df.loc[t, "target_peak_force_kN"]).split(), float)
        assert len(model) == len(B.CALIBRATION_CONFIGURATION[t]) == len(target)
        assert np.allclose(target, np.array(study.target_forces(t)) / 1e3, atol=EXACT)
        assert np.all(np.abs(model / target - 1.0) <= study.FORCE_TOLERANCE), (t, model, target)
    assert df.loc["less-rigid", "fitted_to"] == "less-rigid-high less-rigid-lower"


def test_render_plan_picks_each_configuration():
    """render_plan: one variant per configuration; the base gives each its own bumper curve and heights (exact)."""
    sc, plan, base = study.render_plan(quick=True)
    assert sc.setup == "standing" and len(plan) == 4
    for i, name in enumerate(ORDER):
        row = {k: float(v) for k, v in plan.iloc[i].items()}
        p = base.replace(**row)
        fit = B.fitted_characteristics() or {}
        want = B.configuration_params(name, *B._fit_of(fit, B.configuration(name).bumper_type))
        assert np.array_equal(np.asarray(p.bumper_curve), np.asarray(want.bumper_curve))
        assert float(p.bumper_height) == pytest.approx(float(want.bumper_height), abs=EXACT)
    with pytest.raises(ParamError, match="configuration_index"):
        base.replace(configuration_index=7.0)


# ----------------------------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("call, field", [
    (lambda: B.configuration("rigid-low"), "configuration must be one of rigid-high"),
    (lambda: B.configuration_params("rigid-high", bumper_stiffness_scale=0.0),
     r"bumper_stiffness_scale = 0 1 is out of range; allowed range \[0.01, 10\]"),
    (lambda: B.configuration_params("rigid-high", force_scale=0.0),
     r"bumper_force_scale = 0 is out of range; allowed range \[0.01, 10\]"),
    (lambda: B.configuration_params("soft-high", bumper_height=1.2), "bumper_height = 1.2 m is out of range"),
    (lambda: B.configuration_params("soft-high", butt_mass=float("nan")), "butt_mass must be finite"),
    (lambda: B.batch_params(fit={"stiff": {}}), "fit: unknown bumper type 'stiff'"),
    (lambda: B.batch_params(fit={"soft": {"stiffness": 2.0}}), "fit\\['soft'\\]: unknown parameter 'stiffness'"),
    (lambda: curves.series(((0, 0.01), (0, 100)), ((0, 0.02, 0.01), (0, 1, 2))),
     "curve_b penetrations must start at 0 m and increase strictly"),
    (lambda: curves.series(((0, 0.01, 0.02), (0, 100, 100)), ((0, 0.01), (0, 1))),
     "curve_a forces must increase strictly"),
    (lambda: curves.pad_curve(((0, 0.01, 0.02), (0, 1, 2)), 2), "n must be an integer >= the 3 points"),
    (lambda: curves.tissue_curve(1e5, -0.01), r"thickness = -0.01 m is out of range; allowed range \(0, inf\) m"),
    (lambda: study.run("/tmp/never-written", quick="yes"), "quick must be True or False"),
])
def test_bad_input_names_the_field(call, field):
    """Bad input raises ParamError whose message names the field and the allowed values or range (regex match)."""
    with pytest.raises(ParamError, match=field):
        call()


# ----------------------------------------------------------------------------------------------
# the quick study (one compiled rollout of the four configurations, 10 ms)
# ----------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_quick_study_writes_the_summary(tmp_path):
    """``mjxleg run bunketorp1983 --quick``: summary.csv has exactly the required columns (the study's list, in its
    order), then the seed's published values and our extras; one row per configuration of Table 2; the published
    numbers beside ours are Tables 3-5's (exact); the fracture columns come from the rollout's fracturable joints
    (its tibia_min_alpha is in rows.csv) and a fracture time is given exactly when the tibia fractured; the plots
    of seed 000 Figs. 8-9 exist."""
    summary = study.run(tmp_path, quick=True)
    df = pd.read_csv(tmp_path / "summary.csv")
    assert study.REQUIRED_COLUMNS == REQUIRED
    assert list(df.columns) == REQUIRED + study.SEED_COLUMNS + study.EXTRA_COLUMNS
    assert list(df["configuration"]) == ORDER and len(summary) == 4
    assert np.allclose(df["peak_force_test_kN"], [7.4, 2.4, 2.6, 2.2], atol=EXACT)
    assert np.allclose(df["peak_accel_test_g"], [263, 87, 68, 93], atol=EXACT)
    assert np.allclose(df["peak_force_seed_kN"], [7.2, 2.5, 2.2, 2.5], atol=EXACT)
    assert np.allclose(df["condyle_lateral_force_seed_kN"], [6.0, 9.8, 9.1, 1.9], atol=EXACT)
    assert (df["status"] == "ok").all()
    assert (df["peak_force_kN"] > 0).all() and (df["peak_accel_g"] > 0).all()
    assert set(df["mcl_ais"]) <= {1, 2, 3}
    assert df["tibia_fractured"].dtype == bool
    assert (df["fracture_time_ms"].isna() == ~df["tibia_fractured"]).all()
    assert "tibia_min_alpha" in pd.read_csv(tmp_path / "rows.csv").columns
    for name in ("fig8_bumper_force.png", "fig9_leg_acceleration.png", "calibration.csv", "fitted_curves.csv",
                 "histories.parquet"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert math.isfinite(float(df["hood_edge_force_kN"].iloc[0]))
