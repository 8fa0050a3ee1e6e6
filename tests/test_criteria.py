"""``mjxleg.injury.criteria``: regulation legform criteria at, just below and just above each threshold.

References: the limits of ``mjxleg.constants`` (EEVC WG17 report 1998/2002, UN R127, Euro NCAP
Flex-PLI protocol, via docs/references.md).  "Just below/above" is a relative step ``STEP`` from
the limit; sliding-scale points are compared to hand-computed values to ``EXACT``.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.injury import criteria as K

STEP = 1e-6    # relative distance of "just below" / "just above" from a limit (>> LIMIT_RTOL)
EXACT = 1e-12  # points computed by hand (double precision)

SHEAR, BEND, ACC = float(C.EEVC_KNEE_SHEAR_LIMIT), float(C.EEVC_KNEE_BENDING_LIMIT), float(C.EEVC_TIBIA_ACCEL_LIMIT)
TIBIA, MCL, CRU = (float(C.R127_FLEXPLI_TIBIA_MOMENT_LIMIT), float(C.R127_FLEXPLI_MCL_LIMIT),
                   float(C.R127_FLEXPLI_CRUCIATE_LIMIT))


def test_limits_are_the_published_numbers():
    """docs/references.md 'Legforms and criteria', converted to SI by hand; exact to 1e-12."""
    assert SHEAR == pytest.approx(6e-3, abs=EXACT)
    assert BEND == pytest.approx(15 * math.pi / 180, abs=EXACT)
    assert ACC == pytest.approx(150 * 9.80665, abs=1e-9)
    assert (TIBIA, MCL, CRU) == pytest.approx((340.0, 22e-3, 13e-3), abs=EXACT)
    assert float(C.EURONCAP_FLEXPLI_TIBIA_HIGHER) == 282.0 and float(C.EURONCAP_FLEXPLI_TIBIA_LOWER) == 340.0
    assert float(C.EURONCAP_FLEXPLI_MCL_HIGHER) == pytest.approx(19e-3, abs=EXACT)
    assert float(C.EURONCAP_FLEXPLI_MCL_LOWER) == pytest.approx(22e-3, abs=EXACT)
    assert float(C.EURONCAP_FLEXPLI_CRUCIATE_CAP) == pytest.approx(10e-3, abs=EXACT)


@pytest.mark.parametrize("which", [0, 1, 2])
def test_eevc_at_below_and_above_each_limit(which):
    """EEVC WG17: a value at its limit passes, 1e-6 below passes, 1e-6 above fails (others well inside)."""
    limits = [SHEAR, BEND, ACC]
    inside = [0.5 * v for v in limits]

    def with_value(v):
        args = list(inside)
        args[which] = v
        return K.eevc_pass(*args)

    lim = limits[which]
    assert bool(with_value(lim))
    assert bool(with_value(lim * (1 - STEP)))
    assert not bool(with_value(lim * (1 + STEP)))


def test_eevc_limit_reached_through_a_unit_conversion_passes():
    """6 mm written as 6 * 1e-3 m (not bitwise 0.006) is at the limit: passes (LIMIT_RTOL)."""
    assert bool(K.eevc_pass(6 * 1e-3, math.radians(15.0), 150 * float(C.G0)))


@pytest.mark.parametrize("which", [0, 1, 2, 3])
def test_r127_at_below_and_above_each_limit(which):
    """UN R127 Flex-PLI: tibia 340 N m, MCL 22 mm, ACL 13 mm, PCL 13 mm; at the limit passes."""
    limits = [TIBIA, MCL, CRU, CRU]
    inside = [0.5 * v for v in limits]

    def with_value(v):
        args = list(inside)
        args[which] = v
        return K.flexpli_r127_pass(*args)

    lim = limits[which]
    assert bool(with_value(lim))
    assert bool(with_value(lim * (1 - STEP)))
    assert not bool(with_value(lim * (1 + STEP)))


def test_r127_and_eevc_are_vectorised_over_numpy_and_jax():
    """Elementwise over arrays (numpy -> numpy, jax -> jax), broadcast with scalars."""
    m = np.array([TIBIA * (1 - STEP), TIBIA, TIBIA * (1 + STEP)])
    np.testing.assert_array_equal(K.flexpli_r127_pass(m, 0.01, 0.005, 0.005), [True, True, False])
    out = K.eevc_pass(jnp.array([0.001, 0.010]), 0.1, 100.0)
    assert hasattr(out, "device")  # a jax array
    np.testing.assert_array_equal(np.asarray(out), [True, False])


@pytest.mark.parametrize("value, expected", [(282.0, 0.5), (340.0, 0.0), (311.0, 0.25), (0.0, 0.5), (400.0, 0.0),
                                             (282.0 * (1 - STEP), 0.5), (340.0 * (1 + STEP), 0.0)])
def test_euroncap_tibia_sliding_scale_ends_and_midpoint(value, expected):
    """Tibia 282-340 N m: 0.5 point at 282, 0 at 340, (340 - 311) / 58 * 0.5 = 0.25 at the midpoint."""
    assert float(K.euroncap_tibia_points(value)) == pytest.approx(expected, abs=EXACT)


@pytest.mark.parametrize("mcl, expected", [(19e-3, 0.5), (22e-3, 0.0), (20.5e-3, 0.25), (10e-3, 0.5), (30e-3, 0.0)])
def test_euroncap_mcl_sliding_scale_ends_and_midpoint(mcl, expected):
    """MCL 19-22 mm: 0.5 point at 19, 0 at 22, 0.25 at 20.5 mm (ACL, PCL well below 10 mm)."""
    assert float(K.euroncap_knee_points(mcl, 2e-3, 2e-3)) == pytest.approx(expected, abs=EXACT)


@pytest.mark.parametrize("which", ["acl", "pcl"])
def test_euroncap_cruciate_cap_zeroes_the_knee(which):
    """ACL/PCL 10 mm: just below keeps the MCL points, at 10 mm and above the knee scores 0."""
    cap = float(C.EURONCAP_FLEXPLI_CRUCIATE_CAP)

    def knee(v):
        acl, pcl = (v, 1e-3) if which == "acl" else (1e-3, v)
        return float(K.euroncap_knee_points(15e-3, acl, pcl))

    assert knee(cap * (1 - STEP)) == pytest.approx(0.5, abs=EXACT)
    assert knee(cap) == 0.0
    assert knee(10 * 1e-3) == 0.0
    assert knee(cap * (1 + STEP)) == 0.0


def test_euroncap_total_is_tibia_plus_knee():
    """Hand sums: best 1.0; both midpoints 0.5; worst 0; capped knee leaves the tibia points."""
    assert float(K.euroncap_points(200.0, 15e-3, 5e-3, 5e-3)) == pytest.approx(1.0, abs=EXACT)
    assert float(K.euroncap_points(311.0, 20.5e-3, 5e-3, 6e-3)) == pytest.approx(0.5, abs=EXACT)
    assert float(K.euroncap_points(350.0, 25e-3, 5e-3, 5e-3)) == pytest.approx(0.0, abs=EXACT)
    assert float(K.euroncap_points(282.0, 15e-3, 11e-3, 5e-3)) == pytest.approx(0.5, abs=EXACT)
    got = K.euroncap_points(np.array([282.0, 311.0, 340.0]), 19e-3, 0.0, 0.0)
    np.testing.assert_allclose(got, [1.0, 0.75, 0.5], atol=EXACT)


def test_sliding_scale_rejects_inverted_limits():
    with pytest.raises(ParamError, match="lower > higher"):
        K.sliding_scale(1.0, 2.0, 1.0)


@pytest.mark.parametrize("bad", [math.nan, -1e-3, math.inf, "6 mm", None, True, [0.001, math.nan], 1 + 2j])
@pytest.mark.parametrize("fn, argnames", [
    (K.eevc_pass, ("shear_m", "bending_rad", "tibia_accel_ms2")),
    (K.flexpli_r127_pass, ("tibia_moment_Nm", "mcl_m", "acl_m", "pcl_m")),
    (K.euroncap_points, ("tibia_moment_Nm", "mcl_m", "acl_m", "pcl_m")),
])
def test_bad_input_names_the_argument_and_range(fn, argnames, bad):
    """NaN, inf, negative, strings, None, booleans and complex numbers raise ParamError naming the
    argument and the allowed range (finite, >= 0)."""
    for i, name in enumerate(argnames):
        args = [0.001] * len(argnames)
        args[i] = bad
        with pytest.raises(ParamError, match=rf"{name}( must be | = ).*\[0, inf\)"):
            fn(*args)


@pytest.mark.parametrize("fn, args, names", [
    (K.eevc_pass, (np.zeros(3), np.zeros(2), 0.0), r"shear_m \(3,\), bending_rad \(2,\), tibia_accel_ms2 \(\)"),
    (K.flexpli_r127_pass, (np.zeros(3), 0.0, np.zeros((2, 1)), np.zeros(4)),
     r"tibia_moment_Nm \(3,\), mcl_m \(\), acl_m \(2, 1\), pcl_m \(4,\)"),
    (K.euroncap_knee_points, (np.zeros(2), np.zeros(3), 0.0), r"mcl_m \(2,\), acl_m \(3,\), pcl_m \(\)"),
    (K.euroncap_points, (np.zeros(3), np.zeros(2), 0.0, 0.0),
     r"tibia_moment_Nm \(3,\), mcl_m \(2,\), acl_m \(\), pcl_m \(\)"),
    (K.eevc_pass, (jnp.zeros(3), jnp.zeros(2), 0.0), r"shear_m \(3,\), bending_rad \(2,\)"),
])
def test_shapes_that_do_not_broadcast_name_each_argument(fn, args, names):
    """Mismatched array shapes raise ParamError naming every argument with its shape (not numpy's bare error)."""
    with pytest.raises(ParamError, match=rf"must have shapes that broadcast together .*; got {names}"):
        fn(*args)


def test_at_the_limit_is_rounding_only():
    """LIMIT_RTOL is 4 float64 units in the last place (8.9e-16): 13 * 1e-3 (1 ulp above 0.013) is at the R127
    cruciate limit, but 1e-11 relative is a real difference: 22.0000000001 mm fails R127, 9.9999999999 mm ACL
    is below the Euro NCAP 10 mm cap (the knee keeps its MCL points) and 10 * 1e-3 is at it."""
    assert K.LIMIT_RTOL == pytest.approx(8.881784197001252e-16, rel=EXACT)
    assert 13 * 1e-3 > CRU and bool(K.flexpli_r127_pass(100.0, 0.01, 13 * 1e-3, 13 * 1e-3))
    assert not bool(K.flexpli_r127_pass(100.0, 22.0000000001e-3, 0.005, 0.005))
    assert not bool(K.eevc_pass(6.0000000001e-3, 0.1, 100.0))
    assert float(K.euroncap_knee_points(15e-3, 9.9999999999e-3, 1e-3)) == pytest.approx(0.5, abs=EXACT)
    assert float(K.euroncap_knee_points(15e-3, 1e-3, 9.9999999999e-3)) == pytest.approx(0.5, abs=EXACT)
    assert float(K.euroncap_knee_points(15e-3, 10 * 1e-3, 1e-3)) == 0.0
