"""``mjxleg.physics.knee_geometry`` and the study ``knee_criteria``.

References and tolerances:
- imposed motion and strain: hand-computed lengths of hand-made ligaments (pure shear, pure bending
  about the stated rotation centre), ``EXACT`` (1e-12 m / 1e-12 strain);
- rotation centres: the condyle spheres of ``model.build`` (the centre lies one condyle radius below
  each sphere centre), 1e-12 m;
- reduced pose: the model's own knee transform ``knee.knee_pose`` (jax, float32) without flexion
  and axial rotation, ``FLOAT32_TOL`` (1e-8 m);
- crossing search: roots of hand-made monotone functions to ``ROOT_TOL`` (1e-9), and the closed form
  ``critical_shear_exact`` on the real knee to ``ROOT_TOL`` m;
- the quick study: the exact column list of ``curves.csv`` and the files it writes.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mjxleg import constants as C
from mjxleg import studies
from mjxleg.errors import ParamError
from mjxleg.model import build as model
from mjxleg.physics import knee
from mjxleg.physics import knee_geometry as G
from mjxleg.studies import knee_criteria as study

EXACT = 1e-12
ROOT_TOL = 1e-9
FLOAT32_TOL = 1e-8  # m: knee.knee_pose computes in jax float32 (~6e-8 relative of ~50 mm)
LAT = np.array([-0.025, 0.0, -0.024])   # hand-made rotation centres (m), x medial
MED = np.array([0.025, 0.0, -0.024])


def _hand_knee(femur, tibia, rest) -> G.KneeGeometry:
    return G.KneeGeometry(("X",), np.array([femur], float), np.array([tibia], float), np.array([rest], float),
                          LAT, MED, "hand-made")


def test_pure_shear_along_the_ligament_axis():
    """Attachments 30 mm apart along x only: +5 mm shear (tibia +x) makes 35 mm, -5 mm makes 25 mm;
    strain against a 28 mm rest length = 35/28 - 1 and 25/28 - 1."""
    kg = _hand_knee((0.010, 0.0, -0.024), (0.040, 0.0, -0.024), 0.028)
    L = G.ligament_lengths(kg, np.array([0.005, -0.005, 0.0]), 0.0, 0.0)[:, 0]
    np.testing.assert_allclose(L, [0.035, 0.025, 0.030], atol=EXACT)
    e = G.ligament_strain(kg, 0.005, 0.0, 0.0)[0]
    assert e == pytest.approx(0.035 / 0.028 - 1, abs=EXACT)


def test_pure_shear_across_a_vertical_ligament():
    """A vertical 40 mm ligament sheared 9 mm: L = sqrt(40^2 + 9^2) = 41 mm (a 9-40-41 triangle)."""
    kg = _hand_knee((0.0, 0.0, 0.016), (0.0, 0.0, -0.024), 0.040)
    assert G.ligament_lengths(kg, 0.009, 0.0, 0.0)[0] == pytest.approx(0.041, abs=EXACT)
    assert G.ligament_lengths(kg, -0.009, 0.0, 0.0)[0] == pytest.approx(0.041, abs=EXACT)


def test_compression_moves_the_tibia_towards_the_femur():
    """3 mm of compression shortens the vertical 40 mm ligament to 37 mm."""
    kg = _hand_knee((0.0, 0.0, 0.016), (0.0, 0.0, -0.024), 0.040)
    assert G.ligament_lengths(kg, 0.0, 0.0, 0.003)[0] == pytest.approx(0.037, abs=EXACT)


def test_pure_valgus_rotates_about_the_lateral_centre():
    """Valgus 10 deg about c = LAT: a tibial point c + (r, 0, 0) goes to c + (r cos, 0, -r sin) by hand
    (the medial side drops, the joint opens medially); the centre itself does not move."""
    r, th = 0.05, math.radians(10.0)
    p = np.array([LAT + [r, 0.0, 0.0], LAT])
    got = G.tibia_points(p, 0.0, th, 0.0, LAT, MED)
    np.testing.assert_allclose(got[0], LAT + [r * math.cos(th), 0.0, -r * math.sin(th)], atol=EXACT)
    np.testing.assert_allclose(got[1], LAT, atol=EXACT)
    # a ligament from c + (r, 0, h) to the same tibial point: L = sqrt((r cos - r)^2 + (h + r sin)^2)
    h = 0.02
    kg = _hand_knee(LAT + [r, 0.0, h], LAT + [r, 0.0, 0.0], 0.02)
    want = math.hypot(r * math.cos(th) - r, h + r * math.sin(th))
    assert G.ligament_lengths(kg, 0.0, th, 0.0)[0] == pytest.approx(want, abs=EXACT)


def test_pure_varus_rotates_about_the_medial_centre():
    """Varus -8 deg about c = MED: c + (-r, 0, 0) goes to c + (-r cos, 0, -r sin 8 deg) (the lateral side
    drops); the medial centre is fixed, the lateral one is not used."""
    r, th = 0.05, math.radians(-8.0)
    p = np.array([MED + [-r, 0.0, 0.0], MED])
    got = G.tibia_points(p, 0.0, th, 0.0, LAT, MED)
    np.testing.assert_allclose(got[0], MED + [-r * math.cos(th), 0.0, r * math.sin(th)], atol=EXACT)
    assert got[0][2] < MED[2]
    np.testing.assert_allclose(got[1], MED, atol=EXACT)


def test_shear_is_applied_after_the_rotation():
    """s shifts the rotated point by (s, 0, 0): the displacement of the rotation centre is the shear."""
    th, s = math.radians(12.0), 0.004
    p = np.array([[0.01, 0.02, -0.03]])
    np.testing.assert_allclose(G.tibia_points(p, s, th, 0.0, LAT, MED) - G.tibia_points(p, 0.0, th, 0.0, LAT, MED),
                               [[[s, 0.0, 0.0]]][0], atol=EXACT)


def test_rotation_centres_are_under_the_model_condyles():
    """model.build: condyle sphere centres (femur_4 frame) minus the knee offset, one radius above the
    plateau; the lateral one at x < 0 (x medial), the medial one at x > 0."""
    lm = model.build("us50m", "wittek2000")
    kg = G.knee_geometry("us50m", "wittek2000")
    cond = lm.condyle_local - lm.knee_in_femur - [0.0, 0.0, lm.condyle_radius]   # medial, lateral
    np.testing.assert_allclose(kg.medial_centre, cond[0], atol=EXACT)
    np.testing.assert_allclose(kg.lateral_centre, cond[1], atol=EXACT)
    assert kg.lateral_centre[0] < 0 < kg.medial_centre[0]
    assert kg.lateral_centre[2] == pytest.approx(lm.plateau_point[2], abs=EXACT)


def test_unloaded_strain_is_the_seed002_prestrain():
    """wittek2000: every ligament at 5 % of its untensed length in the unloaded pose (seed 002)."""
    kg = G.knee_geometry()
    assert kg.names == ("ACL", "PCL", "LCL", "MCL", "PMCL")
    np.testing.assert_allclose(G.ligament_strain(kg, 0.0, 0.0, 0.0), float(C.LIG_PRESTRAIN), atol=EXACT)


def test_sign_conventions_on_the_real_knee():
    """Valgus opens the medial side (MCL and PMCL lengthen), varus the lateral side (LCL lengthens)."""
    kg = G.knee_geometry()
    e0 = G.ligament_strain(kg, 0.0, 0.0, 0.0)
    ev = G.ligament_strain(kg, 0.0, math.radians(5.0), 0.0)
    er = G.ligament_strain(kg, 0.0, math.radians(-5.0), 0.0)
    for n in ("MCL", "PMCL"):
        assert ev[kg.index(n)] > e0[kg.index(n)] > er[kg.index(n)]
    assert er[kg.index("LCL")] > e0[kg.index("LCL")] > ev[kg.index("LCL")]


def test_reduced_pose_reproduces_the_model_knee_transform():
    """For knee DOFs without flexion/axial rotation, t + R_y(q3) p (knee.knee_pose) equals
    tibia_points(p, shear, bending, compression) with the reduced pose, valgus and varus; 1e-8 m (float32)."""
    kg = G.knee_geometry()
    for q3 in (0.15, -0.1):
        q = np.array([0.004, 0.001, -0.002, q3, 0.0, 0.0])
        t, R = knee.knee_pose(q)
        want = np.asarray(t) + kg.tibia @ np.asarray(R).T
        pose = G.reduced_pose(q, kg)
        got = G.tibia_points(kg.tibia, pose["shear"], pose["bending"], pose["compression"], kg.lateral_centre,
                             kg.medial_centre) + [0.0, float(pose["drawer"]), 0.0]
        np.testing.assert_allclose(got, want, atol=FLOAT32_TOL, rtol=0)


@pytest.mark.parametrize("f, level, root", [
    (lambda x: 2.0 * x + 1.0, 0.5, -0.25),
    (lambda x: x**3, 0.125, 0.5),
    (lambda x: np.exp(-x), 1.0, 0.0),      # falling; the root is a grid sample
    (lambda x: 0.01 * x + 0.003, 0.0, -0.3),
])
def test_crossing_search_finds_the_root_of_a_monotone_function(f, level, root):
    """Hand-made monotone functions on [-1, 1]: the single root, to 1e-9."""
    got = G.find_crossings(f, -1.0, 1.0, level)
    assert got.shape == (1,)
    assert got[0] == pytest.approx(root, abs=ROOT_TOL)


def test_crossing_search_reports_no_crossing_and_two_crossings():
    """x^2 + 1 never reaches 0 (empty); a monotone function whose root is outside the interval (empty);
    x^2 reaches 0.25 twice, at -0.5 and +0.5."""
    assert G.find_crossings(lambda x: x**2 + 1.0, -1.0, 1.0, 0.0).size == 0
    assert G.find_crossings(lambda x: x + 2.0, -1.0, 1.0, 0.0).size == 0
    np.testing.assert_allclose(G.find_crossings(lambda x: x**2, -1.0, 1.0, 0.25), [-0.5, 0.5], atol=ROOT_TOL)


def test_crossing_search_matches_the_closed_form_on_the_knee():
    """critical_shears (numerical) = critical_shear_exact (closed form) inside +/-30 mm, 1e-9 m."""
    kg = G.knee_geometry()
    lim = study.SHEAR_LIMIT_M
    eps = float(C.LIG_RUPTURE_STRAIN)
    for name in kg.names:
        for b in (-15.0, -3.0, 0.0, 7.0, 18.0):
            for u in study.COMPRESSIONS_M:
                num = G.critical_shears(kg, name, math.radians(b), u, eps, lim)
                ex = G.critical_shear_exact(kg, name, math.radians(b), u, eps)
                ex = ex[np.abs(ex) <= lim]
                np.testing.assert_allclose(num, ex, atol=ROOT_TOL, err_msg=f"{name} {b} deg {u} m")
                for s in num:
                    assert G.ligament_strain(kg, s, math.radians(b), u)[kg.index(name)] == pytest.approx(eps, abs=1e-9)


def test_bad_input_raises_param_error_naming_the_field():
    with pytest.raises(ParamError, match="anthropometry"):
        G.knee_geometry("us95m")
    with pytest.raises(ParamError, match="ligament_set"):
        G.knee_geometry("us50m", "madymo")
    with pytest.raises(ParamError, match="ligaments"):
        G.knee_geometry("us50m", "wittek2000", ligaments=("ACL", "XCL"))
    with pytest.raises(ParamError, match="ligament must be one of"):
        G.knee_geometry().index("AMCL")
    with pytest.raises(ParamError, match="lo < hi"):
        G.find_crossings(lambda x: x, 1.0, -1.0, 0.0)
    with pytest.raises(ParamError, match="n must be"):
        G.find_crossings(lambda x: x, -1.0, 1.0, 0.0, n=1)


def test_quick_study_writes_curves_and_plot(tmp_path):
    """``knee_criteria`` quick: curves.csv with exactly the study's columns, every shear within +/-30 mm,
    crossings for ACL, PCL, LCL and MCL; summary.csv/parquet and the plot; registered in STUDIES."""
    assert "knee_criteria" in studies.STUDIES and studies.STUDIES["knee_criteria"] is study
    summary = studies.run("knee_criteria", tmp_path, quick=True)
    cv = pd.read_csv(tmp_path / "curves.csv")
    assert list(cv.columns) == ["ligament", "axial_compression_mm", "bending_deg", "critical_shear_mm"]
    assert set(cv["ligament"]) >= {"ACL", "PCL", "LCL", "MCL"}
    assert set(cv["axial_compression_mm"]) == {0.0, 3.0}
    assert cv["critical_shear_mm"].abs().max() <= 30.0 + 1e-9
    assert cv["bending_deg"].between(-20, 20).all()
    assert (tmp_path / "knee_criteria.png").stat().st_size > 10_000
    assert (tmp_path / "summary.csv").exists()
    assert pd.read_parquet(tmp_path / "summary.parquet").shape == summary.shape
    assert len(summary) == 5 * 2  # ligaments x compressions
