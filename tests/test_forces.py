"""Force laws of ``mjxleg.physics.forces`` against hand-computed cases.

Every expected number is written out, with its arithmetic in a comment.  JAX computes in
float32 by default, so the tolerances below allow a few tens of ulp.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg.physics import forces as F

RTOL = 1e-5          # relative tolerance on forces / moments (float32: ~100 ulp)
ATOL = 1e-4          # absolute tolerance for values that should be (near) zero, N
GRAD_RTOL = 1e-4     # relative tolerance on hand-computed derivatives

# Blankevoort parameters of the hand cases: k = 1e4 N per unit strain, e_t = 0.06.
K = 1.0e4
ET = 0.06

# Loading curve of the front-end hand cases (mjxleg's generic bumper curve).
XS = jnp.array([0.0, 0.02, 0.05, 0.08, 0.12])
YS = jnp.array([0.0, 1500.0, 4000.0, 7000.0, 15000.0])


def close(actual, expected, rtol=RTOL, atol=ATOL):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, rtol=rtol, atol=atol)


def all_finite(tree) -> bool:
    return all(bool(np.all(np.isfinite(np.asarray(x)))) for x in jax.tree_util.tree_leaves(tree))


# ---------------------------------------------------------------------------
# safe_norm
# ---------------------------------------------------------------------------

def test_safe_norm_value_and_gradient():
    v = jnp.array([3.0, 4.0, 0.0])
    close(F.safe_norm(v), 5.0)                               # sqrt(9 + 16)
    close(jax.grad(F.safe_norm)(v), [0.6, 0.8, 0.0])          # v / |v|
    batch = jnp.array([[3.0, 4.0, 0.0], [0.0, 0.0, 2.0]])
    close(F.safe_norm(batch), [5.0, 2.0])


def test_safe_norm_gradient_finite_at_zero():
    z = jnp.zeros(3)
    assert float(F.safe_norm(z)) == 0.0
    g = jax.grad(F.safe_norm)(z)
    assert all_finite(g)


# ---------------------------------------------------------------------------
# blankevoort
# ---------------------------------------------------------------------------

def test_blankevoort_slack_is_zero():
    close(F.blankevoort(jnp.array([-0.1, -1e-6, 0.0]), K, ET), [0.0, 0.0, 0.0], atol=0.0)


def test_blankevoort_toe_region():
    # F = k e^2 / (2 e_t) = 1e4 * 0.03^2 / 0.12 = 9 / 0.12 = 75 N
    close(F.blankevoort(jnp.array(0.03), K, ET), 75.0)


def test_blankevoort_linear_region():
    # F = k (e - e_t / 2) = 1e4 * (0.10 - 0.03) = 700 N
    close(F.blankevoort(jnp.array(0.10), K, ET), 700.0)
    # 1e4 * (0.25 - 0.03) = 2200 N
    close(F.blankevoort(jnp.array(0.25), K, ET), 2200.0)


def test_blankevoort_keeps_shape():
    e = jnp.array([[-0.1, 0.03], [0.06, 0.10]])
    # 0, 75, k e_t / 2 = 300, 700
    close(F.blankevoort(e, K, ET), [[0.0, 75.0], [300.0, 700.0]])


def test_blankevoort_continuous_value_and_slope_at_toe_strain():
    # At e = e_t both branches give k e_t / 2 = 1e4 * 0.03 = 300 N and slope k = 1e4 N.
    close(F.blankevoort(jnp.array(ET), K, ET), 300.0)
    d = 1e-5
    below = F.blankevoort(jnp.array(ET - d), K, ET)     # 1e4 (0.05999)^2 / 0.12 = 299.9000...
    above = F.blankevoort(jnp.array(ET + d), K, ET)     # 1e4 (0.06001 - 0.03)  = 300.1
    close(below, K * (ET - d) ** 2 / (2 * ET), rtol=1e-5)
    close(above, K * (ET + d - ET / 2), rtol=1e-5)
    # No jump: the two one-sided values differ only by slope * 2d = 1e4 * 2e-5 = 0.2 N.
    assert abs(float(above) - float(below) - 0.2) < 1e-2
    # Slope: toe side k (e_t - d) / e_t, linear side k.
    g = jax.grad(F.blankevoort)
    close(g(jnp.array(ET - d), K, ET), K * (ET - d) / ET, rtol=GRAD_RTOL)
    close(g(jnp.array(ET + d), K, ET), K, rtol=GRAD_RTOL)
    close(g(jnp.array(ET), K, ET), K, rtol=GRAD_RTOL)


def test_blankevoort_gradient_finite_at_kinks():
    g = jax.grad(F.blankevoort, argnums=(0, 1, 2))
    for e in (0.0, ET, -0.05, 0.03, 0.1):
        assert all_finite(g(jnp.array(e), jnp.array(K), jnp.array(ET))), e
    # dF/de at e = 0 is k e / e_t = 0; at e = 0.03 it is 1e4 * 0.03 / 0.06 = 5000.
    close(g(jnp.array(0.0), K, ET)[0], 0.0, atol=1e-6)
    close(g(jnp.array(0.03), K, ET)[0], 5000.0, rtol=GRAD_RTOL)
    # dF/de_t = -k e^2 / (2 e_t^2) (toe) and -k / 2 (linear): both -5000 at e = e_t.
    close(g(jnp.array(ET), K, ET)[2], -5000.0, rtol=GRAD_RTOL)
    close(g(jnp.array(0.1), K, ET)[2], -5000.0, rtol=GRAD_RTOL)


# ---------------------------------------------------------------------------
# ligament_force
# ---------------------------------------------------------------------------

C_LIG = 250.0   # N s/m


def lig(length, velocity, damage=0.0, rest=1.0):
    return F.ligament_force(jnp.array(length), jnp.array(velocity), jnp.array(rest), K, C_LIG, ET,
                            jnp.array(damage))


def test_ligament_force_taut_with_damper():
    # strain = 1.125 / 1 - 1 = 0.125 (linear region)
    # elastic = 1e4 (0.125 - 0.03) = 950 N;  viscous = 250 * 0.5 = 125 N;  total 1075 N
    tension, strain = lig(1.125, 0.5)
    close(strain, 0.125)
    close(tension, 1075.0)


def test_ligament_force_realistic_rest_length():
    # l0 = 25 mm, l = 26.25 mm: strain 0.05 (toe): 1e4 * 0.05^2 / 0.12 = 208.333 N
    # plus the damper, recruited in the toe region: 250 * 0.1 * (0.05 / 0.06) = 20.833 N  -> 229.167 N
    tension, strain = lig(0.02625, 0.1, rest=0.025)
    close(strain, 0.05, rtol=1e-5, atol=1e-6)
    close(tension, 25.0 / 0.12 + 25.0 * 0.05 / 0.06, rtol=1e-5)


def test_ligament_force_continuous_when_it_tightens():
    # lengthening at 2 m/s: the damper grows with the strain over the toe region (250 * 2 * e / 0.06), so the
    # tension tends to 0 as e -> 0+ (it was 500 N at once): 0.834 N at e = 1e-4 (rtol 1e-3: the float32 strain
    # of a 1.0001 m length), 37.5 + 250 N at e = 0.03
    for e, want in ((1e-4, 1e4 * 1e-8 / 0.12 + 500.0 * 1e-4 / 0.06), (0.03, 1e4 * 0.03 ** 2 / 0.12 + 500.0 * 0.5)):
        close(lig(1.0 + e, 2.0)[0], want, rtol=1e-3)


def test_ligament_force_damper_only_when_taut():
    # strain = 0.875 - 1 = -0.125: slack, so the damper (250 * 2 = 500 N) must not act.
    tension, strain = lig(0.875, 2.0)
    close(strain, -0.125)
    close(tension, 0.0, atol=0.0)


def test_ligament_force_tension_only():
    # strain = 0.03125 (toe): elastic = 1e4 * 0.03125^2 / 0.12 = 81.380 N
    # viscous = 250 * (-1) * (0.03125 / 0.06) = -130.2 N -> sum -48.8 N -> clamped to 0 (a ligament never pushes)
    tension, _ = lig(1.03125, -1.0)
    close(tension, 0.0, atol=0.0)
    # Same strain, slower shortening: 81.380 - 250 * 0.2 * 0.52083 = 55.339 N
    tension, _ = lig(1.03125, -0.2)
    close(tension, 1e4 * 0.03125 ** 2 / 0.12 - 50.0 * 0.03125 / 0.06, rtol=1e-5)


def test_ligament_force_damage_scaling():
    # 1075 N (see above) * (1 - 0.4) = 645 N
    close(lig(1.125, 0.5, damage=0.4)[0], 645.0)
    close(lig(1.125, 0.5, damage=1.0)[0], 0.0, atol=0.0)
    close(lig(1.125, 0.5, damage=0.0)[0], 1075.0)


# ---------------------------------------------------------------------------
# rupture_damage
# ---------------------------------------------------------------------------

def test_rupture_damage_half_at_threshold():
    close(F.rupture_damage(jnp.array(0.25), 0.25, 0.002), 0.5, atol=0.0)


def test_rupture_damage_hand_values():
    # sigmoid(ln 3) = 1 / (1 + 1/3) = 0.75 ; sigmoid(-ln 3) = 0.25
    w = 0.002
    close(F.rupture_damage(jnp.array(0.25 + w * math.log(3.0)), 0.25, w), 0.75)
    close(F.rupture_damage(jnp.array(0.25 - w * math.log(3.0)), 0.25, w), 0.25)
    # 5 % strain below the threshold: sigmoid(-0.05 / 0.002) = sigmoid(-25) ~ 1.4e-11
    close(F.rupture_damage(jnp.array(0.20), 0.25, w), 0.0, atol=1e-9)


def test_rupture_damage_monotone():
    e = jnp.linspace(0.0, 0.5, 1001)
    d = np.asarray(F.rupture_damage(e, 0.25, 0.02))
    assert np.all(np.diff(d) >= 0.0)
    assert np.all(np.diff(d[400:600]) > 0.0)   # strictly increasing around the threshold
    assert d[0] < 1e-5 and d[-1] > 1 - 1e-5


# ---------------------------------------------------------------------------
# piecewise_linear
# ---------------------------------------------------------------------------

def test_piecewise_linear_interpolation():
    # 0.01: halfway to (0.02, 1500) -> 750 N
    # 0.035: halfway between (0.02, 1500) and (0.05, 4000) -> 2750 N
    # 0.05: a knot -> 4000 N
    close(F.piecewise_linear(jnp.array([0.01, 0.035, 0.05]), XS, YS), [750.0, 2750.0, 4000.0])


def test_piecewise_linear_extrapolates_last_segment():
    # last slope (15000 - 7000) / (0.12 - 0.08) = 2e5 N/m; at 0.14: 15000 + 2e5 * 0.02 = 19000 N
    close(F.piecewise_linear(jnp.array(0.14), XS, YS), 19000.0)


def test_piecewise_linear_clamps_below_first_point():
    close(F.piecewise_linear(jnp.array(-0.01), XS, YS), 0.0, atol=0.0)
    # with ys[0] = 5: below xs[0] the result is ys[0] = 5
    close(F.piecewise_linear(jnp.array(-1.0), jnp.array([0.0, 1.0]), jnp.array([5.0, 7.0])), 5.0)


# ---------------------------------------------------------------------------
# hysteresis_force
# ---------------------------------------------------------------------------

def hyst(pen, pen_max, ef=0.3):
    return F.hysteresis_force(jnp.array(pen), jnp.array(pen_max), XS, YS, jnp.array(ef))


def test_hysteresis_loading_follows_curve():
    # pen == pen_max: on the loading curve.  f(0.01) = 750 N, f(0.05) = 4000 N, f(0.14) = 19000 N
    close(hyst(0.01, 0.01), 750.0)
    close(hyst(0.05, 0.05), 4000.0)
    close(hyst(0.14, 0.14), 19000.0)


def test_hysteresis_unloading_line():
    # pen_max = 0.05, f(pen_max) = 4000 N, elastic fraction 0.3:
    # permanent set (1 - 0.3) * 0.05 = 0.035 m, span 0.015 m.
    # pen = 0.04: unload = 4000 * (0.04 - 0.035) / 0.015 = 1333.33 N
    #             load   = 1500 + 2500 * (0.02 / 0.03) = 3166.67 N  -> min = 1333.33 N
    close(hyst(0.04, 0.05), 4000.0 / 3.0)
    # at the permanent set the force is 0
    close(hyst(0.035, 0.05), 0.0, atol=1e-2)
    # below the permanent set the line is negative: clamped to 0, never negative
    close(hyst(0.03, 0.05), 0.0, atol=0.0)
    close(hyst(0.001, 0.05), 0.0, atol=0.0)


def test_hysteresis_full_elastic_recovery_takes_minimum():
    # elastic fraction 1: the unloading line runs from (0.05, 4000) to (0, 0).
    # pen = 0.025: line 4000 * 0.025 / 0.05 = 2000 N; curve 1500 + 2500 * 0.005 / 0.03 = 1916.67 N
    # -> min(curve, line) = 1916.67 N
    close(hyst(0.025, 0.05, ef=1.0), 1500.0 + 2500.0 / 6.0)


def test_hysteresis_zero_without_contact():
    close(hyst(0.0, 0.05), 0.0, atol=0.0)
    close(hyst(-0.01, 0.05), 0.0, atol=0.0)
    close(hyst(-0.01, 0.0), 0.0, atol=0.0)


def test_hysteresis_never_negative():
    pens = jnp.linspace(-0.02, 0.1, 241)
    f = np.asarray(jax.vmap(lambda p: hyst(p, 0.1))(pens))
    assert np.all(f >= 0.0)


def test_hysteresis_gradient_finite_at_kinks():
    g = jax.grad(F.hysteresis_force, argnums=(0, 1, 3, 4))
    cases = [(0.0, 0.05), (0.0, 0.0), (0.05, 0.05), (0.035, 0.05), (0.02, 0.02), (0.02, 0.05),
             (-0.01, 0.05), (0.12, 0.12)]
    for pen, pm in cases:
        out = g(jnp.array(pen), jnp.array(pm), XS, YS, jnp.array(0.3))
        assert all_finite(out), (pen, pm)
    # On the unloading line the slope is f(pen_max) / span = 4000 / 0.015 = 266666.7 N/m
    close(g(jnp.array(0.04), jnp.array(0.05), XS, YS, jnp.array(0.3))[0], 4000.0 / 0.015, rtol=GRAD_RTOL)
    # Where the loading curve lies below the unloading line (elastic fraction 1, pen 0.025 < pen_max
    # 0.05, see test_hysteresis_full_elastic_recovery_takes_minimum) the slope is that of the curve
    # between 0.02 and 0.05: 2500 / 0.03 = 83333.3 N/m
    close(g(jnp.array(0.025), jnp.array(0.05), XS, YS, jnp.array(1.0))[0], 2500.0 / 0.03, rtol=GRAD_RTOL)


# ---------------------------------------------------------------------------
# penalty_contact
# ---------------------------------------------------------------------------

def test_penalty_contact():
    k, c = 1.0e5, 100.0
    # 1e5 * 0.01 + 100 * (-2) = 1000 - 200 = 800 N
    close(F.penalty_contact(jnp.array(0.01), jnp.array(-2.0), k, c), 800.0)
    # 1e5 * 0.002 + 100 * 1 = 300 N
    close(F.penalty_contact(jnp.array(0.002), jnp.array(1.0), k, c), 300.0)
    # 1000 - 100 * 20 = -1000 -> compressive only: 0
    close(F.penalty_contact(jnp.array(0.01), jnp.array(-20.0), k, c), 0.0, atol=0.0)
    # no penetration: 0 even with an approaching rate
    close(F.penalty_contact(jnp.array(-0.01), jnp.array(5.0), k, c), 0.0, atol=0.0)
    close(F.penalty_contact(jnp.array(0.0), jnp.array(5.0), k, c), 0.0, atol=0.0)


# ---------------------------------------------------------------------------
# regularized_friction
# ---------------------------------------------------------------------------

MU, N_FORCE, V_EPS = 0.3, 100.0, 0.01


def test_friction_hand_case():
    # v = (0.006, 0.008, 0): |v| = 0.01 = v_eps, direction (0.6, 0.8, 0)
    # |F| = 0.3 * 100 * tanh(1) = 30 * 0.7615941559557649 = 22.847824678672946 N
    # F = -22.8478 * (0.6, 0.8, 0) = (-13.708695, -18.278260, 0)
    v = jnp.array([0.006, 0.008, 0.0])
    f = F.regularized_friction(v, jnp.array(N_FORCE), MU, V_EPS)
    mag = 30.0 * math.tanh(1.0)
    close(f, [-0.6 * mag, -0.8 * mag, 0.0])


def test_friction_direction_opposes_sliding_and_saturates():
    # |v| = 1 m/s >> v_eps: tanh(100) = 1, |F| = mu N = 30 N, opposite to v.
    v = jnp.array([0.0, -0.6, 0.8])
    f = np.asarray(F.regularized_friction(v, jnp.array(N_FORCE), MU, V_EPS))
    close(f, [0.0, 18.0, -24.0])
    assert np.dot(f, np.asarray(v)) < 0
    close(np.cross(f, np.asarray(v)), [0.0, 0.0, 0.0])


def test_friction_batched():
    v = jnp.array([[0.006, 0.008, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    n = jnp.array([100.0, 100.0, 50.0])
    f = F.regularized_friction(v, n, MU, V_EPS)
    assert f.shape == (3, 3)
    mag = 30.0 * math.tanh(1.0)
    # row 3: -0.3 * 50 * tanh(200) * (1, 0, 0) = (-15, 0, 0)
    close(f, [[-0.6 * mag, -0.8 * mag, 0.0], [0.0, 0.0, 0.0], [-15.0, 0.0, 0.0]])


def test_friction_zero_at_rest_with_finite_gradient():
    z = jnp.zeros(3)
    f = F.regularized_friction(z, jnp.array(N_FORCE), MU, V_EPS)
    close(f, [0.0, 0.0, 0.0], atol=0.0)
    jac = jax.jacfwd(F.regularized_friction, argnums=(0, 1))(z, jnp.array(N_FORCE), MU, V_EPS)
    assert all_finite(jac)
    jac_rev = jax.jacrev(F.regularized_friction)(z, jnp.array(N_FORCE), MU, V_EPS)
    assert all_finite(jac_rev)


def test_friction_gradient_near_rest_is_viscous():
    # For |v| << v_eps the law is -mu N v / v_eps: Jacobian -0.3 * 100 / 0.01 = -3000 N s/m * I.
    v = jnp.array([1e-6, 0.0, 0.0])
    jac = jax.jacfwd(F.regularized_friction)(v, jnp.array(N_FORCE), MU, V_EPS)
    close(jac, -3000.0 * np.eye(3), rtol=1e-3, atol=1e-2)


def test_friction_gradient_at_rest_matches_limit():
    jac = jax.jacfwd(F.regularized_friction)(jnp.zeros(3), jnp.array(N_FORCE), MU, V_EPS)
    close(jac, -3000.0 * np.eye(3), rtol=1e-3, atol=1e-2)


# ---------------------------------------------------------------------------
# bending_moment
# ---------------------------------------------------------------------------

def test_bending_moment():
    # k = 270 N m/rad, angle 0.1 rad, c = 2 N m s/rad, rate 3 rad/s
    # intact: 270 * 0.1 + 2 * 3 = 27 + 6 = 33 N m
    close(F.bending_moment(jnp.array(0.1), jnp.array(3.0), 270.0, 2.0), 33.0)
    # alpha = 0.5: 0.5 * 27 + 6 = 19.5 N m
    close(F.bending_moment(jnp.array(0.1), jnp.array(3.0), 270.0, 2.0, alpha=0.5), 19.5)
    # fractured (alpha = 0): only the damper, 6 N m
    close(F.bending_moment(jnp.array(0.1), jnp.array(3.0), 270.0, 2.0, alpha=0.0), 6.0)
    # sign follows the angle: 270 * (-0.2) + 2 * 0 = -54 N m
    close(F.bending_moment(jnp.array(-0.2), jnp.array(0.0), 270.0, 2.0), -54.0)


# ---------------------------------------------------------------------------
# closest_point_xz
# ---------------------------------------------------------------------------

A_SEG = jnp.array([0.1, 0.2, 0.0])   # vertical segment x = 0.1, y = 0.2, z from 0 to 1
B_SEG = jnp.array([0.1, 0.2, 1.0])


def test_closest_point_line_through_middle():
    # line along y through (x, z) = (0.3, 0.5): t = 0.5, q = (0.1, 0.2, 0.5), sep = (0.1-0.3, 0.5-0.5)
    t, q, sep = F.closest_point_xz(A_SEG, B_SEG, jnp.array([0.3, 0.5]))
    close(t, 0.5)
    close(q, [0.1, 0.2, 0.5], atol=1e-7)
    close(sep, [-0.2, 0.0], atol=1e-7)


def test_closest_point_clamps_above_top_end():
    # line at z = 1.4, above the top end z = 1: t clamps to 1, q = b, sep = (0.1-0.3, 1.0-1.4)
    t, q, sep = F.closest_point_xz(A_SEG, B_SEG, jnp.array([0.3, 1.4]))
    close(t, 1.0, atol=0.0)
    close(q, [0.1, 0.2, 1.0], atol=1e-7)
    close(sep, [-0.2, -0.4], atol=1e-7)


def test_closest_point_clamps_below_bottom_end():
    # line at z = -0.5: t = 0, q = a, sep = (-0.2, 0.5)
    t, q, sep = F.closest_point_xz(A_SEG, B_SEG, jnp.array([0.3, -0.5]))
    close(t, 0.0, atol=0.0)
    close(q, [0.1, 0.2, 0.0], atol=1e-7)
    close(sep, [-0.2, 0.5], atol=1e-7)


def test_closest_point_ignores_y_and_handles_degenerate_segment():
    # The line runs along y, so only x-z matters: a = (0, -1, 0), b = (0, 1, 1), line at (0.2, 0.5)
    # -> t = 0.5, q = (0, 0, 0.5), sep = (-0.2, 0)
    t, q, sep = F.closest_point_xz(jnp.array([0.0, -1.0, 0.0]), jnp.array([0.0, 1.0, 1.0]),
                                   jnp.array([0.2, 0.5]))
    close(t, 0.5)
    close(q, [0.0, 0.0, 0.5], atol=1e-7)
    close(sep, [-0.2, 0.0], atol=1e-7)
    # a == b: t = 0, q = a, everything finite
    t, q, sep = F.closest_point_xz(A_SEG, A_SEG, jnp.array([0.3, 0.5]))
    assert all_finite((t, q, sep))
    close(q, [0.1, 0.2, 0.0], atol=1e-7)
    close(sep, [-0.2, -0.5], atol=1e-7)


def test_part_penetration_cylinder_in_front_slab_behind():
    """forces.part_penetration by hand (radii sum 0.1 m): in front of the axis the cylinder (radius - |sep|,
    along sep); behind it a slab (radius - |sep_z| + |sep_x|, pushed +x); equal at sep_x = 0 (exact)."""
    from mjxleg.physics.forces import part_penetration

    sep = jnp.array([[0.06, 0.08], [0.0, 0.03], [-0.05, 0.03], [-0.2, 0.0]])
    pen, n = part_penetration(sep, jnp.asarray(0.1))
    np.testing.assert_allclose(pen, [0.0, 0.07, 0.12, 0.3], atol=1e-7)
    # behind the axis the push is the mirror image of sep, (|sep_x|, sep_z) / |sep|: (0.05, 0.03) / 0.0583
    np.testing.assert_allclose(n, [[0.6, 0.8], [0.0, 1.0], [0.05 / 0.0034 ** 0.5, 0.03 / 0.0034 ** 0.5], [1.0, 0.0]],
                               atol=1e-6)
    eps = 1e-6
    (a, na), (b, nb) = (part_penetration(jnp.array([x, 0.03]), jnp.asarray(0.1)) for x in (eps, -eps))
    np.testing.assert_allclose(a, b, atol=3e-6)     # the penetration is continuous across the axis
    np.testing.assert_allclose(na, nb, atol=1e-4)   # and so is the push (it turned by 90 degrees until issue 35)


def test_frontend_normal_force_damper_grows_over_the_ramp():
    """forces.frontend_normal_force by hand (c = 100 N s/m, closing at 11 m/s, ramp 5 mm): the damper's 1.1 kN
    builds up over the ramp, so the force is continuous at first touch; no force out of contact, none pulling."""
    f = lambda el, pen, rate: float(F.frontend_normal_force(el, pen, rate, 100.0, 0.005))   # noqa: E731
    close(f(0.0, 1e-7, 11.0), 1100.0 * 1e-7 / 0.005, rtol=1e-4)     # -> 0 at first touch (was 1.1 kN at once)
    close(f(50.0, 0.0025, 11.0), 50.0 + 550.0, rtol=1e-6)            # half way up the ramp
    close(f(50.0, 0.02, 11.0), 50.0 + 1100.0, rtol=1e-6)             # past it: the full c pen_rate
    close(f(500.0, -0.001, 11.0), 0.0, atol=0.0)                     # out of contact
    close(f(50.0, 0.02, -11.0), 0.0, atol=0.0)                       # separating fast: never pulls
