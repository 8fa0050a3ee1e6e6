"""``mjxleg.model.anatomy``: frame mapping, seed-002 ligament lengths and anatomical sides."""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from mjxleg import constants as C
from mjxleg.model import anatomy as A
from mjxleg.model import data

LENGTH_ATOL = 1e-9     # m, initial ligament lengths (double precision)
SCALE_RTOL = 1e-12     # relative, scaled published slack lengths

# seed 002 Table 1: untensed lengths (m)
TABLE1 = {"ACL": 0.025, "PCL": 0.035, "LCL": 0.055, "AMCL": 0.065, "PMCL": 0.065}
PRESTRAIN = 0.05       # seed 002: initial elongation 5 % of the untensed length

ANTHROS = [C.US50M, C.CN50M]
SETS = ["wittek2000", "lenhart2015", "vivaplus"]


def idx(geom, name):
    return geom.names.index(name)


# ---------------------------------------------------------------------------
# frames
# ---------------------------------------------------------------------------

def test_osim_to_knee_hand_case():
    # OpenSim right knee (x ant., y sup., z lat.) -> left knee (x med., y ant., z sup.): (x,y,z) -> (-z,x,y)
    # (1, 2, 3) -> (-3, 1, 2)
    np.testing.assert_array_equal(A.osim_to_knee(np.array([1.0, 2.0, 3.0])), [-3.0, 1.0, 2.0])


def test_osim_to_knee_axes_and_batch():
    pts = np.array([[1.0, 0.0, 0.0],     # anterior          -> +y
                    [0.0, 1.0, 0.0],     # superior          -> +z
                    [0.0, 0.0, 1.0],     # lateral (right)   -> -x (lateral of the left knee)
                    [0.0, 0.0, -0.02]])  # 20 mm medial      -> +0.02 x (medial)
    expected = np.array([[0.0, 1.0, 0.0],
                         [0.0, 0.0, 1.0],
                         [-1.0, 0.0, 0.0],
                         [0.02, 0.0, 0.0]])
    np.testing.assert_array_equal(A.osim_to_knee(pts), expected)


def test_osim_to_knee_is_a_mirror():
    # right knee -> left knee: the linear map has determinant -1 and keeps lengths
    m = A.osim_to_knee(np.eye(3)).T       # columns are the images of the unit vectors
    np.testing.assert_allclose(np.linalg.det(m), -1.0)
    np.testing.assert_allclose(m.T @ m, np.eye(3))


def test_scale_factor_hand():
    # US50M: 0.4222 / 0.37418 = 1.1283339569...
    assert abs(A.scale_factor(C.US50M) - 0.4222 / 0.37418) < 1e-12
    # CN50M: thigh 0.4222 * 1713 / 1741 = 0.415410... (stature ratio) ; / 0.37418 = 1.110188...
    assert abs(A.scale_factor(C.CN50M) - 0.4222 * 1.713 / 1.741 / 0.37418) < 1e-12


# ---------------------------------------------------------------------------
# wittek2000 (seed 002)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("anthro", ANTHROS, ids=lambda a: a.name)
def test_wittek_initial_lengths_are_105_percent_of_table1(anthro):
    g = A.ligament_geometry(anthro, "wittek2000")
    for name, l_untensed in TABLE1.items():
        i = idx(g, name)
        length = np.linalg.norm(g.femur[i] - g.tibia[i])
        # e.g. ACL: 1.05 * 25 mm = 26.25 mm ; LCL: 1.05 * 55 mm = 57.75 mm
        assert abs(length - (1 + PRESTRAIN) * l_untensed) < LENGTH_ATOL, name
        assert abs(g.rest_length[i] - l_untensed) < LENGTH_ATOL, name


