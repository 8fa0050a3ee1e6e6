"""Component rigs (``mjxleg.rigs.components``) and the study ``components``.

References and tolerances:
* the 3-point bending rig against the closed form of a pin-pinned hinge chain (``w = sum g_i^2 / k_i`` per
  newton; one hinge with a preload: ``(L/4)^2 / (k - P L/4)``), rel. 1e-5 in float32;
* its failure force against ``4 M_fail / L`` (load at a hinge in mid-span), rel. 1e-3 (the 0.1 ms sampling);
* a linear pad in series against ``u / (c + h / (E A))``, rel. 1e-4;
* the rig's derivative with respect to the bone EI scale against central finite differences in float64,
  rel. 1e-6;
* the knee valgus rig: equilibrium of the free DOFs (residual < 1e-2 N or N m, float32 Newton) and the
  failure where the largest strain crosses the rupture strain (1e-3 of strain);
* ``calibrate_function`` against a known optimum (a rig curve made at scale 0.6), rel. 1e-4;
* the Ivarsson 2009 files against their README (the pure-bending peaks), 0.01 kN.
"""

import json
import math
import os
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

from mjxleg import constants as C
from mjxleg.calibration.lsq import calibrate_function
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model import published
from mjxleg.model.build import build
from mjxleg.physics import knee as K
from mjxleg.rigs import components as R


@pytest.fixture(scope="module")
def lm():
    return build("us50m")


@pytest.fixture(scope="module")
def p():
    return P.default_params(param_set="assumed")


def _closed_form_compliance(beam, span, centre):
    lo = centre - span / 2
    x = beam.hinge_at - lo
    inside = (x > 0) & (x < span)
    a = span / 2
    g = np.where(x <= a, x * (span - a), a * (span - x)) / span
    return float(np.sum(g[inside] ** 2 / beam.stiffness[inside]))


def test_three_point_bending_matches_the_hinge_chain_closed_form(lm, p):
    beam = R.bone_beam(lm, "femur")
    t = np.linspace(0, 0.01, 11)
    u = 1e-3 * np.linspace(0, 1, 11)
    o = R.three_point_bending(beam, p, span=0.25, time=t, displacement=u)
    c = _closed_form_compliance(beam, 0.25, beam.length / 2)
    np.testing.assert_allclose(np.asarray(o["force"])[1:], u[1:] / c, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(o["deflection"]), u, rtol=1e-5, atol=1e-9)
    assert o["hinges"] == ("femur_up", "femur_mid", "femur_low")


def test_failure_force_is_four_moments_over_the_span(lm, p):
    beam = R.bone_beam(lm, "femur")
    t = np.arange(0, 0.03, 1e-4)
    o = R.three_point_bending(beam, p, span=0.25, time=t, displacement=1.5 * t)
    assert float(o["failure_force"]) == pytest.approx(4 * float(C.FEMUR_FAILURE_MOMENT) / 0.25, rel=1e-3)
    failed = np.asarray(o["failed"])
    assert failed[0] == 0 and failed[-1] == 1 and np.all(np.diff(failed) >= 0)


def test_preload_amplifies_the_moment_as_the_closed_form(p):
    k, L, P_ax = 3000.0, 0.3, 5000.0
    beam = R.Beam("femur", 0.3, np.array([0.15]), np.array([k]), ("femur_mid",))
    t = np.array([0.0, 1e-3])
    u = np.array([0.0, 2e-3])
    o = R.three_point_bending(beam, p.replace(bone_stiffness_scale=1.0), span=L, time=t, displacement=u,
                              axial_force=np.full(2, P_ax))
    c = (L / 4) ** 2 / (k - P_ax * L / 4)
    assert float(o["force"][1]) == pytest.approx(u[1] / c, rel=1e-5)
    # the hinge moment is F L / 4 + P w
    assert float(o["moment"][1, 0]) == pytest.approx(float(o["force"][1]) * L / 4 + P_ax * u[1], rel=1e-5)


