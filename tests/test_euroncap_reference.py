"""Euro NCAP legform scoring of ``mjxleg.injury.criteria`` against Euro NCAP's own rating code.

Reference: ``euroncap-rating-2026`` 5.4.9 (PyPI; Euro NCAP IVZW, made by IVEX NV; Apache-2.0), Euro NCAP's
implementation of its 2026 crash-protection rating.  ``tests/data/make_euroncap_reference.py``, run in a venv of
its own (the package pins pandas < 3), evaluates it into ``tests/data/euroncap_reference.csv``; this test reads
that table only and never imports the package.  Tolerance: ``SCORE_ATOL`` = 1e-9 absolute on a score expressed as
a fraction of its full score (the package's 0-100 divided by 100) wherever a rule is shared.

The two score different protocols: ours the Euro NCAP Flex-PLI test point (2014-2022), the package the 2026 aPLI
and upper legform.  So the table holds the package's rule at its own aPLI limits (``limits=apli``, compared with
our :func:`sliding_scale` given those limits) and at our Flex-PLI limits fed to it (``limits=flexpli``, compared
with :func:`euroncap_tibia_points` and :func:`euroncap_knee_points`).  Correspondence:

* :func:`sliding_scale` <-> ``Criteria.get_criteria_from_row`` (colour thresholds at the higher limit, the thirds
  of the scale and the lower limit) scored through the VRU sheet pipeline (``VruScore.COLOR_WEIGHTS``).
* the worst of the four tibia moments (our input convention) <-> the package's minimum over the criterion scores
  of a body region (``VruTestData.compute_vru_bodyregion_score``).
* :func:`euroncap_points` (tibia + knee halves) <-> the package's "Knee & Tibia" region score.

Shared, asserted to ``SCORE_ATOL``:

1. Full score below the higher limit and zero at or above the lower limit, for every criterion and limit set.
2. Inside the scale the package's 2026 score is a step of our linear fraction ``f``: ``0.25 * ceil(3 f)``
   (yellow 0.75 for ``f`` in (2/3, 1), orange 0.5 in (1/3, 2/3], brown 0.25 in (0, 1/3]), for every value farther
   than ``ROUNDING`` from a third of the scale; the two agree exactly where ``f`` is 0.75, 0.5 or 0.25.
3. Minimum rule: the package's region score of one test is the lowest step score of its criteria; with our
   tibia fraction from the worst gauge, ``min(step(f_tibia), step(f_mcl))`` reproduces it.

Expected differences, each asserted as such (ours is not edited to match; these are protocol differences):

a. Interpolation: ours is linear between the limits (2014-2022 protocol), the package's is the 2026 colour step
   (above); they differ by up to 0.25 of the full score (e.g. ``f`` = 11/12 scores 0.75 in the package).
b. At the higher limit: ours scores full (continuous scale), the package yellow (0.75): its colour bands are
   closed at their lower edge, ``hpl <= value < ...``.
c. Input rounding: the package rounds a value to 0.01 (of N m, mm, kN) half up before scoring; so 339.995 N m is
   at 340.00 N m and scores 0 there while ours keeps ``f`` = 0.005 / 58, and 281.995 N m is yellow there.  Its
   colour thresholds are rounded to 0.01 too: 301.33 N m (the third of 282-340 N m, 301.333.., rounded down) is
   orange in the package and in the yellow third of our scale.
d. Combining knee and tibia: ours adds 0.5 x the tibia fraction and 0.5 x the MCL fraction (a test point is worth
   1 point), the package takes the minimum of the two (a red MCL zeroes the region).
e. ACL/PCL: ours zeroes the knee half when the ACL or PCL reaches 10 mm; the aPLI has no cruciate criterion.
f. Several test points: the package scores the "Knee & Tibia" region of several lower-legform tests as the
   lowest score of all of them (its Lower Leg sheet is one seat, and ``compute_vru_bodyregion_score`` divides the
   sum of per-seat minima by the number of seats); ours has no grid rule (one test point).
g. Limits: the package's aPLI limits (tibia 275-320 N m, MCL 27-32 mm, femur 390-440 N m, upper legform sum of
   forces 5.0-6.0 kN) are not ours (Flex-PLI tibia 282-340 N m, MCL 19-22 mm); femur and upper legform have no
   counterpart here.
"""

from __future__ import annotations

import csv
import math
import os
from collections import defaultdict

import numpy as np
import pytest

from mjxleg import constants as C
from mjxleg.injury import criteria as K