def test_wittek_hand_values_us50m():
    g = A.ligament_geometry(C.US50M, "wittek2000")
    lengths = np.linalg.norm(g.femur - g.tibia, axis=1)
    expected = {"ACL": 0.02625, "PCL": 0.03675, "LCL": 0.05775, "AMCL": 0.06825, "PMCL": 0.06825}
    for name, val in expected.items():
        assert abs(lengths[idx(g, name)] - val) < LENGTH_ATOL, name
    np.testing.assert_allclose(g.stiffness, 1e4)          # 1000 N per 10 % strain


@pytest.mark.parametrize("anthro", ANTHROS, ids=lambda a: a.name)
def test_wittek_keeps_published_attachment_lines(anthro):
    # Sites are slid along the published (Lenhart) line: same midpoint, same direction.
    w = A.ligament_geometry(anthro, "wittek2000")
    p = A.ligament_geometry(anthro, "lenhart2015")
    assert w.names == p.names
    np.testing.assert_allclose(0.5 * (w.femur + w.tibia), 0.5 * (p.femur + p.tibia), atol=1e-12)
    uw = (w.femur - w.tibia) / np.linalg.norm(w.femur - w.tibia, axis=1)[:, None]
    up = (p.femur - p.tibia) / np.linalg.norm(p.femur - p.tibia, axis=1)[:, None]
    np.testing.assert_allclose(uw, up, atol=1e-12)
    np.testing.assert_allclose(w.anatomical_length, np.linalg.norm(p.femur - p.tibia, axis=1), rtol=1e-12)


def test_wittek_capsule_prestrained_5_percent():
    g = A.ligament_geometry(C.US50M, "wittek2000")
    for name in ("CAP1", "CAP2", "CAP3", "CAP4"):
        i = idx(g, name)
        length = np.linalg.norm(g.femur[i] - g.tibia[i])
        assert abs(length - (1 + PRESTRAIN) * g.rest_length[i]) < LENGTH_ATOL, name


# ---------------------------------------------------------------------------
# vivaplus (VIVA+ on Lenhart's lines)
# ---------------------------------------------------------------------------

# VIVA+ (shared/sources.md), written out by hand: length (m), pretension, last slope of the curve (N/mm)
VIVAPLUS = {"ACL": (0.0329, 0.049, (2500 - 1009) / (15 - 6.18)), "PCL": (0.035, 0.030, (2500 - 1140) / 5 + 225 / 5),
            "LCL": (0.0613, 0.030, (1000 - 471) / (15 - 6.91)), "AMCL": (0.0875, 0.033, (1500 - 449) / (15 - 6.23))}


@pytest.mark.parametrize("anthro", ANTHROS, ids=lambda a: a.name)
def test_vivaplus_lengths_pretension_and_stiffness(anthro):
    """The four VIVA+ ligaments: rest length as reported, initial length (1 + pretension) x it, on Lenhart's line
    (same midpoint and direction), N per unit strain = the curve's last slope x length (to 0.1 N/mm of
    rounding); the other bundles are Lenhart's."""
    v = A.ligament_geometry(anthro, "vivaplus")
    p = A.ligament_geometry(anthro, "lenhart2015")
    for name, (length, pre, slope) in VIVAPLUS.items():
        i = idx(v, name)
        assert abs(v.rest_length[i] - length) < LENGTH_ATOL, name
        assert abs(np.linalg.norm(v.femur[i] - v.tibia[i]) - (1 + pre) * length) < LENGTH_ATOL, name
        np.testing.assert_allclose(0.5 * (v.femur[i] + v.tibia[i]), 0.5 * (p.femur[i] + p.tibia[i]), atol=1e-12)
        assert v.stiffness[i] / 1e3 / length == pytest.approx(slope, abs=0.1), name
    for name in ("PMCL", "CAP1", "CAP2", "CAP3", "CAP4"):
        i = idx(v, name)
        assert v.rest_length[i] == p.rest_length[i] and v.stiffness[i] == p.stiffness[i], name
        np.testing.assert_array_equal(v.femur[i], p.femur[i])


