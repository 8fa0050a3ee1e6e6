"""The fast engine (``mjxleg.physics.dynamics``, ``Scenario(engine="tree")``) against MJX on the same model.

Reference: MJX's ``fwd_position`` + ``fwd_velocity`` + ``fwd_acceleration`` + ``euler`` (the
``engine="mjx"`` path of ``rollout.physics_step``), at a perturbed state with non-zero velocities
and applied forces, for the isolated limb (free, slide and hinge joints) and the Kajzer rig (a ball joint; joint
springs and dampers).  MuJoCo C is the reference of the engine, stage by
stage for every set-up and path (tests/test_engine_stages.py), and of the whole rollout
(tests/test_mujoco_c.py); the batched fenced rollout is checked against the unbatched one in
tests/test_sweep.py.
Tolerances (float32): positions 1e-5 m, orientations 1e-5, velocities 1e-4 of their scale,
accelerations 1e-3 of their scale (measured: ~1e-7, ~1e-7, ~1e-6, ~1e-5).
"""


import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from conftest import random_state
from mujoco import mjx

from mjxleg.errors import ParamError
from mjxleg.model.scenario import Scenario
from mjxleg.physics import dynamics

POS_ATOL = 1e-5
REL_VEL = 1e-4
REL_ACC = 1e-3


def _state(lm, seed):
    """A perturbed state: every joint moved and moving, quaternions off identity."""
    return random_state(lm.mj, np.random.default_rng(seed), joint_sd=0.02)


def _both(sc, seed=0, butt_mass=2.5):
    lm = sc.model()
    m0 = mjx.put_model(lm.mj, impl="jax")
    if lm.buttock_body >= 0:
        m0 = m0.replace(body_mass=m0.body_mass.at[lm.buttock_body].set(butt_mass))
    qpos, qvel, qfrc, xfrc = (jnp.asarray(x, jnp.float32) for x in _state(lm, seed))
    tree = dynamics.tree_of(lm.mj)

    @jax.jit
    def fast(qpos, qvel, qfrc, xfrc):
        out, s1 = dynamics.forward(tree, qpos, qvel, m0.body_mass, m0.body_inertia)
        new = dynamics.step(tree, dynamics.State.of(qpos, qvel, jnp.zeros(())), s1, qfrc, xfrc)
        return out, new.qpos, new.qvel

    @jax.jit
    def ref(qpos, qvel, qfrc, xfrc):
        d = mjx.make_data(m0).replace(qpos=qpos, qvel=qvel)
        d = mjx.fwd_position(m0, d)
        d = mjx.fwd_velocity(m0, d)
        out = dict(qpos=d.qpos, xpos=d.xpos, xmat=d.xmat, xipos=d.xipos, subtree_com=d.subtree_com, cvel=d.cvel)
        d = d.replace(qfrc_applied=qfrc, xfrc_applied=xfrc)
        d = mjx.fwd_actuation(m0, d)
        d = mjx.fwd_acceleration(m0, d)
        d = mjx.euler(m0, d.replace(qacc=d.qacc_smooth))
        return out, d.qpos, d.qvel

    return lm, fast(qpos, qvel, qfrc, xfrc), ref(qpos, qvel, qfrc, xfrc), qvel


@pytest.mark.parametrize("setup", ["isolated", "kajzer"])
@pytest.mark.slow
def test_step_matches_mjx(setup):
    sc = Scenario(setup=setup) if setup != "kajzer" else Scenario(setup="kajzer", ankle_locked=True)
    lm, (out, qpos1, qvel1), (ref, qpos1_r, qvel1_r), qvel0 = _both(sc)
    for key in ("xpos", "xipos", "subtree_com"):
        err = float(jnp.max(jnp.abs(out[key] - ref[key])))
        assert err < POS_ATOL, f"{setup}: {key} differs by {err:.3g} m"
    err = float(jnp.max(jnp.abs(out["xmat"] - ref["xmat"])))
    assert err < POS_ATOL, f"{setup}: xmat differs by {err:.3g}"
    vscale = float(jnp.max(jnp.abs(ref["cvel"])))
    err = float(jnp.max(jnp.abs(out["cvel"] - ref["cvel"])))
    assert err < REL_VEL * vscale, f"{setup}: cvel differs by {err:.3g} (scale {vscale:.3g})"
    # one Euler step: the velocity change is h * qacc, compared relative to its own scale
    h = lm.mj.opt.timestep
    acc, acc_r = (qvel1 - qvel0) / h, (qvel1_r - qvel0) / h
    ascale = float(jnp.max(jnp.abs(acc_r)))
    err = float(jnp.max(jnp.abs(acc - acc_r)))
    assert ascale > 1.0  # the forces really accelerate the model
    assert err < REL_ACC * ascale, f"{setup}: qacc differs by {err:.3g} (scale {ascale:.3g})"
    err = float(jnp.max(jnp.abs(qpos1 - qpos1_r)))
    assert err < POS_ATOL, f"{setup}: integrated qpos differs by {err:.3g}"


def test_unsupported_features_are_named():
    lm = Scenario().model()
    m = mujoco.MjModel.from_xml_string(lm.xml)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.tendon_stiffness[0] = 10.0
    with pytest.raises(NotImplementedError, match="integrator.*tendon springs"):
        dynamics.tree_of(m)


def test_unknown_engine_is_refused():
    with pytest.raises(ParamError, match="engine must be one of"):
        Scenario(engine="warp")


def test_model_arrays_are_the_mjx_model_fields():
    """The default engine carries ``dynamics.ModelArrays`` instead of an ``mjx.Model``.  Reference:
    ``mjx.put_model`` of the same model; exact (the same conversion of the same float64 arrays)."""
    from mjxleg import rollout

    sc = Scenario(setup="isolated")
    lm = sc.model()
    ours, theirs = rollout.base_model(lm, sc), mjx.put_model(lm.mj, impl="jax")
    assert isinstance(ours, dynamics.ModelArrays)
    for name in ("body_mass", "body_inertia"):
        a, b = getattr(ours, name), getattr(theirs, name)
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert type(rollout.base_model(lm, Scenario(setup="isolated", engine="mjx"))) is type(theirs)
    moved = ours.replace(body_mass=ours.body_mass * 2.0)
    np.testing.assert_array_equal(np.asarray(moved.body_inertia), np.asarray(ours.body_inertia))