def test_a_linear_pad_adds_its_compliance_in_series(lm, p):
    beam = R.bone_beam(lm, "femur")
    E, h, A = 2e6, 0.01, 5e-4
    pad = R.Pad(h, A, np.array([0.0, 1.0]), np.array([0.0, E]))
    u = np.array([0.0, 2e-3, 5e-3])
    o = R.three_point_bending(beam, p, span=0.25, time=np.arange(3) * 1e-3, displacement=u, pad=pad)
    c = _closed_form_compliance(beam, 0.25, beam.length / 2)
    np.testing.assert_allclose(np.asarray(o["force"])[1:], u[1:] / (c + h / (E * A)), rtol=1e-4)


def test_bad_rig_inputs_name_the_field(lm, p):
    beam = R.bone_beam(lm, "femur")
    with pytest.raises(ParamError, match="span"):
        R.three_point_bending(beam, p, span=-0.1, time=[0.0], displacement=[0.0])
    with pytest.raises(ParamError, match="holds none of its hinges"):
        R.three_point_bending(beam, p, span=0.06, time=[0.0], displacement=[0.0], centre=0.05)
    with pytest.raises(ParamError, match="bone must be one of"):
        R.bone_beam(lm, "fibula")


_GRAD_SCRIPT = """
import json, jax, numpy as np
jax.config.update("jax_enable_x64", True)
from mjxleg.model import params as P
from mjxleg.model.build import build
from mjxleg.rigs import components as R
from mjxleg.studies import components as S
beam = R.bone_beam(build("us50m"), "femur")
pad = S.pad()
t = np.arange(0, 0.012, 1e-4)
u = 1.4 * t
P_ax = np.full(len(t), 4000.0)
def f(s):
    p = P.default_params(param_set="assumed").replace(bone_stiffness_scale=s)
    return R.three_point_bending(beam, p, span=0.24, time=t, displacement=u, axial_force=P_ax, pad=pad)["force"][-1]
s, h = 0.6, 1e-6
print(json.dumps({"ad": float(jax.grad(f)(s)), "fd": float((f(s + h) - f(s - h)) / (2 * h)),
                  "dtype": str(f(s).dtype)}))
"""