DATA = os.path.join(os.path.dirname(__file__), "data", "euroncap_reference.csv")
REFERENCE = "euroncap-rating-2026 5.4.9"
SCORE_ATOL = 1e-9    # absolute, on a score as a fraction of its full score (shared rules)
ROUNDING = 0.01      # sheet units: the package rounds a value and its colour thresholds to 0.01, half up
STEP_ERROR = 0.25    # the largest difference between a colour step and the linear scale (half a band + 1/12)
TO_SI = {"N m": 1.0, "mm": 1e-3, "kN": 1e3}
FLEXPLI_SI = {"Bending moment, T1": (float(C.EURONCAP_FLEXPLI_TIBIA_HIGHER), float(C.EURONCAP_FLEXPLI_TIBIA_LOWER)),
              "MCL elongation": (float(C.EURONCAP_FLEXPLI_MCL_HIGHER), float(C.EURONCAP_FLEXPLI_MCL_LOWER))}


def _read():
    with open(DATA, newline="") as f:
        lines = f.read().splitlines()
    header = [ln for ln in lines if ln.startswith("#")]
    rows = list(csv.DictReader([ln for ln in lines if not ln.startswith("#")]))
    for r in rows:
        for k, v in r.items():
            if k not in ("kind", "case", "limits", "criterion", "unit", "point", "color") and v != "":
                r[k] = float(v)
    return header, rows


HEADER, ROWS = _read()
APLI = {r["criterion"]: (r["hpl"], r["lpl"]) for r in ROWS if r["kind"] == "limit"}   # sheet units
CRITERIA = [r for r in ROWS if r["kind"] == "criterion"]
REGIONS = defaultdict(list)
for _r in ROWS:
    if _r["kind"] == "region":
        REGIONS[_r["case"]].append(_r)


def ours(row) -> float:
    """Our fraction of the full score of a criterion row's value (SI)."""
    s = TO_SI[row["unit"]]
    v = row["value"] * s
    if row["limits"] == "flexpli":
        if row["criterion"] == "MCL elongation":
            return float(K.euroncap_knee_points(v, 0.0, 0.0)) / float(C.EURONCAP_FLEXPLI_KNEE_POINTS)
        return float(K.euroncap_tibia_points(v)) / float(C.EURONCAP_FLEXPLI_TIBIA_POINTS)
    return float(K.sliding_scale(v, row["hpl"] * s, row["lpl"] * s))


def step(f: float, below_hpl: bool) -> float:
    """The package's 2026 colour step as a function of our fraction ``f`` (module docstring, 2)."""
    return 1.0 if below_hpl else 0.25 * math.ceil(3.0 * f)


def category(row) -> str:
    v, r, h, lo = row["value"], row["value_rounded"], row["hpl"], row["lpl"]
    if r < h:
        return "below"
    if v <= h:
        return "at_hpl"          # on the higher limit, or rounded up onto it
    if v >= lo:
        return "above"
    if r >= lo:
        return "lpl_rounding"    # below the lower limit, rounded up onto it
    thirds = (h + (lo - h) / 3.0, h + 2.0 * (lo - h) / 3.0)
    return "near_third" if min(abs(v - t) for t in thirds) < ROUNDING else "interior"


def test_table_names_its_reference():
    """The provenance header names the package and version this test documents (``REFERENCE``)."""
    assert REFERENCE in HEADER[0]
    assert any("get_criteria_from_row" in ln for ln in HEADER) and any("Date:" in ln for ln in HEADER)
    assert len(CRITERIA) > 200 and len(REGIONS) > 10


def test_flexpli_rows_use_our_limits():
    """The ``limits=flexpli`` rows were made with our constants (sheet units converted to SI; exact)."""
    for r in CRITERIA:
        if r["limits"] == "flexpli":
            s = TO_SI[r["unit"]]
            assert (r["hpl"] * s, r["lpl"] * s) == pytest.approx(FLEXPLI_SI[r["criterion"]], abs=1e-15)


def test_apli_limits_differ_from_ours():
    """Expected difference g: the package's aPLI / upper legform limits are another protocol's."""
    lim = {r["criterion"]: (r["hpl"], r["lpl"], r["unit"]) for r in ROWS if r["kind"] == "limit"}
    for i in range(1, 5):
        assert lim[f"Bending moment, T{i}"] == (275.0, 320.0, "N m")
    for i in range(1, 4):
        assert lim[f"Bending moment, F{i}"] == (390.0, 440.0, "N m")
    assert lim["MCL elongation"] == (27.0, 32.0, "mm")
    assert lim["Sum of forces"] == (5.0, 6.0, "kN")
    assert (float(C.EURONCAP_FLEXPLI_TIBIA_HIGHER), float(C.EURONCAP_FLEXPLI_TIBIA_LOWER)) == (282.0, 340.0)
    assert (float(C.EURONCAP_FLEXPLI_MCL_HIGHER), float(C.EURONCAP_FLEXPLI_MCL_LOWER)) == pytest.approx(
        (19e-3, 22e-3), abs=1e-15)


