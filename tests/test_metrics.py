"""``mjxleg.injury.metrics`` against hand-computed cases, and ``results.status_of``.

The streaming ``update_*`` functions are fed step by step from a Python loop with jax.numpy
arrays (no jit, no rollout), and checked against the expected numbers written out below and
against the ``*_of_history`` forms of the same definitions.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest

from mjxleg.errors import ParamError
from mjxleg.injury import metrics as M
from mjxleg.sweeps import results

# JAX runs in float32 by default: ~6e-8 relative rounding per operation.
F32_RTOL = 1e-6
# absolute tolerance for values that are exactly 0 by hand
F32_ATOL = 1e-9


def _close(actual, expected):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, rtol=F32_RTOL, atol=F32_ATOL)


def _stream_peak_until_rupture(xs, damage, start=0.0):
    """Feed as the rollout does: each step is gated by the mean of the damage before and after it."""
    gated = running = jnp.asarray(start)
    for i, x in enumerate(xs):
        d_before = damage[i - 1] if i > 0 else 0.0
        gated, running = M.update_peak_until_rupture(gated, running, jnp.asarray(x), jnp.asarray(d_before),
                                                     jnp.asarray(damage[i]))
    return float(gated)


# ---------------------------------------------------------------------------
# update_peak
# ---------------------------------------------------------------------------

def test_update_peak_keeps_max_abs_including_negatives():
    xs = [1.0, -3.0, 2.0, -0.5]
    peak = jnp.asarray(0.0)
    seen = []
    for x in xs:
        peak = M.update_peak(peak, jnp.asarray(x))
        seen.append(float(peak))
    # |x| = 1, 3, 2, 0.5 -> running max 1, 3, 3, 3
    _close(seen, [1.0, 3.0, 3.0, 3.0])


def test_update_peak_is_elementwise():
    peak = jnp.zeros(2)
    for x in ([1.0, -4.0], [-2.0, 3.0]):
        peak = M.update_peak(peak, jnp.asarray(x))
    # channel 0: max(|1|, |-2|) = 2; channel 1: max(|-4|, |3|) = 4
    _close(peak, [2.0, 4.0])


# ---------------------------------------------------------------------------
# update_peak_until_rupture / peak_until_rupture_of_history
# ---------------------------------------------------------------------------

def test_peak_until_rupture_intact_tracks_max():
    xs = [0.001, 0.003, 0.002, 0.004, 0.0035]
    # damage 0 throughout: plain running max = 0.004
    _close(_stream_peak_until_rupture(xs, [0.0] * len(xs)), 0.004)
    _close(M.peak_until_rupture_of_history(np.array(xs), np.zeros(len(xs), bool)), 0.004)


def test_peak_until_rupture_ruptured_freezes():
    # start from a peak of 0.002 with damage 1: nothing larger is ever taken
    gated, running = jnp.asarray(0.002), jnp.asarray(0.002)
    for x in (0.005, 0.010, 0.001):
        gated, running = M.update_peak_until_rupture(gated, running, jnp.asarray(x), jnp.asarray(1.0),
                                                     jnp.asarray(1.0))
    # gated + (1 - 1) * (rise of the running max) = 0.002
    _close(gated, 0.002)
    _close(running, 0.010)


def test_peak_until_rupture_half_damage_takes_half_the_rise():
    gated, _ = M.update_peak_until_rupture(jnp.asarray(0.002), jnp.asarray(0.002), jnp.asarray(0.006),
                                           jnp.asarray(0.5), jnp.asarray(0.5))
    # 0.002 + (1 - 0.5) * (0.006 - 0.002) = 0.002 + 0.002 = 0.004
    _close(gated, 0.004)


def test_peak_until_rupture_measures_the_rise_of_the_running_max():
    # damage 0 before and 0.5 after the first step (keep 0.75), 0.5 since; x falls back to 0.001 and rises to
    # 0.003: the running max 0.004 is not passed, so nothing more is added (the form before issue 35 measured the
    # rise from the gated value 0.003 and kept adding)
    _close(_stream_peak_until_rupture([0.004, 0.001, 0.003], [0.5] * 3), 0.75 * 0.004)


def test_peak_until_rupture_damage_step_matches_history():
    # damage steps 0 -> 1 at step k = 3; x at k (0.0025) is not above the peak before it (0.003)
    xs = [0.001, 0.003, 0.002, 0.0025, 0.007, 0.009]
    k = 3
    damage = [0.0] * k + [1.0] * (len(xs) - k)
    # streaming: 0.001, 0.003, 0.003, 0.003 (no rise at step k), then frozen; history: max(x[:k]) = 0.003
    _close(_stream_peak_until_rupture(xs, damage), 0.003)
    _close(M.peak_until_rupture_of_history(np.array(xs), np.array(damage) >= 1.0), 0.003)


def test_peak_until_rupture_step_of_rupture_counts_half_its_rise():
    # the rupture step k = 2 carries a new maximum, as a rising elongation does when it ruptures: the rupture lies
    # within the step, and the trapezoid takes half the rise, 0.002 + 0.5 * (0.004 - 0.002) = 0.003
    xs = [0.001, 0.002, 0.004, 0.006]
    k = 2
    damage = [0.0] * k + [1.0] * (len(xs) - k)
    history = M.peak_until_rupture_of_history(np.array(xs), np.array(damage) >= 1.0)
    _close(history, 0.003)
    _close(_stream_peak_until_rupture(xs, damage), history)


@pytest.mark.parametrize("nstep", [50, 200, 800])
def test_peak_until_rupture_converges_to_the_threshold_through_a_sigmoid(nstep):
    """A linear rise x = 0 .. 2 x_s through the mask d = sigmoid((x - x_s) / w).  Reference: the exact
    integral of (1 - d) dx over it, x_s (the sigmoid is odd about x_s); tolerance: the trapezoid's error bound
    (b - a) h^2 max|d''| / 12 with max|d''| = 1 / (6 sqrt(3) w^2), plus float32 rounding of the nstep additions.
    The form before issue 35 exceeded x_s by about w log(nstep w / x_s) and grew with nstep."""
    import math

    xs_, w = 0.02, 0.0002
    x = np.linspace(0.0, 2 * xs_, nstep + 1)
    d = 1.0 / (1.0 + np.exp(-(x - xs_) / w))
    got = _stream_peak_until_rupture(x[1:], d[1:], start=0.0)   # d(0) = 4e-44: the helper's first 0 is exact
    h = x[1] - x[0]
    bound = 2 * xs_ * h * h / (12 * 6 * math.sqrt(3) * w * w) + nstep * 1e-7 * xs_
    assert abs(got - xs_) <= bound, (got, xs_, bound)


# ---------------------------------------------------------------------------
# update_rupture_time / rupture_time_of_history
# ---------------------------------------------------------------------------

def test_update_rupture_time_first_crossing_and_stays():
    dt = 0.001
    t = [dt * (i + 1) for i in range(6)]            # 0.001 ... 0.006 s
    strain = [0.10, 0.20, 0.35, 0.25, 0.40, 0.10]   # crosses 0.30 first at index 2 (t = 0.003 s)
    rupture = 0.30
    t_rup = jnp.asarray(jnp.inf)
    peak = jnp.asarray(0.0)
    seen = []
    for ti, s in zip(t, strain):
        peak = jnp.maximum(peak, s)        # the rollout passes the running peak strain
        t_rup = M.update_rupture_time(t_rup, peak, jnp.asarray(rupture), jnp.asarray(ti))
        seen.append(float(t_rup))
    # inf, inf, 0.003, then stays 0.003 although 0.40 at t = 0.005 s crosses again
    assert seen[:2] == [math.inf, math.inf]
    _close(seen[2:], [0.003] * 4)
    _close(M.rupture_time_of_history(np.array(t), np.array(strain), rupture), 0.003)


def test_update_rupture_time_never_is_inf():
    t_rup = jnp.asarray(jnp.inf)
    for i, s in enumerate([0.1, 0.2, 0.29]):
        t_rup = M.update_rupture_time(t_rup, jnp.asarray(s), jnp.asarray(0.30), jnp.asarray(0.001 * i))
    assert math.isinf(float(t_rup))
    assert math.isinf(M.rupture_time_of_history(np.array([0.0, 0.001, 0.002]), np.array([0.1, 0.2, 0.29]), 0.30))


def test_update_rupture_time_exactly_at_threshold():
    # >= : a strain equal to the rupture strain is a rupture
    t_rup = M.update_rupture_time(jnp.asarray(jnp.inf), jnp.asarray(0.5), jnp.asarray(0.5), jnp.asarray(0.002))
    _close(t_rup, 0.002)
    _close(M.rupture_time_of_history(np.array([0.001, 0.002]), np.array([0.4, 0.5]), 0.5), 0.002)


# ---------------------------------------------------------------------------
# update_soft_peak
# ---------------------------------------------------------------------------

def test_update_soft_peak_bounds_and_value():
    xs = [1.0, 3.0, 2.0]
    temp = 0.5
    acc = jnp.asarray(-jnp.inf)
    for x in xs:
        acc = M.update_soft_peak(acc, jnp.asarray(x), temp)
    soft = temp * float(acc)
    # T * log(e^(1/T) + e^(3/T) + e^(2/T)) = 0.5 * log(e^2 + e^6 + e^4)
    #   = 0.5 * (6 + log(1 + e^-2 + e^-4)) = 0.5 * (6 + log(1.1536510)) = 0.5 * 6.1429316 = 3.0714658
    _close(soft, 3.0714658)
    # max x = 3 <= soft <= 3 + T log n = 3 + 0.5 log 3 = 3.5493061
    assert max(xs) <= soft <= max(xs) + temp * math.log(len(xs))


def test_update_soft_peak_single_step_is_exact():
    # logaddexp(-inf, x / T) = x / T, so T * acc = x = 7
    _close(0.1 * M.update_soft_peak(jnp.asarray(-jnp.inf), jnp.asarray(7.0), 0.1), 7.0)


# ---------------------------------------------------------------------------
# acceleration, knee_shear_and_bending, condyle_forces, strain_at_rupture_or_max
# ---------------------------------------------------------------------------

def test_acceleration_backward_difference():
    v = jnp.asarray([0.0, 1.0, 3.0])   # m/s
    dt = 0.01
    # (1 - 0) / 0.01 = 100 m/s^2 ; (3 - 1) / 0.01 = 200 m/s^2
    _close(M.acceleration(v[1:], v[:-1], dt), [100.0, 200.0])
    stepped = [float(M.acceleration(v[i], v[i - 1], dt)) for i in (1, 2)]
    _close(stepped, [100.0, 200.0])


def test_knee_shear_and_bending_picks_dof_0_and_3():
    # (slide x, y, z, valgus, flexion, axial)
    q = jnp.asarray([0.004, -0.001, 0.002, 0.15, 0.6, -0.2])
    shear, bending = M.knee_shear_and_bending(q)
    _close(shear, 0.004)    # DOF 0
    _close(bending, 0.15)   # DOF 3
    qb = jnp.stack([q, -q])   # batched (2, 6)
    shear_b, bending_b = M.knee_shear_and_bending(qb)
    _close(shear_b, [0.004, -0.004])
    _close(bending_b, [0.15, -0.15])


def test_condyle_forces_sums_pairs():
    pairs = jnp.asarray([100.0, 200.0, 30.0, 4.0])   # medial-plat., lateral-plat., medial-emin., lateral-emin.
    # medial = 100 + 30 = 130 N ; lateral = 200 + 4 = 204 N
    _close(M.condyle_forces(pairs), [130.0, 204.0])
    batched = jnp.stack([pairs, 2 * pairs])
    _close(M.condyle_forces(batched), [[130.0, 204.0], [260.0, 408.0]])


def test_strain_at_rupture_or_max():
    # (0.02625 + 0.005) / 0.025 - 1 = 0.03125 / 0.025 - 1 = 1.25 - 1 = 0.25
    _close(M.strain_at_rupture_or_max(jnp.asarray(0.02625), jnp.asarray(0.005), jnp.asarray(0.025)), 0.25)
    # no elongation from a slack start: 0.024 / 0.025 - 1 = -0.04
    _close(M.strain_at_rupture_or_max(jnp.asarray(0.024), jnp.asarray(0.0), jnp.asarray(0.025)), -0.04)


# ---------------------------------------------------------------------------
# results.status_of
# ---------------------------------------------------------------------------

def _ok_metrics() -> dict:
    m = {k: 0.01 for k in results.METRIC_COLUMNS}
    m.update(max_speed=1.0, max_condyle_penetration=0.001, max_frontend_penetration=0.01)
    return m


def test_status_ok():
    assert results.status_of(_ok_metrics()) == results.STATUS_OK == "ok"


def test_status_nan():
    m = _ok_metrics()
    m["femur_mid_moment"] = float("nan")
    assert results.status_of(m).startswith("nan")


def test_status_exploded():
    m = _ok_metrics()
    m["max_speed"] = 500.0   # > EXPLODE_SPEED = 200 m/s
    assert results.status_of(m).startswith("exploded")


def test_status_penetration():
    m = _ok_metrics()
    m["max_condyle_penetration"] = 0.05   # 50 mm > 25 mm
    assert results.status_of(m).startswith("penetration")


def test_status_inf_rupture_time_is_ok():
    m = _ok_metrics()
    m["acl_rupture_time"] = float("inf")   # never ruptured
    assert results.status_of(m) == "ok"


# ---------------------------------------------------------------------------
# ligament_ais: seed 000 Table 1, slack ligaments and bad strains
# ---------------------------------------------------------------------------

def test_ligament_ais_slack_ligament_is_ais_1():
    """A negative strain is a slack ligament (l < l0; strain_at_rupture_or_max gives -0.04 above): AIS 1, down
    to the zero-length end -1 (LIG_STRAIN_MIN)."""
    np.testing.assert_array_equal(M.ligament_ais(np.array([-0.04, -1.0, 0.0, 0.13, 0.25])), [1, 1, 1, 2, 3])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1.0001, [0.1, math.nan], "12 %", None])
def test_ligament_ais_rejects_nan_inf_and_strain_below_minus_one(bad):
    with pytest.raises(ParamError, match=r"strain( must be | = ).*\[-1, inf\)"):
        M.ligament_ais(bad)