def test_rig_derivative_matches_central_differences_float64():
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    out = subprocess.run([sys.executable, "-c", _GRAD_SCRIPT], capture_output=True, text=True, env=env, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["dtype"] == "float64"
    assert r["ad"] == pytest.approx(r["fd"], rel=1e-6)
    assert r["ad"] > 0


def test_knee_valgus_rig_is_in_equilibrium_and_fails_at_the_rupture_strain(lm, p):
    o = R.knee_valgus_bending(lm, p, max_angle=math.radians(30.0), n=61, rate=0.0)
    q = np.asarray(o["q"])
    for i in (10, 30, 60):
        res = np.asarray(K.knee_force(lm, p.replace(knee_muscle_tone=0.0), jnp.asarray(q[i])))[R.KNEE_FREE]
        assert np.max(np.abs(res)) < 1e-2
    m = np.asarray(o["moment"])
    assert np.all(np.diff(m) > 0)                       # a stiffening knee before the first failure
    i = int(o["failure_index"])
    assert o["ligaments"][i] in ("AMCL", "PMCL")
    strain = np.asarray(o["strain"])
    a = np.asarray(o["angle"])
    s_at = np.interp(float(o["failure_angle"]), a, strain[:, i])
    assert s_at == pytest.approx(float(p.lig_rupture_strain), abs=1e-3)
    # the muscle-tone restraint adds moment; the rate adds the ligament dampers
    on = R.knee_valgus_bending(lm, p, max_angle=math.radians(30.0), n=61, rate=0.0, muscle_tone=1.0)
    assert np.all(np.asarray(on["elastic_moment"])[10:] > m[10:])
    fast = R.knee_valgus_bending(lm, p, max_angle=math.radians(30.0), n=61)
    assert np.all(np.asarray(fast["moment"])[10:] > m[10:])


def test_calibrate_function_recovers_a_known_optimum(lm, p):
    beam = R.bone_beam(lm, "femur")
    t = np.arange(0, 0.01, 5e-4)
    u = 1.2 * t
    target = np.asarray(R.three_point_bending(beam, p.replace(bone_stiffness_scale=0.6), span=0.25, time=t,
                                              displacement=u)["force"])

    def residuals(pp):
        f = R.three_point_bending(beam, pp, span=0.25, time=t, displacement=u)["force"]
        return (f - target) / target.max()

    fit = calibrate_function(residuals, p, free=["bone_stiffness_scale"], bounds={"bone_stiffness_scale": (0.1, 4.0)},
                             starts={"bone_stiffness_scale": 1.0})
    assert fit.values["bone_stiffness_scale"] == pytest.approx(0.6, rel=1e-4)
    assert fit.on_bound == ()
    near = calibrate_function(residuals, p, free=["bone_stiffness_scale"],
                              bounds={"bone_stiffness_scale": (0.7, 4.0)}, starts={"bone_stiffness_scale": 1.0})
    assert near.on_bound == ("bone_stiffness_scale",)


def test_corridor_fraction_counts_points_inside_the_polygon():
    """studies.components.corridor_fraction on a hand-made square corridor (inner = lower edge, outer = upper
    edge): two of four points inside (exact)."""
    from mjxleg.studies import components

    c = pd.DataFrame([dict(mode="bending", curve=k, point=i, time_ms=t, force_kN=f)
                      for k, pts in (("inner", [(0, 0), (10, 0)]), ("outer", [(0, 5), (10, 5)]))
                      for i, (t, f) in enumerate(pts)])
    assert components.corridor_fraction(c, "bending", [1, 5, 11, 5], [1, 4, 1, 6]) == 0.5


def test_ivarsson_files_match_their_readme():
    setup = published.ivarsson2009_setup()
    assert len(setup) == 23 and set(setup["mode"]) == {"combined", "bending"}
    force = published.ivarsson2009_channel("force")
    peaks = {"1_34": 5.92, "1_37": 3.19, "1_38": 5.55, "2_06": 6.12, "2_07b": 4.95}
    for tid, kn in peaks.items():
        assert force[tid].max() / 1e3 == pytest.approx(kn, abs=0.01)
    bending = list(setup[setup["mode"] == "bending"]["test"])
    assert published.ivarsson2009_channel("axial_force")[bending].abs().max().max() == 0
    d = published.ivarsson2009_channel("displacement")
    assert 0.03 < d["1_34"].max() < 0.04   # metres (the file's mm)
    with pytest.raises(ValueError, match="channel"):
        published.ivarsson2009_channel("strain")


@pytest.mark.slow
def test_components_study_quick(tmp_path):
    from mjxleg.studies import components
    summary = components.run(tmp_path, quick=True)
    comp = pd.read_csv(tmp_path / "components.csv")
    assert {"fitted", "sourced", "predicted"} <= set(comp["status"])
    assert comp["test"].nunique() >= 5
    fem = comp[(comp["test"] == "femur_3pt_bending") & (comp["metric"] == "failure_moment")]
    assert (fem["status"] == "sourced").all() and np.allclose(fem["ours"], float(C.FEMUR_FAILURE_MOMENT))
    assert not comp[comp["counted"]]["status"].isin(["fitted", "sourced"]).any()
    pars = pd.read_csv(tmp_path / "parameters.csv")
    assert pars["value"].between(*components.FIT_BOUNDS).all()
    for f in ("curves_ivarsson2009.csv", "curves_knee_valgus.csv", "curves_bone_3pt.csv",
              "ivarsson2009_force_time.png", "ivarsson2009_corridors.png", "knee_valgus.png", "summary.csv"):
        assert (tmp_path / f).is_file()
    assert int(summary["counted_rows"].iloc[0]) == 4