def test_full_score_below_the_higher_limit_and_zero_from_the_lower_limit():
    """Shared 1, to SCORE_ATOL: below the higher limit both score full; at or above the lower limit both zero."""
    seen = defaultdict(int)
    for r in CRITERIA:
        c = category(r)
        if c in ("below", "above"):
            seen[c] += 1
            want = 1.0 if c == "below" else 0.0
            assert r["score"] / 100 == pytest.approx(want, abs=SCORE_ATOL), r["case"]
            assert ours(r) == pytest.approx(want, abs=SCORE_ATOL), r["case"]
    assert seen["below"] >= 30 and seen["above"] >= 30


def test_inside_the_scale_the_package_steps_our_linear_fraction():
    """Shared 2, to SCORE_ATOL: the package's score is ``0.25 ceil(3 f)`` of our fraction ``f`` off the thirds; it
    equals ``f`` where ``f`` is 0.75, 0.5 or 0.25.  Expected difference a: elsewhere it is up to STEP_ERROR away."""
    n, equal = 0, 0
    for r in CRITERIA:
        if category(r) != "interior":
            continue
        f, theirs = ours(r), r["score"] / 100
        assert 0.0 < f < 1.0
        assert theirs == pytest.approx(step(f, False), abs=SCORE_ATOL), (r["case"], f, theirs)
        assert abs(theirs - f) <= STEP_ERROR + SCORE_ATOL
        n += 1
        if min(abs(f - q) for q in (0.75, 0.5, 0.25)) < 1e-12:
            equal += 1
            assert theirs == pytest.approx(f, abs=SCORE_ATOL)
    assert n >= 6 * 10 and equal == 6 * 3   # 3 crossing points per criterion, 6 criteria
    # a: f = 11/12 on the Flex-PLI tibia scale (286.83 N m): ours 0.9167, the package 0.75
    r = next(r for r in CRITERIA if r["case"] == "flexpli/Bending moment, T1/11")
    assert r["value"] == pytest.approx(282 + 58 / 12, abs=1e-9)
    assert ours(r) == pytest.approx(11 / 12, abs=SCORE_ATOL) and r["score"] == 75.0


def test_near_a_third_the_package_rounds_its_thresholds():
    """Expected difference c (thresholds): within ROUNDING of a third of the scale the package may sit one colour
    step off ours; 301.33 N m on the Flex-PLI tibia scale is orange there, in our yellow third."""
    near = [r for r in CRITERIA if category(r) == "near_third"]
    assert len(near) >= 6 * 4
    for r in near:
        assert abs(r["score"] / 100 - step(ours(r), False)) <= 0.25 + SCORE_ATOL, r["case"]
    r = next(r for r in near if r["limits"] == "flexpli" and r["criterion"].startswith("Bending") and
             r["value"] == 301.33)
    assert r["thr_yellow_orange"] == 301.33 and r["color"] == "orange" and r["score"] == 50.0
    assert ours(r) > 2 / 3 and step(ours(r), False) == 0.75


def test_at_the_higher_limit_ours_is_full_and_the_package_yellow():
    """Expected difference b (and c, input rounding up onto the limit): ours 1, the package 0.75, to SCORE_ATOL."""
    rows = [r for r in CRITERIA if category(r) == "at_hpl"]
    assert {r["value"] for r in rows if r["limits"] == "flexpli"} >= {282.0, 281.995, 19.0, 18.995}
    for r in rows:
        assert ours(r) == pytest.approx(1.0, abs=SCORE_ATOL), r["case"]
        assert r["color"] == "yellow" and r["score"] / 100 == pytest.approx(0.75, abs=SCORE_ATOL), r["case"]


def test_just_below_the_lower_limit_the_package_rounds_to_it():
    """Expected difference c (input rounding): a value rounding up onto the lower limit scores 0 in the package;
    ours keeps the small fraction ``(lpl - value) / (lpl - hpl)``, to SCORE_ATOL."""
    rows = [r for r in CRITERIA if category(r) == "lpl_rounding"]
    assert {r["value"] for r in rows if r["limits"] == "flexpli"} >= {339.995, 339.996, 21.995, 21.996}
    for r in rows:
        want = (r["lpl"] - r["value"]) / (r["lpl"] - r["hpl"])
        assert 0.0 < want <= 0.005 / (r["lpl"] - r["hpl"]) + 1e-12
        assert ours(r) == pytest.approx(want, abs=SCORE_ATOL) and r["score"] == 0.0, r["case"]


