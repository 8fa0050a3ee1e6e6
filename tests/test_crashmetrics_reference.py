"""Legform sliding scale, CFC filter and g conversion of ``mjxleg`` against the ``crashmetrics`` package.

Reference: ``crashmetrics`` 0.6.0 (PyPI; MIT), evaluated by ``tests/data/make_crashmetrics_reference.py`` (in a
venv of its own) into ``tests/data/crashmetrics_reference.csv``; this test reads the table only and never imports
the package.  Tolerances: ``SCORE_ATOL`` = 1e-12 absolute on a sliding-scale fraction (the same formula in double
precision on both sides; the mm -> m conversion of ours adds ~1e-15); ``CFC_ATOL`` = 1e-4 absolute on a filtered
signal of amplitude ~1 (our filter runs in float32 JAX, the package in float64 numpy; as in ``tests/test_cfc.py``);
``G_RTOL`` = 1e-15 relative on a conversion to g.

Correspondence and what is shared (asserted to the tolerances):

* :func:`mjxleg.injury.criteria.sliding_scale` <-> ``crashmetrics.pedestrian.sliding_scale``: 1 at or below the
  higher limit, 0 at or above the lower limit, linear in between; and
  :func:`~mjxleg.injury.criteria.euroncap_tibia_points` / :func:`~mjxleg.injury.criteria.euroncap_knee_points`
  (ACL and PCL 0) <-> 0.5 x that scale at our Flex-PLI limits (282-340 N m, 19-22 mm).
* the worst of the tibia gauges (our input convention, a magnitude) <-> ``apli_point_score``'s largest magnitude
  of the gauges: our ``sliding_scale`` of ``max |T_i|`` at the package's aPLI limits (``LEGFORM_LIMITS``, read from
  the table) gives its tibia score, and likewise its MCL and femur scores.
* :func:`mjxleg.injury.metrics.cfc_filter` <-> ``crashmetrics.signals.cfc_filter`` (both SAE J211/1 Appendix C, the
  same 2-pole Butterworth coefficients run forward and backward), for a signal that is zero at both ends and the
  package's padding off (``pad_ms=0``).
* ``constants.G0`` <-> ``crashmetrics.signals.STANDARD_GRAVITY`` (9.80665 m/s^2) and ``to_g``: the EEVC WG17
  tibia limit ``EEVC_TIBIA_ACCEL_LIMIT`` is 150 g in both.
* cross-check of the two references: ``LEGFORM_LIMITS`` equals the aPLI / upper legform limits of
  ``euroncap-rating-2026`` 5.4.9 (``tests/data/euroncap_reference.csv``, sum of forces there in kN).

Expected differences, asserted as such:

a. Rounding: ``apli_point_score``'s default ``round_to=3`` rounds each score half up to 3 decimals; ours does not
   round (difference <= 5e-4; 2/3 is 0.667 there).
b. CFC start-up: the package starts each filter pass at steady state and, by default, pads the signal by 10 ms
   of odd reflection; ours starts both passes from zero.  On a signal with a constant offset the ends differ (by
   ~0.5 and ~1 of a unit offset) while the middle agrees to ``CFC_ATOL``.
c. Not shared: HIC and headform scoring, ``leg_colour``, the grid scoring (``apli_score``,
   ``upper_legform_score``: symmetry, worst adjacent point, mean over the grid) and the aPLI knee/tibia minimum:
   ours has no counterpart.  crashmetrics 0.6.0 (the newest release) has no Flex-PLI scoring function.
"""

from __future__ import annotations

import csv
import os
from collections import defaultdict

import numpy as np
import pytest

from mjxleg import constants as C
from mjxleg.injury import criteria as K
from mjxleg.injury import metrics as M

DATA_DIR = os.path.join(os.path.dirname(__file__), "data")
DATA = os.path.join(DATA_DIR, "crashmetrics_reference.csv")
REFERENCE = "crashmetrics 0.6.0"
SCORE_ATOL = 1e-12   # absolute, sliding-scale fraction (same formula, double precision)
CFC_ATOL = 1e-4      # absolute, filtered signal of amplitude ~1 (float32 JAX against float64 numpy)
G_RTOL = 1e-15       # relative, conversion to g (one division by the same constant)
ROUND3 = 5e-4        # half a unit of the 3rd decimal: the package's default rounding of a score
TEXT = ("kind", "case", "function")


def _read(path):
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    header = [ln for ln in lines if ln.startswith("#")]
    rows = list(csv.DictReader([ln for ln in lines if not ln.startswith("#")]))
    return header, rows


def _num(r, k):
    return float(r[k]) if r[k] != "" else None


