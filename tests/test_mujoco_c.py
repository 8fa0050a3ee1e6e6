"""Our rollout (the default engine, ``mjxleg.physics.dynamics``) against MuJoCo C (mj_step1 / custom forces /
mj_step2) on the same model.

Reference: ``mjxleg.rollout.reference.simulate_c``, the same MJCF compiled by MuJoCo C, fed the same
custom forces (the very ``loads.custom_forces`` function) at every step.
"""

import numpy as np

import mjxleg
from mjxleg.physics import knee
from mjxleg.rollout import reference

QPOS_ATOL = 1e-4        # m or rad, over the first 20 ms (float32; measured 9.3e-7)
FORCE_RTOL = 1e-3       # of the peak bumper force
TENDON_ATOL = 1e-6      # m: our ligament length against MuJoCo's own spatial-tendon length
IMPACT_MIN_FORCE = 1000.0   # N: the bumper force that shows the impact happened (measured 2.8 kN on the default
                            # set: its bumper x0.108; 3000 N was the guard on the stiffer earlier bumpers)


def test_rollout_matches_mujoco_c_first_20ms(short_scenario):
    sc = short_scenario
    p = mjxleg.make_params({"butt_mass": 3.0}, hip_height=sc.hip_height)
    r = mjxleg.simulate(sc, p)
    c = reference.simulate_c(sc, p)
    q_ours, q_c = r.records["qpos"], c["qpos"]
    assert q_ours.shape == q_c.shape == (sc.nstep, sc.model().mj.nq)
    err = np.abs(q_ours - q_c).max()
    assert err < QPOS_ATOL, f"max |qpos ours - C| = {err:.3g} over {sc.duration * 1e3:.0f} ms"
    # the impact really happened in the compared window
    f_ours, f_c = r.records["part_force"][:, 0], c["part_force"][:, 0]
    assert f_c.max() > IMPACT_MIN_FORCE
    assert np.abs(f_ours - f_c).max() < FORCE_RTOL * f_c.max()
    # the knee moved (the comparison is not of a resting leg)
    kq = knee._knee_qadr(sc.model())
    assert np.abs(q_c[:, kq[0]] - q_c[0, kq[0]]).max() > 1e-3


def test_ligament_length_equals_mujoco_tendon(short_scenario):
    sc = short_scenario
    p = mjxleg.default_params()
    c = reference.simulate_c(sc, p, nstep=50)
    assert np.abs(c["ten_length"] - c["lig_length"]).max() < TENDON_ATOL
