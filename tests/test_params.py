"""Validation of ``mjxleg.model.params``: bad input raises ``ParamError`` naming the field and the range."""

from __future__ import annotations

import re

import numpy as np
import pytest

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model.params import FIELDS, RANGES, broadcast, default_params, make_params, stack, validate

US_HIP = 0.915   # m, ~ US50M.hip_height = 0.493 + 0.4222 = 0.9152 m


# ---------------------------------------------------------------------------
# good input
# ---------------------------------------------------------------------------

def test_default_params_are_valid():
    p = make_params()
    assert set(p.as_dict()) == set(FIELDS)
    np.testing.assert_allclose(float(p.speed), 40.0 / 3.6, rtol=1e-6)


@pytest.mark.parametrize("frontend", sorted(C.FRONTENDS))
def test_every_frontend_valid_for_us50m(frontend):
    validate(default_params(frontend), hip_height=C.US50M.hip_height)


def test_good_overrides_are_applied():
    p = make_params({"butt_mass": 3.0, "speed": 5.0, "lig_stiffness_scale": 2.0, "bumper_height": 0.5},
                    hip_height=US_HIP)
    assert float(p.butt_mass) == 3.0
    assert float(p.speed) == 5.0
    assert float(p.lig_stiffness_scale) == 2.0
    np.testing.assert_allclose(float(p.bumper_height), 0.5, rtol=1e-6)


# The documented ranges (mjxleg/model/params.py RANGES), written out by hand: (low, high, unit, ends inclusive).
DOCUMENTED_RANGES = {"butt_mass": (0.0, 60.0, "kg", True), "lig_stiffness_scale": (0.05, 20.0, "1", True),
                     "speed": (0.0, 60.0 / 3.6, "m/s", False), "lig_rupture_strain": (0.01, 2.0, "1", True)}
OUTSIDE = 1e-6   # relative step just outside a range end


@pytest.mark.parametrize("name", sorted(DOCUMENTED_RANGES))
def test_range_ends_are_the_documented_ones(name):
    """Each end of the hand-written range: accepted if the range is closed there (the low end of speed is
    open), and a value ``OUTSIDE`` beyond it is rejected with the documented range in the message."""
    lo, hi, unit, incl = DOCUMENTED_RANGES[name]
    assert RANGES[name] == (lo, hi, unit, incl)
    allowed = re.escape(f"[{lo:g}, {hi:g}] {unit}" if incl else f"({lo:g}, {hi:g}] {unit}")
    make_params({name: hi})
    if incl:
        make_params({name: lo})
    else:
        with pytest.raises(ParamError, match=rf"{name}.*{allowed}"):
            make_params({name: lo})
    below = lo - OUTSIDE * max(abs(lo), 1.0)
    for bad in (below, hi * (1 + OUTSIDE)):
        with pytest.raises(ParamError, match=rf"{name}.*{allowed}"):
            make_params({name: bad})


@pytest.mark.parametrize("name", sorted(n for n in RANGES if RANGES[n][3]))
def test_every_closed_end_is_accepted_as_float32(name):
    """A closed end stored as float32, as Params stores it (0.01 -> 0.0099999998), is the end, not outside it.

    Reference: RANGES; exact.  (lig_rupture_strain, the front-end scales and the fracture times were
    rejected at their own ends before the ends were compared at the leaf's dtype.)"""
    lo, hi, _, _ = RANGES[name]
    validate(default_params().replace(**{name: np.float32(lo)}), hip_height=None)
    validate(default_params().replace(**{name: np.float32(hi)}), hip_height=None)


def test_good_batched_arrays_pass():
    make_params({"butt_mass": np.array([0.0, 2.0, 7.0]), "speed": np.array([5.0, 11.1, 16.0])})
    validate(broadcast(default_params(), 4))
    validate(stack([default_params("shape0"), default_params("shape3")]), hip_height=US_HIP)


# ---------------------------------------------------------------------------
# bad scalars
# ---------------------------------------------------------------------------

def test_negative_butt_mass():
    with pytest.raises(ParamError, match=r"butt_mass.*-1.*\[0, 60\] kg"):
        make_params({"butt_mass": -1.0})


def test_nan_speed():
    with pytest.raises(ParamError, match=r"speed.*finite.*\(0, 16.6667\] m/s"):
        make_params({"speed": float("nan")})


def test_infinite_speed():
    with pytest.raises(ParamError, match=r"speed.*finite.*\(0, 16.6667\] m/s"):
        make_params({"speed": float("inf")})


def test_zero_speed_excluded():
    with pytest.raises(ParamError, match=r"speed = 0 .*\(0, 16.6667\] m/s"):
        make_params({"speed": 0.0})


@pytest.mark.parametrize("value", [0.01, 50.0, -1.0])
def test_lig_stiffness_scale_out_of_range(value):
    with pytest.raises(ParamError, match=r"lig_stiffness_scale.*\[0\.05, 20\]"):
        make_params({"lig_stiffness_scale": value})


