"""The full-body pedestrian: its anthropometry, its mirrored second leg, our rollout against
MuJoCo C, and a sane impact.

References: de Leva 1996 Table 4 (masses), MuJoCo C (``reference.simulate_c``) on the same MJCF
with the same custom forces, and the mirror symmetry of the two legs.
"""

import mujoco
import numpy as np
import pytest

import mjxleg
from mjxleg import constants as C
from mjxleg import rollout
from mjxleg.model import build as model
from mjxleg.rollout import reference

MASS_RTOL = 1e-6        # total mass against the anthropometry's body mass (MJCF written to 6 digits)
MIRROR_ATOL = 1e-6      # m: right-leg ligament lengths against the left leg's at t = 0
QPOS_ATOL = 1e-4        # m or rad: our rollout (float32) against MuJoCo C over 10 ms
# One scenario for the comparison with MuJoCo C and the 50 ms impact: one program to compile (minutes)
FULL = mjxleg.Scenario(anthropometry="cn50m", setup="full_body", frontend="shape1", duration=0.05,
                       record=("qpos", "part_force", "xpos", "vehicle_x"), record_every=1)
C_STEPS = round(0.010 / FULL.timestep)   # MuJoCo C is compared over the first 10 ms


@pytest.fixture(scope="module")
def full_run():
    """(params, the 50 ms ``simulate`` of ``FULL``) with the default parameters."""
    p = mjxleg.make_params({}, hip_height=FULL.hip_height)
    return p, mjxleg.simulate(FULL, p)


def _bid(m, n):
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)


@pytest.mark.parametrize("anthro", ["us50m", "cn50m"])
def test_full_body_mass_and_geometry(anthro):
    lm = model.build(anthro, setup="full_body")
    an = C.ANTHROPOMETRIES[anthro]
    m = lm.mj
    total = m.body_mass.sum() - m.body_mass[_bid(m, "vehicle")]
    assert total == pytest.approx(an.body_mass, rel=MASS_RTOL)   # de Leva fractions sum to 1
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    head = _bid(m, "head")
    # the head CoM sits 59.76 % of the (scaled) head length below the vertex at the stature
    s = (an.stature - an.hip_height) / (C.US50M.stature - C.US50M.hip_height)
    assert d.xipos[head, 2] == pytest.approx(an.stature - float(C.HEAD_COM_FROM_VERTEX) * float(C.HEAD_LENGTH) * s,
                                             abs=1e-5)
    # struck leg straight and standing; the right leg forward (+y, anterior) in walking stance
    assert d.xpos[lm.foot_body, 2] == pytest.approx(an.ankle_height, abs=1e-5)
    r_foot = lm.limbs[1].foot_body
    assert d.xpos[r_foot, 1] > 0.2
    assert 0.0 < d.xpos[r_foot, 2] - an.ankle_height < 0.06   # swing foot clear of the ground
    assert len(lm.limbs) == 2 and len(lm.contact_body) == 20 and len(lm.passive_dof) == 12


@pytest.mark.slow
def test_right_leg_is_the_mirror_of_the_left():
    """Same knee equilibrium and ligament lengths on both legs (mirrored joint axes and sites)."""
    import jax
    from mujoco import mjx
    lm = FULL.model()
    p = mjxleg.default_params(FULL.frontend)
    m0 = mjx.put_model(lm.mj, impl="jax")
    c0 = jax.jit(lambda pp: rollout.initial_carry(lm, FULL, rollout.variant_model(lm, m0, pp), pp))(p)
    strain = np.asarray(c0.fs.lig_peak_strain)
    assert strain.shape == (2, lm.nlig)
    rest = lm.ligaments.rest_length
    assert np.abs((strain[0] - strain[1]) * rest).max() < MIRROR_ATOL
    # MuJoCo's own tendon lengths agree (the right leg is rotated at the hip, not deformed)
    d = mujoco.MjData(lm.mj)
    d.qpos[:] = np.asarray(c0.d.qpos)
    mujoco.mj_forward(lm.mj, d)
    assert np.abs(d.ten_length[lm.limbs[0].lig_tendon] - d.ten_length[lm.limbs[1].lig_tendon]).max() < MIRROR_ATOL
    # the medial condyle of the right leg lies on its medial side (-x), the left's on +x
    assert lm.limbs[0].condyle_local[0, 0] > 0 > lm.limbs[1].condyle_local[0, 0]


@pytest.mark.slow
def test_full_body_mjx_matches_mujoco_c(full_run):
    p, r = full_run
    c = reference.simulate_c(FULL, p, nstep=C_STEPS)
    err = np.abs(r.records["qpos"][:C_STEPS] - c["qpos"]).max()
    assert err < QPOS_ATOL, f"max |qpos ours - C| = {err:.3g} over 10 ms"
    # the bumper struck within the window (a guard that the comparison covers the impact, not a tolerance): its
    # force reaches 1.59 kN in C's 10 ms at 2743cb2; above 2 kN before the front-end damper's first-touch kN was
    # ramped in (ae9b3a0), so the guard was 2 kN until then
    assert c["part_force"][:, 0].max() > 1000.0


@pytest.mark.slow
def test_full_body_impact_is_sane(full_run):
    """40 km/h, Shape 1: the leg is struck and carried, the pedestrian is pushed and the vehicle barely slows."""
    sc = FULL
    _, r = full_run
    assert r.status == "ok", r.status
    lm = sc.model()
    xp = r.records["xpos"]
    pelvis, head = _bid(lm.mj, "pelvis"), _bid(lm.mj, "head")
    # the struck knee is carried in +x well ahead of the head: the body starts to rotate towards the car
    knee_dx = xp[-1, lm.lig_tibia_body, 0] - xp[0, lm.lig_tibia_body, 0]
    head_dx = xp[-1, head, 0] - xp[0, head, 0]
    assert knee_dx > 0.3 and abs(head_dx) < 0.1, (knee_dx, head_dx)
    assert xp[-1, pelvis, 0] > xp[0, pelvis, 0] + 0.05
    # 1400 kg against a 70 kg pedestrian: the vehicle keeps > 97 % of its speed over 50 ms
    vx = np.diff(r.records["vehicle_x"]) / (sc.record_every * sc.timestep)
    assert vx[-1] > 0.97 * 40 / 3.6
    # the struck leg's metrics are finite and of an impact's magnitude (seed 004 Table A1: 100-300 N m)
    assert 50.0 < r.row["femur_mid_moment_Nm"] < 2000.0
    assert 50.0 < r.row["tibia_up_moment_Nm"] < 2000.0