HEADER, ROWS = _read(DATA)
BY_KIND = defaultdict(list)
for _r in ROWS:
    BY_KIND[_r["kind"]].append(_r)
LIMITS = {r["case"]: (_num(r, "higher"), _num(r, "lower")) for r in BY_KIND["limit"]}
CFC_CASES = defaultdict(list)
for _r in BY_KIND["cfc"]:
    CFC_CASES[_r["case"]].append(_r)


def test_table_names_its_reference():
    """The provenance header names the package and version this test documents (``REFERENCE``)."""
    assert REFERENCE in HEADER[0]
    assert any("sliding_scale" in ln for ln in HEADER) and any("Date:" in ln for ln in HEADER)
    assert {"limit", "sliding_scale", "apli_point", "cfc", "to_g"} <= set(BY_KIND)


def test_sliding_scale_matches():
    """Shared: our ``sliding_scale`` equals the package's on every grid point, to SCORE_ATOL."""
    rows = BY_KIND["sliding_scale"]
    assert len(rows) >= 7 * 20
    for r in rows:
        v, h, lo = _num(r, "value"), _num(r, "higher"), _num(r, "lower")
        assert float(K.sliding_scale(v, h, lo)) == pytest.approx(_num(r, "out"), abs=SCORE_ATOL), r["case"]
    outs = {_num(r, "out") for r in rows}
    assert 1.0 in outs and 0.0 in outs and len(outs) > 20   # both ends and the inside of the scales are covered


@pytest.mark.parametrize("scale", ["flexpli_tibia", "flexpli_mcl"])
def test_euroncap_flexpli_halves_are_half_the_scale(scale):
    """Shared: our Flex-PLI tibia and knee points (ACL, PCL 0; SI) are 0.5 x the package's sliding scale at our
    limits, to SCORE_ATOL."""
    rows = [r for r in BY_KIND["sliding_scale"] if r["case"].startswith(scale + "/")]
    assert len(rows) >= 20
    for r in rows:
        h, lo, v = _num(r, "higher"), _num(r, "lower"), _num(r, "value")
        if scale == "flexpli_tibia":
            assert (h, lo) == (float(C.EURONCAP_FLEXPLI_TIBIA_HIGHER), float(C.EURONCAP_FLEXPLI_TIBIA_LOWER))
            got = float(K.euroncap_tibia_points(v))
            half = float(C.EURONCAP_FLEXPLI_TIBIA_POINTS)
        else:
            assert (h * 1e-3, lo * 1e-3) == pytest.approx(
                (float(C.EURONCAP_FLEXPLI_MCL_HIGHER), float(C.EURONCAP_FLEXPLI_MCL_LOWER)), abs=1e-15)
            got = float(K.euroncap_knee_points(v * 1e-3, 0.0, 0.0))
            half = float(C.EURONCAP_FLEXPLI_KNEE_POINTS)
        assert half == 0.5
        assert got == pytest.approx(half * _num(r, "out"), abs=SCORE_ATOL), r["case"]


def _apli_ours(r):
    """Our sliding scale at the package's aPLI limits: tibia from the largest gauge magnitude, MCL in m."""
    worst = max(abs(_num(r, f"t{i}")) for i in range(1, 5))
    th, tl = LIMITS["apli_tibia_moment"]
    mh, ml = LIMITS["apli_mcl_elongation"]
    fh, fl = LIMITS["apli_femur_moment"]
    return (float(K.sliding_scale(worst, th, tl)), float(K.sliding_scale(_num(r, "mcl") * 1e-3, mh * 1e-3, ml * 1e-3)),
            float(K.sliding_scale(_num(r, "femur"), fh, fl)))


def test_apli_point_scores_unrounded():
    """Shared: the package's unrounded aPLI tibia (worst gauge magnitude), MCL and femur scores are our sliding
    scale at its limits, to SCORE_ATOL; its knee/tibia score is the lower of tibia and MCL."""
    rows = [r for r in BY_KIND["apli_point"] if r["round_to"] == ""]
    assert len(rows) >= 10
    for r in rows:
        tibia, mcl, femur = _apli_ours(r)
        assert tibia == pytest.approx(_num(r, "out_tibia"), abs=SCORE_ATOL), r["case"]
        assert mcl == pytest.approx(_num(r, "out_mcl"), abs=SCORE_ATOL), r["case"]
        assert femur == pytest.approx(_num(r, "out_femur"), abs=SCORE_ATOL), r["case"]
        assert min(tibia, mcl) == pytest.approx(_num(r, "out_knee_tibia"), abs=SCORE_ATOL), r["case"]


