"""Both set-ups run: the isolated limb (seed 004) and the standing limb struck by a moving vehicle."""

import numpy as np
import pytest

import mjxleg
from mjxleg.physics import knee

STANDING = mjxleg.Scenario(setup="standing", duration=0.020, record=("xpos", "vehicle_x", "qpos"), record_every=10)


@pytest.mark.slow
def test_standing_limb_is_struck_and_stays_on_the_ground():
    sc = STANDING
    r = mjxleg.simulate(sc, butt_mass=0.0)          # 0 kg buttock works at run time
    assert r.status == "ok", r.status
    lm = sc.model()
    foot_z = r.records["xpos"][:, lm.foot_body, 2]
    # standing: the ankle starts at its standing height and the foot never sinks into the ground
    # (it may lift later, as the valgus-bent shank tilts)
    assert abs(foot_z[0] - lm.anthro.ankle_height) < 1e-3, foot_z
    assert np.all(foot_z > lm.anthro.ankle_height - 0.005), foot_z
    assert r.row["bumper_force_kN"] > 1.0
    # the vehicle moves at about 40 km/h and is barely slowed by a 15 kg leg (1400 kg)
    vx = np.diff(r.records["vehicle_x"]) / (sc.record_every * sc.timestep)
    assert np.all(np.abs(vx - 40 / 3.6) < 0.2), vx
    # the struck knee is pushed in +x, the vehicle's direction (the free hip end first swings back, as the
    # far end of a rod struck at one end does)
    knee_x = r.records["xpos"][:, lm.lig_tibia_body, 0]
    assert knee_x[-1] > knee_x[0] + 0.02, knee_x


def test_settled_knee_is_at_equilibrium():
    """The initial knee pose is the static equilibrium of ligament pre-tension and condyle contact."""
    lm = STANDING.model()
    p = mjxleg.default_params()
    q = knee.settle_knee(lm, p)
    g = -knee.knee_force(lm, p, q)
    # residual force on the solved DOFs below 1 N (translations) / 0.1 N m (rotations);
    # pre-tension alone is ~100-200 N per ligament
    assert np.all(np.abs(np.asarray(g)[:3]) < 1.0), g
    assert abs(float(g[3])) < 0.1 and abs(float(g[5])) < 0.1, g
    # the condyles carry the pre-tension: the tibia is pressed up into them (tz > 0)
    assert float(q[2]) > 0
