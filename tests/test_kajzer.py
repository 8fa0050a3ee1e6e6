"""Kajzer shearing and bending rigs (seed 002).

References and tolerances:
- marker formulas: seed 002 Eqs. (1)-(2) on hand-made rigid-body kinematics, 1e-6 m / 1e-6 rad;
- Mertz normalisation: seed 002 Eq. (3) by hand, 1e-6 relative;
- boundary conditions: MuJoCo C (the fixed torso / hip centre, 1e-9 m) and one short batched MJX
  rollout of both rigs (the bending plate slides > 0.5 mm in 15 ms, the shearing ground exactly 0);
- the smooth rupture time: equals the hard rupture time for a sharp mask, to one step.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import mujoco
import numpy as np
import pandas as pd
import pytest

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.injury import metrics as M
from mjxleg.model import build as model
from mjxleg.model import published
from mjxleg.rigs import kajzer
from mjxleg.studies import kajzer as study

G = float(C.KAJZER_MARKER_G)
KNEE = np.array([0.0, 0.0, 0.5])
P1_BELOW, P3_ABOVE = 0.33, 0.05


def _markers(shear=0.0, beta=0.0):
    """P1, P2 (tibia) and P3 (femur) after the tibia translates ``shear`` in x and rotates ``beta``
    about the knee centre (distal end towards +x for beta > 0); the femur stays."""
    p0 = np.array([KNEE - [0, 0, P1_BELOW], KNEE - [0, 0, G], KNEE + [0, 0, P3_ABOVE]])
    p = p0.copy()
    for i, depth in ((0, P1_BELOW), (1, G)):
        p[i] = KNEE + [shear + depth * math.sin(beta), 0.0, -depth * math.cos(beta)]
    return jnp.asarray(p), jnp.asarray(p0)


@pytest.mark.parametrize("shear,beta", [(0.0, 0.0), (0.012, 0.0), (0.0, 0.2), (0.0, -0.15), (0.008, 0.25)])
def test_marker_formulas_on_hand_made_kinematics(shear, beta):
    """A tibia translated by s and rotated by beta about the knee centre reads D = s and beta:
    the g sin(beta) term removes P2's displacement due to the rotation."""
    p, p0 = _markers(shear, beta)
    d, b = M.kajzer_shear_and_bending(p, p0, G)
    assert float(b) == pytest.approx(beta, abs=1e-6)
    assert float(d) == pytest.approx(shear, abs=1e-6)


def test_shear_without_the_g_sin_beta_term_is_off_by_it():
    """Matsui et al. (1999) dropped g sin(beta) (seed 002): that reading would be off by exactly it."""
    p, p0 = _markers(0.0, 0.2)
    d, _ = M.kajzer_shear_and_bending(p, p0, G)
    y = np.asarray(p[:, 0] - p0[:, 0])
    assert y[1] - y[2] == pytest.approx(float(d) + G * math.sin(0.2), abs=1e-9)
    assert y[1] - y[2] == pytest.approx(G * math.sin(0.2), abs=1e-6)


def test_mertz_normalisation():
    """F_N = F sqrt(M_s / M) (seed 002 Eq. 3): the standard leg is unchanged, a quarter-mass leg doubles."""
    ms = float(C.KAJZER_STANDARD_LEG_MASS)
    assert float(M.mertz_normalised_force(1000.0, ms, ms)) == pytest.approx(1000.0, rel=1e-6)
    assert float(M.mertz_normalised_force(1000.0, ms / 4, ms)) == pytest.approx(2000.0, rel=1e-6)
    # the standard leg is the US 50th male's (thigh + shank + foot)
    assert kajzer.leg_mass("us50m") == pytest.approx(ms, rel=1e-6)
    assert kajzer.leg_mass("cn50m") < ms


def test_torso_is_fixed_hip_centre_does_not_move():
    """MuJoCo C: a large lateral force on the distal femur for 50 ms swings the femur about the hip,
    and the hip centre (the femur's joint to the fixed torso) does not move."""
    lm = model.build(setup="kajzer")
    mj, d = lm.mj, mujoco.MjData(lm.mj)
    mujoco.mj_forward(mj, d)
    femur1 = int(lm.segment_body[0])
    hip0 = d.xpos[femur1].copy()
    f4 = int(lm.segment_body[3])
    knee0 = d.xpos[f4].copy()
    d.xfrc_applied[f4, 0] = 2000.0
    for _ in range(500):
        mujoco.mj_step(mj, d)
    assert np.max(np.abs(d.xpos[femur1] - hip0)) < 1e-9
    assert d.xpos[f4][0] - knee0[0] > 0.05
    assert [mj.jnt_type[j] for j in range(mj.njnt)].count(mujoco.mjtJoint.mjJNT_FREE) == 0


def test_rig_has_one_striking_part_and_markers_at_seed_positions():
    lm = model.build(setup="kajzer")
    assert list(lm.frontend_active) == [1.0, 0.0, 0.0]
    mj, d = lm.mj, mujoco.MjData(lm.mj)
    mujoco.mj_kinematics(mj, d)
    pos = np.array([d.xpos[b] + d.xmat[b].reshape(3, 3) @ loc for b, loc in zip(lm.marker_body, lm.marker_local)])
    knee_z = d.xpos[lm.lig_tibia_body][2]
    an = C.US50M
    assert knee_z - pos[1, 2] == pytest.approx(G, abs=1e-9)                      # P2: g below the knee
    assert pos[2, 2] - knee_z == pytest.approx(float(C.KAJZER_MARKER_P3_ABOVE_KNEE), abs=1e-9)
    assert pos[0, 2] - (knee_z - an.shank_length) == pytest.approx(float(C.KAJZER_MARKER_P1_ABOVE_ANKLE), abs=1e-9)