def test_apli_point_scores_rounded_to_three_decimals():
    """Expected difference a: with the package's default ``round_to=3`` its scores are ours rounded half up to 3
    decimals (within ROUND3), e.g. 2/3 is 0.667."""
    rows = [r for r in BY_KIND["apli_point"] if r["round_to"] == "3.0"]
    assert len(rows) >= 10
    for r in rows:
        for ours, key in zip(_apli_ours(r), ("out_tibia", "out_mcl", "out_femur")):
            assert abs(ours - _num(r, key)) <= ROUND3 + SCORE_ATOL, (r["case"], key)
    r = next(r for r in rows if r["case"] == "thirds/3")
    assert _num(r, "out_tibia") == 0.667 and _apli_ours(r)[0] == pytest.approx(2 / 3, abs=SCORE_ATOL)


def test_legform_limits_match_euroncap_rating():
    """Cross-check of the two references: crashmetrics' aPLI / upper legform limits equal euroncap-rating-2026's
    (its sum of forces in kN), exactly."""
    _, rows = _read(os.path.join(DATA_DIR, "euroncap_reference.csv"))
    enc = {r["criterion"]: (float(r["hpl"]), float(r["lpl"])) for r in rows if r["kind"] == "limit"}
    assert LIMITS["apli_tibia_moment"] == enc["Bending moment, T1"]
    assert LIMITS["apli_femur_moment"] == enc["Bending moment, F1"]
    assert LIMITS["apli_mcl_elongation"] == enc["MCL elongation"]
    assert LIMITS["upper_legform_sum_of_forces"] == tuple(1e3 * v for v in enc["Sum of forces"])


def _cfc_case(case):
    rows = CFC_CASES[case]
    assert [int(float(r["i"])) for r in rows] == list(range(len(rows)))
    x = np.array([float(r["x"]) for r in rows])
    ref = np.array([float(r["out"]) for r in rows])
    cfc, dt, pad = _num(rows[0], "cfc"), _num(rows[0], "dt"), _num(rows[0], "pad_ms")
    ours = np.asarray(M.cfc_filter(x, cfc, dt), dtype=float)
    return x, ref, ours, pad


@pytest.mark.parametrize("case", sorted(c for c in CFC_CASES if c.startswith("pulse/")))
def test_cfc_filter_matches_unpadded(case):
    """Shared: for a signal zero at both ends and no padding, our CFC filter equals the package's, to CFC_ATOL."""
    x, ref, ours, pad = _cfc_case(case)
    assert pad == 0.0 and x[0] == 0.0 and x[-1] == 0.0 and len(x) == 600
    assert np.abs(ref).max() > 0.5                  # the pulse passes (no class removes it)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=CFC_ATOL)


def test_cfc_filter_start_up_differs_on_an_offset():
    """Expected difference b: on a signal with a constant offset 1 (the package's default 10 ms padding), the
    middle agrees to CFC_ATOL and the ends do not (ours starts each pass from zero)."""
    x, ref, ours, pad = _cfc_case("offset_padded/cfc180")
    assert pad == 10.0 and x[0] == 1.0 and x[-1] == 1.0
    assert ref[0] == pytest.approx(1.0, abs=CFC_ATOL) and ref[-1] == pytest.approx(1.0, abs=CFC_ATOL)
    middle = slice(150, 450)        # 15 ms from each end: ours' start-up has died out (J211 CFC 180)
    np.testing.assert_allclose(ours[middle], ref[middle], rtol=0, atol=CFC_ATOL)
    assert abs(ours[0] - ref[0]) > 0.1 and abs(ours[-1] - ref[-1]) > 0.1


def test_standard_gravity_and_the_eevc_tibia_limit():
    """Shared: our G0 is the package's STANDARD_GRAVITY, and its ``to_g`` is our value / G0 (G_RTOL); the EEVC
    WG17 tibia acceleration limit is 150 g in both."""
    rows = {r["case"]: r for r in BY_KIND["to_g"]}
    g0 = float(C.G0)
    assert _num(rows["STANDARD_GRAVITY"], "out") == g0
    conv = [r for c, r in rows.items() if c.startswith("to_g/")]
    assert len(conv) >= 4
    for r in conv:
        assert _num(r, "value") / g0 == pytest.approx(_num(r, "out"), rel=G_RTOL, abs=0.0)
    eevc = next(r for r in conv if _num(r, "value") == float(C.EEVC_TIBIA_ACCEL_LIMIT))
    assert _num(eevc, "out") == pytest.approx(150.0, rel=G_RTOL)
    assert float(C.EEVC_TIBIA_ACCEL_LIMIT) / g0 == pytest.approx(_num(eevc, "out"), rel=G_RTOL)
