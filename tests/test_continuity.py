"""The peaks are continuous in the parameters: no jump where a contact or a damper switches on.

Reference: the peaks' own change between neighbouring values of a fine scan of the buttock mass (401 values,
0.5-1.5 kg, steps of 2.5 g; isolated CN 50th male limb, Shape 1, 20 ms, the default sets, float32).  A
continuous peak changes by about the same amount at every step; a jump shows as one change many times the
median.  Tolerance: no change above ``JUMP_FACTOR`` times its metric's median change.

Measured (issue 35, third pass), the largest change over the median change of each of the 10 seed-004 metrics:
- before: up to 56 x (tibia-midup), 50 x (tibia-up), 32 x (femur-low, PCL), 22 x (ACL); 9 of the 400 steps held
  a jump.  Three causes, found by switching each off: the front-end damper's full ``c pen_rate`` at first
  touch (the tibia rows), the slab behind a front-end part's axis pushing in +x at once, a 90-degree turn
  of the push (the femur-low moment and the PCL), and the ligament damper's full ``c v`` the step a ligament
  tightens (the ACL);
- now (``forces.frontend_normal_force``, ``forces.part_penetration``'s mirrored normal, ``forces.ligament_force``'s
  recruited damper): at most 2.5 x (the PCL), no step above 2 x in the moments.
float64 gives the same ratios to two digits, so the check runs in float32.  The scan holds the car at the set fitted
at 6baec66 (``CAR``), where these were the only jumps.  **Still open:** on the car refitted since (2743cb2, the shipped
``seed004_fullbody``) the same scan shows jumps of up to 145 x (tibia-up moment, MCL elongation) at 9 steps, from a
fourth source: the medial condyle lifts off its plateau (at 11.4 ms near 1.06 kg its force is 405 N in one variant
and 0 in its neighbour), a stiff contact resolved by few steps.  A ramp of 0.1 mm on the condyle damper did not
remove them, nor did the rupture mask's calibration width (0.02).

The simulated window does not depend on what is recorded (reference: the same variant without records; exact in
the step count, 1e-5 relative in the peaks): until issue 35's third pass ``Scenario.nstep`` was rounded up to a
whole number of record intervals, so at 150 us the default study ran 51.0 ms instead of 50 ms and its femur-up
peak, still rising at the end, read 3.4 % high (the bench took that for a timestep error).
"""

import dataclasses

import numpy as np
import pytest

import mjxleg
from mjxleg.model.published import SEED004_METRICS

SCENARIO = mjxleg.Scenario(anthropometry="cn50m", setup="isolated", frontend="shape1", duration=0.02)
MASSES = np.linspace(0.5, 1.5, 401)   # kg
JUMP_FACTOR = 6.0
# The car of the set fitted at 6baec66, on which the three causes were found and removed (the shipped set, refitted
# since, is in the module's docstring: a fourth source of jumps appears with it, still open).
CAR = {"bumper_stiffness_scale": 0.100905, "ble_stiffness_scale": 0.10003, "lbs_stiffness_scale": 1.809746,
       "frontend_damping": 95.921816}


@pytest.mark.slow
def test_peaks_have_no_jump_in_the_buttock_mass():
    n = len(MASSES)
    df = mjxleg.sweep(SCENARIO, {"butt_mass": MASSES, **{k: np.full(n, v) for k, v in CAR.items()}}, chunk_size=n,
                      progress=False)
    assert (df["status"] == "ok").all(), df["status"].value_counts()
    change = df[list(SEED004_METRICS)].diff().abs().iloc[1:]
    median = change.median()
    assert (median > 0).all(), median      # every peak moves with the mass, so a ratio means something
    ratio = change.max() / median
    print("\nlargest change / median change per metric:\n" + ratio.round(2).to_string())
    worst = {c: float(MASSES[1 + int(np.argmax(change[c].to_numpy()))]) for c in SEED004_METRICS}
    assert (ratio <= JUMP_FACTOR).all(), {c: (round(float(ratio[c]), 1), worst[c]) for c in SEED004_METRICS
                                          if ratio[c] > JUMP_FACTOR}


def test_step_count_covers_the_duration_whatever_is_recorded():
    """``Scenario.nstep`` by hand: 50 ms at 150 us is 334 steps (333.3 rounded up), recorded or not."""
    sc = mjxleg.Scenario(setup="isolated", timestep=1.5e-4, duration=0.05)
    assert (sc.nstep, sc.record_interval, sc.nrec, sc.tail_steps) == (334, 2, 167, 0)   # gcd(334, 10) = 2
    rec = dataclasses.replace(sc, record=("section_moment",))
    assert (rec.nstep, rec.record_interval, rec.nrec, rec.tail_steps) == (334, 10, 33, 4)
    even = mjxleg.Scenario(setup="isolated", timestep=1e-4, duration=0.05)
    assert (even.nstep, even.record_interval, even.nrec, even.tail_steps) == (500, 10, 50, 0)


@pytest.mark.slow
def test_the_window_does_not_depend_on_the_records():
    sc = mjxleg.Scenario(anthropometry="cn50m", setup="isolated", frontend="shape1", timestep=1.5e-4, duration=0.01)
    plain = mjxleg.simulate(dataclasses.replace(sc, record_every=1), butt_mass=5.0)   # 67 steps, nothing recorded
    rec = mjxleg.simulate(dataclasses.replace(sc, record=("section_moment",), record_every=10), butt_mass=5.0)
    t = np.asarray(rec.records["time"])
    assert len(t) == 6 and t[-1] == pytest.approx(50 * 1.5e-4)   # 67 steps: 6 records, 7 steps unrecorded
    for k in ("femur_up_moment", "tibia_up_moment", "amcl_elongation"):
        assert rec.metrics[k] == pytest.approx(plain.metrics[k], rel=1e-5), k
