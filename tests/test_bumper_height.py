"""Study ``bumper_height``: the quick run's table and plots, the simplified bumper, the criteria columns.

References and tolerances (each test names its own):
- the quick study: exactly the study's columns (then ours), one row per (model, variant, offset), each model's
  bumper at its knee height + offset (1e-3 mm, float32 heights), the plots written;
- the simplified bumper: the BLE and the lower stiffener carry no force in any case (exactly 0 kN);
- the regulation columns: mjxleg.injury.criteria applied to the row's own peaks (exact);
- bad input: ParamError naming the field.
"""

import numpy as np
import pandas as pd
import pytest

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.injury import criteria
from mjxleg.studies import bumper_height as study

ISSUE_COLUMNS = ["model", "variant", "bumper_offset_mm", "peak_shear_mm", "peak_bending_deg", "peak_tibia_accel_g",
                 "acl_strain_pct", "pcl_strain_pct", "mcl_strain_pct", "lcl_strain_pct", "eevc_pass",
                 "flexpli_r127_pass", "euroncap_points"]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bumper_height")
    return out, study.run(out, quick=True)


@pytest.mark.slow
def test_quick_study_table_and_plots(quick):
    """The study's columns are all there, in its order; one row per quick case; each bumper sits at its model's knee
    height + offset (1e-3 mm); the plots exist (size > 0)."""
    out, summary = quick
    df = pd.read_csv(out / "summary.csv")
    assert [c for c in df.columns if c in ISSUE_COLUMNS] == ISSUE_COLUMNS
    assert list(df.columns) == study.COLUMNS
    cases = {(m, "baseline", o) for m in study.QUICK_MODELS for o in study.QUICK_OFFSETS_MM}
    assert set(zip(df["model"], df["variant"], df["bumper_offset_mm"])) == cases and len(df) == len(cases)
    assert np.allclose(df["bumper_height_mm"], df["knee_height_mm"] + df["bumper_offset_mm"], atol=1e-3)
    knee = df.set_index("model")["knee_height_mm"]
    assert np.allclose(knee.loc["isolated_0kg"], 1e3 * C.ANTHROPOMETRIES[study.ANTHROPOMETRY].knee_height, atol=1e-3)
    assert (df["status"] == "ok").all() and (df["peak_bumper_force_kN"] > 0).all()
    for name in ("peak_shear_bending.png", "kinematics_plus80mm.png", "findings.csv"):
        assert (out / name).stat().st_size > 0, name


@pytest.mark.slow
def test_simplified_bumper_only_the_bumper_strikes(quick):
    """The BLE and the lower stiffener are parked out of reach: they carry exactly 0 kN in every case."""
    _, summary = quick
    assert (summary["peak_other_parts_force_kN"] == 0.0).all()
    p = study.simplified_bumper(0.5)
    assert float(p.ble_setback) == float(p.lbs_setback) == study.PARKED_SETBACK


@pytest.mark.slow
def test_regulation_columns_are_the_criteria_of_the_row(quick):
    """eevc_pass is criteria.eevc_pass of the row's shear, bending and tibia acceleration; the legform has no
    ligament or tibia gauges, so its Flex-PLI outcomes are NA; the human's come from criteria (exact)."""
    out, summary = quick
    rows = pd.read_csv(out / "rows.csv")
    for _, r in rows.iterrows():
        want = bool(criteria.eevc_pass(1e-3 * r["peak_shear_mm"], np.radians(r["peak_bending_deg"]),
                                       float(C.G0) * r["peak_tibia_accel_g"]))
        assert bool(r["eevc_pass"]) == want
        if r["model"] == "eevc_legform":
            assert pd.isna(r["flexpli_r127_pass"]) and pd.isna(r["euroncap_points"])
        else:
            args = (r["tibia_moment_Nm"], 1e-3 * r["mcl_elongation_mm"], 1e-3 * r["acl_elongation_mm"],
                    1e-3 * r["pcl_elongation_mm"])
            assert bool(r["flexpli_r127_pass"]) == bool(criteria.flexpli_r127_pass(*args))
            assert r["euroncap_points"] == pytest.approx(float(criteria.euroncap_points(*args)), abs=1e-12)


def test_bad_input_names_the_field():
    """Bad input raises ParamError naming the field and its range."""
    with pytest.raises(ParamError, match="bumper_height = 2 m is out of range"):
        study.simplified_bumper(2.0)
    with pytest.raises(ParamError, match="quick must be True or False"):
        study.run("/tmp/never-written", quick="yes")
