"""``mjxleg.constants``: every number has a unit and a source; seed values are transcribed right."""

from __future__ import annotations

import math

import pytest

from mjxleg import constants as C

EXACT = 1e-12      # transcribed decimal constants: compare (double precision) to this absolute tolerance


def test_table_is_not_empty_and_names_unique():
    rows = C.table()
    assert len(rows) > 40
    names = [r[0] for r in rows]
    assert len(names) == len(set(names))


def test_table_covers_scalar_tuple_and_mapping_constants():
    names = {r[0] for r in C.table()}
    for expected in ("G0", "LIG_STIFFNESS", "CONDYLE_STIFFNESS", "IMPACT_SPEED",
                     "LIG_REST_LENGTH_SEED002[ACL]", "LIG_REST_LENGTH_SEED002[PMCL]",
                     "THIGH_RADIUS[0]", "SHANK_RADIUS[4]"):
        assert expected in names, expected


@pytest.mark.parametrize("row", C.table(), ids=lambda r: r[0])
def test_every_constant_has_unit_and_source(row):
    name, value, unit, source = row
    assert isinstance(unit, str) and unit.strip(), f"{name} has no unit"
    assert isinstance(source, str) and source.strip(), f"{name} has no source"
    assert isinstance(value, float) and math.isfinite(value), f"{name} = {value!r}"


@pytest.mark.parametrize("obj", list(C.ANTHROPOMETRIES.values()) + list(C.FRONTENDS.values()),
                         ids=lambda o: o.name)
def test_anthropometries_and_frontends_have_a_source(obj):
    assert obj.source.strip()


def test_knee_heights_seed004():
    # seed 004 Sec. 1: knee height of the 50th percentile adult male, US 493 mm, Chinese 442 mm
    assert abs(C.US50M.knee_height - 0.493) < EXACT
    assert abs(C.CN50M.knee_height - 0.442) < EXACT
    assert C.ANTHROPOMETRIES["us50m"] is C.US50M
    assert C.ANTHROPOMETRIES["cn50m"] is C.CN50M


@pytest.mark.parametrize("anthro", [C.US50M, C.CN50M], ids=lambda a: a.name)
def test_deleva_mass_fractions(anthro):
    # de Leva 1996 Table 4 (male): thigh 14.16 %, shank 4.33 % of body mass
    assert abs(anthro.thigh_mass / anthro.body_mass - 0.1416) < EXACT
    assert abs(anthro.shank_mass / anthro.body_mass - 0.0433) < EXACT


def test_deleva_masses_us50m_hand():
    # 0.1416 * 73 kg = 10.3368 kg ; 0.0433 * 73 kg = 3.1609 kg
    assert abs(C.US50M.thigh_mass - 10.3368) < 1e-9
    assert abs(C.US50M.shank_mass - 3.1609) < 1e-9


@pytest.mark.parametrize("shape, ble", [("shape0", 0.609), ("shape1", 0.664), ("shape2", 0.754),
                                        ("shape3", 0.869)])
def test_frontend_ble_heights_seed004(shape, ble):
    # seed 004 Sec. 4.2: BLE heights 609, 664, 754 and 869 mm
    assert abs(C.FRONTENDS[shape].ble_height - ble) < EXACT


def test_ble_heights_increase_with_shape():
    heights = [C.FRONTENDS[f"shape{i}"].ble_height for i in range(4)]
    assert heights == sorted(heights)


def test_seed002_table1_lengths():
    # seed 002 Table 1: untensed lengths ACL 25, PCL 35, LCL 55, AMCL 65, PMCL 65 mm
    expected = {"ACL": 0.025, "PCL": 0.035, "LCL": 0.055, "AMCL": 0.065, "PMCL": 0.065}
    assert set(C.LIG_REST_LENGTH_SEED002) == set(expected)
    for name, length in expected.items():
        assert abs(float(C.LIG_REST_LENGTH_SEED002[name]) - length) < EXACT