def test_rig_params_and_errors():
    p = kajzer.rig_params("bending", 20.0)
    assert float(p.plate_free) == 1.0 and float(p.speed) == pytest.approx(20 / 3.6)
    assert float(p.vehicle_mass) == pytest.approx(6.25)
    assert float(kajzer.rig_params("shearing", 40.0).plate_free) == 0.0
    with pytest.raises(ParamError, match="rig must be one of"):
        kajzer.rig_params("twisting", 40.0)
    with pytest.raises(ParamError, match=r"speed_kmh must be in \[1, 100\] km/h"):
        kajzer.rig_params("shearing", 400.0)
    with pytest.raises(ParamError, match="impact_side"):
        kajzer.scenario("front")
    from mjxleg.model.scenario import Scenario
    with pytest.raises(ParamError, match="only for setup 'kajzer'"):
        Scenario(record=("rig_shear",))


def test_first_rupture_and_window():
    row = {"acl_rupture_ms": 5.2, "pcl_rupture_ms": float("nan"), "lcl_rupture_ms": 9.0, "mcl_rupture_ms": 4.9,
           "pmcl_rupture_ms": float("nan")}
    assert kajzer.first_rupture(row) == ("AMCL", 4.9)
    assert kajzer.first_rupture({k: float("nan") for k in row})[0] == "none"
    t2 = published.seed002_table2()
    assert study._in_window("shearing", 40.0, "ACL", 5.0, t2)
    assert not study._in_window("shearing", 40.0, "ACL", 7.5, t2)
    assert study._in_window("bending", 40.0, "PMCL", 15.0, t2)
    assert not study._in_window("bending", 40.0, "LCL", 15.0, t2)   # seed 002 Table 2: the MCL


def test_smooth_rupture_time_equals_hard_for_a_sharp_mask():
    dt, n, k = 1e-4, 300, 120
    acc = jnp.zeros(())
    for i in range(n):
        acc = M.update_soft_rupture_time(acc, jnp.asarray(1.0 if i >= k else 0.0), dt)
    assert float(acc) == pytest.approx(k * dt, abs=1e-6)  # float32 sum of 300 steps; a step is 1e-4 s


def test_table2_asset():
    t2 = published.seed002_table2()
    row = t2[(t2["rig"] == "bending") & (t2["speed_kmh"] == 40)].iloc[0]
    assert (row["injury_min_ms"], row["injury_max_ms"], row["t_a_ms"]) == (9, 22, 15)
    assert t2[(t2["rig"] == "shearing") & (t2["speed_kmh"] == 40)].iloc[0]["seed_model_first_rupture"] == "ACL"


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("kajzer")
    return out, study.run(out, quick=True)


@pytest.mark.slow
def test_quick_study_writes_table_and_plots(quick_study):
    out, df = quick_study
    s = pd.read_csv(out / "summary.csv")
    for col in ("setup", "speed_kmh", "friction", "lig_stiffness_scale", "peak_force_N", "peak_force_norm_N",
                "shear_at_10ms_mm", "peak_shear_mm", "peak_bending_deg", "first_rupture", "first_rupture_ms"):
        assert col in s.columns
    assert set(s["setup"]) == {"shearing", "bending"} and set(s["speed_kmh"]) == {20.0, 40.0}
    assert (s["status"] == "ok").all()
    assert (s["peak_force_N"] > 500).all()
    assert len(list(out.glob("histories_*.png"))) == 4


@pytest.mark.slow
def test_bending_plate_slides_and_shearing_ground_does_not(quick_study):
    """Boundary conditions in the rollout: the plate under the foot moves only in the bending rig."""
    from mjxleg.sweeps import results

    out, df = quick_study
    h = results.load_histories(out / "sweep_lateral_seed002", channels="plate_x")
    s = pd.read_csv(out / "summary.csv")
    for i, rig in enumerate(s["setup"]):
        x = h[h["variant"] == i]["value"].to_numpy()
        if rig == "bending":
            assert x.max() > 5e-4
        else:
            assert np.max(np.abs(x)) == 0.0
    # the shearing rig hits below the knee: shear, not bending, dominates its first 15 ms
    sh = s[(s["setup"] == "shearing") & (s["speed_kmh"] == 40.0)].iloc[0]
    be = s[(s["setup"] == "bending") & (s["speed_kmh"] == 40.0)].iloc[0]
    assert sh["peak_shear_mm"] > be["peak_shear_mm"]
    assert be["peak_bending_deg"] > sh["peak_bending_deg"]


def test_prediction_takes_each_rig_on_its_stated_side():
    """studies.kajzer.prediction: seed 002's 25 % rows only, shearing on the lateral side and bending on the
    medial side (valgus), both speeds; a hand-made timing table (exact)."""
    from mjxleg.studies import kajzer as study

    rows = [dict(impact_side=side, rupture_strain_source=src, setup=rig, speed_kmh=v, in_table2_window=ok)
            for side in ("lateral", "medial") for src in ("seed002", "fitted") for rig in ("shearing", "bending")
            for v, ok in ((20.0, False), (40.0, side == "lateral"))]
    pred = study.prediction(pd.DataFrame(rows))
    assert len(pred) == 4 and set(pred["rupture_strain_source"]) == {"seed002"}
    assert set(zip(pred["setup"], pred["impact_side"])) == {("shearing", "lateral"), ("bending", "medial")}
    assert int(pred["in_table2_window"].sum()) == 1