def _point_fractions(p, limits: str) -> tuple[float, float]:
    """Our tibia fraction from the worst of the four gauges and our MCL fraction of one region row."""
    worst = max(p["t1"], p["t2"], p["t3"], p["t4"])
    if limits == "flexpli":
        return (float(K.euroncap_tibia_points(worst)) / float(C.EURONCAP_FLEXPLI_TIBIA_POINTS),
                float(K.euroncap_knee_points(p["mcl"] * 1e-3, 0.0, 0.0)) / float(C.EURONCAP_FLEXPLI_KNEE_POINTS))
    (th, tl), (mh, ml) = APLI["Bending moment, T1"], APLI["MCL elongation"]
    return float(K.sliding_scale(worst, th, tl)), float(K.sliding_scale(p["mcl"] * 1e-3, mh * 1e-3, ml * 1e-3))


def _min_rule(p, limits: str) -> float:
    """The package's minimum rule on our fractions: the lower colour step of the worst gauge and of MCL."""
    ft, fk = _point_fractions(p, limits)
    if limits == "flexpli":
        hpl_t, hpl_k = float(C.EURONCAP_FLEXPLI_TIBIA_HIGHER), float(C.EURONCAP_FLEXPLI_MCL_HIGHER) * 1e3
    else:
        hpl_t, hpl_k = APLI["Bending moment, T1"][0], APLI["MCL elongation"][0]
    worst = max(p["t1"], p["t2"], p["t3"], p["t4"])
    return min(step(ft, worst < hpl_t), step(fk, p["mcl"] < hpl_k))


@pytest.mark.parametrize("case", sorted(c for c, rows in REGIONS.items() if len(rows) == 1))
def test_one_test_point_minimum_rule(case):
    """Shared 3, to SCORE_ATOL: the package's Knee & Tibia score of one test is the lowest step score of MCL and
    the four tibia gauges, i.e. of MCL and our worst gauge.  Expected difference d: ours adds the halves."""
    (p,) = REGIONS[case]
    limits = p["limits"]
    theirs = p["score"] / 100
    assert theirs == pytest.approx(_min_rule(p, limits), abs=SCORE_ATOL)
    if limits != "flexpli":
        return
    ft, fk = _point_fractions(p, limits)
    our_point = float(K.euroncap_points(max(p["t1"], p["t2"], p["t3"], p["t4"]), p["mcl"] * 1e-3, 0.0, 0.0))
    assert our_point == pytest.approx(0.5 * ft + 0.5 * fk, abs=SCORE_ATOL)
    if case in ("flexpli/all_green", "flexpli/all_red"):
        assert our_point == pytest.approx(theirs, abs=SCORE_ATOL)          # shared: both ends agree
    if case in ("flexpli/one_gauge_red", "flexpli/gauge_at_lpl", "flexpli/mcl_red"):
        assert our_point == pytest.approx(0.5, abs=SCORE_ATOL) and theirs == 0.0   # d: sum of halves vs minimum


def test_cruciate_limit_has_no_counterpart():
    """Expected difference e: an ACL of 12 mm zeroes our knee half; the package (aPLI) has no ACL criterion, so the
    same test scores full there.  To SCORE_ATOL."""
    (p,) = REGIONS["flexpli/all_green"]
    assert p["score"] == 100.0
    worst = max(p["t1"], p["t2"], p["t3"], p["t4"])
    assert float(K.euroncap_points(worst, p["mcl"] * 1e-3, 12e-3, 0.0)) == pytest.approx(0.5, abs=SCORE_ATOL)


@pytest.mark.parametrize("case", sorted(c for c, rows in REGIONS.items() if len(rows) > 1))
def test_several_test_points_score_the_worst_of_them(case):
    """Expected difference f: the package's Knee & Tibia score of several tests is the lowest of their scores
    (not their mean), to SCORE_ATOL; ours scores one test point."""
    rows = REGIONS[case]
    limits = rows[0]["limits"]
    assert len({r["score"] for r in rows}) == 1
    per_point = [_min_rule(r, limits) for r in rows]
    assert rows[0]["score"] / 100 == pytest.approx(min(per_point), abs=SCORE_ATOL)
    if case.endswith("green_red"):
        assert np.mean(per_point) == pytest.approx(0.5, abs=SCORE_ATOL) and rows[0]["score"] == 0.0