def test_bumper_above_hip():
    with pytest.raises(ParamError, match=r"bumper_height.*hip.*0\.915"):
        make_params({"bumper_height": 2.0}, hip_height=US_HIP)


def test_lbs_above_hip_names_lbs():
    with pytest.raises(ParamError, match=r"lbs_height.*hip"):
        make_params({"lbs_height": 0.95}, hip_height=US_HIP)


def test_ble_may_sit_above_the_hip():
    # seed 004 Fig. 15: the buttock meets the Shape 3 BLE (869 mm); only bumper and LBS are hip-bounded
    make_params({"ble_height": 0.95}, hip_height=US_HIP)


def test_height_bound_without_hip_is_the_static_range():
    make_params({"bumper_height": 1.0})                    # below 1.5 m, no hip given
    with pytest.raises(ParamError, match=r"bumper_height.*\[0\.05, 1\.5\] m"):
        make_params({"bumper_height": 2.0})


# ---------------------------------------------------------------------------
# unknown names
# ---------------------------------------------------------------------------

def test_unknown_name_via_replace():
    with pytest.raises(ParamError, match=r"unknown parameter 'bogus'.*butt_mass"):
        default_params().replace(bogus=1.0)


def test_unknown_name_via_make_params():
    with pytest.raises(ParamError, match=r"unknown parameter 'buttmass'.*butt_mass"):
        make_params({"buttmass": 1.0})


def test_unknown_frontend():
    with pytest.raises(ParamError, match=r"frontend.*shape0"):
        make_params(frontend="shape9")


# ---------------------------------------------------------------------------
# malformed curves
# ---------------------------------------------------------------------------

def test_non_increasing_bumper_curve():
    bad = [[0.0, 0.05, 0.02, 0.10], [0.0, 1000.0, 2000.0, 3000.0]]
    with pytest.raises(ParamError, match=r"bumper_curve.*increase"):
        make_params({"bumper_curve": bad})


def test_repeated_penetration_in_curve():
    bad = [[0.0, 0.01, 0.01], [0.0, 1000.0, 2000.0]]
    with pytest.raises(ParamError, match=r"ble_curve.*increase"):
        make_params({"ble_curve": bad})


def test_curve_not_starting_at_zero():
    with pytest.raises(ParamError, match=r"lbs_curve.*start at 0"):
        make_params({"lbs_curve": [[0.01, 0.02], [0.0, 1000.0]]})


def test_curve_negative_force():
    with pytest.raises(ParamError, match=r"bumper_curve.*>= 0"):
        make_params({"bumper_curve": [[0.0, 0.01, 0.02], [0.0, -5.0, 10.0]]})


def test_curve_wrong_shape():
    with pytest.raises(ParamError, match=r"bumper_curve.*shape"):
        make_params({"bumper_curve": np.zeros((3, 4))})


def test_curve_nan():
    with pytest.raises(ParamError, match=r"bumper_curve.*finite"):
        make_params({"bumper_curve": [[0.0, 0.01], [0.0, float("nan")]]})


# ---------------------------------------------------------------------------
# batched arrays are validated elementwise
# ---------------------------------------------------------------------------

def test_one_bad_element_in_array_raises():
    with pytest.raises(ParamError, match=r"butt_mass = -3 kg.*\[0, 60\] kg"):
        make_params({"butt_mass": np.array([1.0, 2.0, -3.0])})


def test_one_nan_element_in_2d_array_raises():
    with pytest.raises(ParamError, match=r"speed.*finite"):
        make_params({"speed": np.array([[5.0, 6.0], [7.0, np.nan]])})


def test_stacked_rows_with_one_bad_row_raise():
    good = default_params()
    bad = good.replace(speed=40.0)            # replace does not validate; validate must catch it
    with pytest.raises(ParamError, match=r"speed = 40 m/s.*\(0, 16.6667\] m/s"):
        validate(stack([good, good, bad]))


def test_batched_curves_one_bad_row_raises():
    p = broadcast(default_params(), 3)
    curves = np.array(p.bumper_curve)
    curves[1, 0, 2] = curves[1, 0, 1]          # row 1: repeated penetration
    with pytest.raises(ParamError, match=r"bumper_curve.*increase"):
        validate(p.replace(bumper_curve=curves))


def test_batched_height_one_above_hip_raises():
    with pytest.raises(ParamError, match=r"bumper_height.*hip"):
        make_params({"bumper_height": np.array([0.4, 0.5, 0.95])}, hip_height=US_HIP)


# ---------------------------------------------------------------------------
# malformed values
# ---------------------------------------------------------------------------

def test_one_dimensional_curve_raises_param_error():
    with pytest.raises(ParamError, match=r"bumper_curve.*shape"):
        make_params({"bumper_curve": [0.0, 1.0, 2.0]})


def test_non_numeric_value_raises_param_error():
    with pytest.raises(ParamError, match=r"speed"):
        make_params({"speed": "fast"})
