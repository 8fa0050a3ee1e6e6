"""The MJCF leg against its sources, and the JAX knee kinematics against MuJoCo's."""

import re

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import mjxleg
from mjxleg import constants as C
from mjxleg.model import build as model
from mjxleg.model.vocabulary import Flesh, Setup, Side
from mjxleg.physics import knee, loads

POSE_ATOL = 1e-6   # m / - : knee_pose against mj_kinematics (float64 MuJoCo, float32 JAX)


@pytest.mark.parametrize("anthro", ["us50m", "cn50m"])
def test_segment_masses_match_de_leva(anthro):
    lm = model.build(anthro, flesh=Flesh.RIGID)   # the wobbling flesh keeps these totals (test below)
    an = C.ANTHROPOMETRIES[anthro]
    m = lm.mj.body_mass
    thigh = sum(m[mujoco.mj_name2id(lm.mj, mujoco.mjtObj.mjOBJ_BODY, b)] for b in model.FEMUR_BODIES)
    shank = sum(m[mujoco.mj_name2id(lm.mj, mujoco.mjtObj.mjOBJ_BODY, b)] for b in model.TIBIA_BODIES)
    assert thigh == pytest.approx(0.1416 * an.body_mass, rel=1e-6)   # de Leva 1996 Table 4
    assert shank == pytest.approx(0.0433 * an.body_mass, rel=1e-6)
    assert m[lm.foot_body] == pytest.approx(0.0137 * an.body_mass, rel=1e-6)
    # the leg stands with the knee at the seed-004 knee height
    d = mujoco.MjData(lm.mj)
    mujoco.mj_kinematics(lm.mj, d)
    assert d.xpos[lm.lig_tibia_body, 2] == pytest.approx(an.knee_height, abs=1e-5)  # MJCF written to 6 digits
    assert d.xpos[lm.foot_body, 2] == pytest.approx(an.ankle_height, abs=1e-5)


def test_thigh_com_and_inertia_match_de_leva():
    """The straight assembled thigh has de Leva's CoM (40.95 %) and transverse radius of gyration."""
    lm = model.build("us50m", flesh=Flesh.RIGID)
    an = C.US50M
    mj = lm.mj
    d = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d)
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in model.FEMUR_BODIES]
    ms = mj.body_mass[ids]
    z = d.xipos[ids, 2]
    com = np.sum(ms * z) / ms.sum()
    assert (an.hip_height - com) / an.thigh_length == pytest.approx(an.thigh_com, abs=1e-5)
    iyy = np.sum(mj.body_inertia[ids, 1] + ms * (z - com) ** 2)
    assert np.sqrt(iyy / ms.sum()) / an.thigh_length == pytest.approx(an.thigh_rg[1], rel=1e-5)


def _piece_inertia(mj, d, ids):
    """Mass, centre of mass and inertia about it (world frame) of the bodies ``ids`` together (kg, m, kg m^2)."""
    m = mj.body_mass[ids]
    com = (m[:, None] * d.xipos[ids]).sum(0) / m.sum()
    inertia = np.zeros((3, 3))
    for b, mb in zip(ids, m):
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - com
        inertia += R @ np.diag(mj.body_inertia[b]) @ R.T + mb * (r @ r * np.eye(3) - np.outer(r, r))
    return m.sum(), com, inertia


@pytest.mark.parametrize("setup", [Setup.ISOLATED, Setup.FULL_BODY], ids=str)
def test_wobbling_flesh_keeps_each_piece_mass_com_and_inertia(setup):
    """At rest each bone piece with its wobbling mass (``{piece}_flesh``, WOBBLING_MASS_FRACTION of it on a slide of
    WOBBLING_FREQUENCY) has the rigid piece's mass, centre of mass and inertia (1e-5 relative, 1e-6 m: the MJCF
    writes 6 digits); the flesh adds one slide per piece (9 per leg) and nothing else."""
    rigid, wob = (model.build(setup=setup, flesh=f) for f in (Flesh.RIGID, Flesh.WOBBLING))
    dr, dw = mujoco.MjData(rigid.mj), mujoco.MjData(wob.mj)
    mujoco.mj_kinematics(rigid.mj, dr)
    mujoco.mj_kinematics(wob.mj, dw)
    legs = len(rigid.limbs)
    assert wob.mj.nv == rigid.mj.nv + 9 * legs and wob.mj.nbody == rigid.mj.nbody + 9 * legs
    names = [rigid.mj.body(b).name for b in range(rigid.mj.nbody)]
    pieces = [n for n in names if re.fullmatch(r"(r_)?(femur|tibia)_\d", n)]
    assert len(pieces) == 9 * legs
    fraction = float(C.WOBBLING_MASS_FRACTION)
    for n in pieces:
        mr, cr, ir = _piece_inertia(rigid.mj, dr, [rigid.mj.body(n).id])
        piece, flesh = wob.mj.body(n).id, wob.mj.body(n + "_flesh").id
        mw, cw, iw = _piece_inertia(wob.mj, dw, [piece, flesh])
        assert wob.mj.body_mass[flesh] == pytest.approx(fraction * mr, rel=1e-5)
        assert mw == pytest.approx(mr, rel=1e-5)
        np.testing.assert_allclose(cw, cr, rtol=0, atol=1e-6)
        np.testing.assert_allclose(iw, ir, rtol=0, atol=1e-5 * np.abs(ir).max())
        j = wob.mj.body_jntadr[flesh]
        k, c = wob.mj.jnt_stiffness[j], wob.mj.dof_damping[wob.mj.jnt_dofadr[j]]
        mf = wob.mj.body_mass[flesh]
        assert np.sqrt(k / mf) / (2 * np.pi) == pytest.approx(float(C.WOBBLING_FREQUENCY), rel=1e-5)
        assert c / (2 * np.sqrt(k * mf)) == pytest.approx(float(C.WOBBLING_DAMPING_RATIO), rel=1e-5)