# ---------------------------------------------------------------------------
# anatomical sides (both parameter sets, both anthropometries)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("anthro", ANTHROS, ids=lambda a: a.name)
@pytest.mark.parametrize("pset", SETS)
def test_collateral_ligament_sides(anthro, pset):
    g = A.ligament_geometry(anthro, pset)
    for name in ("AMCL", "PMCL"):                  # medial: +x
        i = idx(g, name)
        assert g.femur[i, 0] > 0 and g.tibia[i, 0] > 0, (name, g.femur[i], g.tibia[i])
    i = idx(g, "LCL")                              # lateral: -x
    assert g.femur[i, 0] < 0 and g.tibia[i, 0] < 0, (g.femur[i], g.tibia[i])


@pytest.mark.parametrize("anthro", ANTHROS, ids=lambda a: a.name)
@pytest.mark.parametrize("pset", SETS)
def test_cruciate_ligament_directions(anthro, pset):
    g = A.ligament_geometry(anthro, pset)
    acl, pcl = idx(g, "ACL"), idx(g, "PCL")
    assert g.tibia[acl, 1] > g.femur[acl, 1], "ACL tibial site must be anterior (+y) of its femoral site"
    assert g.tibia[pcl, 1] < g.femur[pcl, 1], "PCL tibial site must be posterior (-y) of its femoral site"
    # tibial sites lie below the femoral sites (+z superior)
    for name in TABLE1:
        i = idx(g, name)
        assert g.tibia[i, 2] < g.femur[i, 2], name


# ---------------------------------------------------------------------------
# lenhart2015
# ---------------------------------------------------------------------------

# mjxleg ligament -> Lenhart bundle-name patterns
BUNDLES = {
    "ACL": r"ACL(am|pl)\d+", "PCL": r"PCL(al|pm)\d+", "LCL": r"LCL\d+", "AMCL": r"MCLs\d+",
    "PMCL": r"MCLp\d+", "CAP1": r"pCAP1", "CAP2": r"pCAP2", "CAP3": r"pCAP7", "CAP4": r"pCAP8",
}
BUNDLE_COUNT = {"ACL": 12, "PCL": 10, "LCL": 4, "AMCL": 6, "PMCL": 5, "CAP1": 1, "CAP2": 1, "CAP3": 1, "CAP4": 1}


def _csv_rows():
    with open(data.path(A.LENHART_CSV), newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("anthro", ANTHROS, ids=lambda a: a.name)
def test_lenhart_rest_lengths_are_scaled_slack_lengths(anthro):
    rows = _csv_rows()
    s = A.scale_factor(anthro)
    g = A.ligament_geometry(anthro, "lenhart2015")
    for name, pattern in BUNDLES.items():
        sel = [r for r in rows if re.fullmatch(pattern, r["name"])]
        assert len(sel) == BUNDLE_COUNT[name], name
        slack = np.mean([float(r["slack_length_m"]) for r in sel])
        stiff = sum(float(r["linear_stiffness_N_per_strain"]) for r in sel)
        np.testing.assert_allclose(g.rest_length[idx(g, name)], slack * s, rtol=SCALE_RTOL, err_msg=name)
        np.testing.assert_allclose(g.stiffness[idx(g, name)], stiff, rtol=SCALE_RTOL, err_msg=name)


def test_lenhart_lcl_hand_case():
    # LCL = mean slack length of bundles LCL1..LCL4 times scale_factor(US50M) = 0.4222 / 0.37418
    rows = {r["name"]: r for r in _csv_rows()}
    slack = sum(float(rows[f"LCL{k}"]["slack_length_m"]) for k in range(1, 5)) / 4.0
    g = A.ligament_geometry(C.US50M, "lenhart2015")
    np.testing.assert_allclose(g.rest_length[idx(g, "LCL")], slack * 0.4222 / 0.37418, rtol=SCALE_RTOL)


def test_unknown_ligament_set():
    with pytest.raises(ValueError,
                       match=r"ligament_set must be one of \('wittek2000', 'lenhart2015', 'vivaplus'\), got 'woo1997'"):
        A.ligament_geometry(C.US50M, "woo1997")