def test_bending_hinge_stiffness_is_ei_over_length():
    lm = model.build("us50m")
    # femur pieces are 25 % of 0.4222 m: EI / (0.25 * 0.4222) = 600 / 0.10555 = 5684.5 N m/rad
    assert lm.bend_stiffness[0] == pytest.approx(600.0 / (0.25 * 0.4222), rel=1e-9)
    # tibia pieces are 20 % of 0.434 m: 270 / 0.0868 = 3110.6 N m/rad
    assert lm.bend_stiffness[3] == pytest.approx(270.0 / (0.2 * 0.434), rel=1e-9)
    assert len(lm.bend_dof) == 7 and lm.mj.ntendon == len(lm.ligaments.names)


def test_knee_pose_matches_mujoco_kinematics():
    lm = model.build("us50m")
    mj = lm.mj
    d = mujoco.MjData(mj)
    kq = knee._knee_qadr(lm)
    q = np.array([0.004, -0.002, 0.001, 0.3, -0.2, 0.15])
    d.qpos[kq] = q
    mujoco.mj_kinematics(mj, d)
    f, t = lm.lig_femur_body, lm.lig_tibia_body
    Rf = d.xmat[f].reshape(3, 3)
    rel_pos = Rf.T @ (d.xpos[t] - d.xpos[f])
    rel_rot = Rf.T @ d.xmat[t].reshape(3, 3)
    trans, R = knee.knee_pose(jnp.asarray(q))
    np.testing.assert_allclose(lm.knee_in_femur + np.asarray(trans), rel_pos, atol=POSE_ATOL)
    np.testing.assert_allclose(np.asarray(R), rel_rot, atol=POSE_ATOL)


def test_knee_force_is_the_custom_force():
    """``knee.knee_force`` (the laws mapped by virtual work) equals the knee generalised force of ligaments +
    condyles + soft tissue that ``custom_forces`` applies, mapped with MuJoCo C's own body Jacobians, at rest."""
    sc = mjxleg.Scenario()
    lm = sc.model()
    mj = lm.mj
    p = mjxleg.default_params().replace(lig_damping=0.0, condyle_damping=0.0)
    q = np.array([0.001, 0.0005, 0.0008, 0.02, 0.0, 0.01])
    d = mujoco.MjData(mj)
    kq = knee._knee_qadr(lm)
    d.qpos[kq] = q
    mujoco.mj_forward(mj, d)
    k = loads.kin_from_mujoco(d)
    fs = loads.ForceState(jnp.asarray(-10.0), jnp.asarray(0.0), jnp.zeros((3, 9)), jnp.zeros(lm.nlig))
    qfrc, xfrc, _ = loads.custom_forces(lm, sc, p, k, fs)
    # map the Cartesian forces to generalised forces with MuJoCo's own Jacobians
    gen = np.array(qfrc, dtype=float)
    for b in range(mj.nbody):
        jacp = np.zeros((3, mj.nv))
        jacr = np.zeros((3, mj.nv))
        mujoco.mj_jacBodyCom(mj, d, jacp, jacr, b)  # xfrc_applied acts at the CoM
        gen += jacp.T @ np.asarray(xfrc[b, :3]) + jacr.T @ np.asarray(xfrc[b, 3:])
    force = knee.knee_force(lm, p, jnp.asarray(q))
    # bending hinges, gravity etc. are not knee forces; compare the knee DOFs only (N or N m)
    np.testing.assert_allclose(gen[lm.knee_dof], np.asarray(force), rtol=1e-3, atol=0.05)


@pytest.mark.parametrize("setup", list(Setup), ids=str)
def test_each_setup_has_its_builder(setup):
    """``build`` dispatches each setup to its own builder; the LegModel carries the setup's plain string, and a
    member or its string is one cached model."""
    assert set(model.BUILDERS) == set(Setup)
    lm = model.build(setup=setup)
    assert lm.setup == setup.value and type(lm.setup) is str
    assert model.build(setup=setup.value) is lm
    assert lm.xml == mjxleg.Scenario(setup=setup).model().xml
    name = {Setup.ISOLATED: "limb", Setup.FULL_BODY: "full"}.get(setup, setup.value)
    assert f'<mujoco model="mjxleg_us50m_{name}">' in lm.xml     # the MJCF model names are unchanged
    assert len(lm.limbs) == (2 if setup == Setup.FULL_BODY else 1)
    assert (lm.plate_body >= 0) == (setup == Setup.KAJZER) and (lm.buttock_body >= 0) == (setup in (
        Setup.ISOLATED, Setup.STANDING))


def test_build_rejects_unknown_names_and_sides():
    with pytest.raises(mjxleg.ParamError, match=r"setup must be one of \('isolated', 'standing', 'full_body'"):
        model.build(setup="limb")
    with pytest.raises(mjxleg.ParamError, match="ligament_set must be one of"):
        model.build(ligament_set="nope")
    with pytest.raises(mjxleg.ParamError, match="impact_side.*only for setup 'kajzer'"):
        model.build(setup=Setup.STANDING, impact_side=Side.MEDIAL)
    assert model.build(setup=Setup.KAJZER, impact_side=Side.MEDIAL).limbs[0].mirrored
