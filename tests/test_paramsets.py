"""Named parameter sets (``mjxleg.model.paramsets``): selection, scopes, provenance, clear errors.

References: the checked-in file ``mjxleg/data/paramsets/seed004_fullbody.json`` (written by
``mjxleg run seed004_fit``) and ``mjxleg.constants`` for the ``assumed`` set; the fit's own record
(columns, reference digest) against what the study reads today.
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

import mjxleg
from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model import data, paramsets
from mjxleg.model.params import FIELDS, RANGES, default_params
from mjxleg.studies import seed004_fit

CALIBRATED = paramsets.load(paramsets.DEFAULT)
HUMAN = paramsets.load(seed004_fit.HUMAN_SET)


def test_names_list_every_set():
    assert paramsets.names()[0] == paramsets.ASSUMED
    assert paramsets.DEFAULT in paramsets.names() and seed004_fit.HUMAN_SET in paramsets.names()


def test_the_car_set_cites_the_human_set_and_holds_no_human_entry():
    """The human is fitted to the human's references, the car to the car's (issue 34): the default set holds the
    car's inputs only and cites the component-fitted human, whose entries are all human."""
    assert CALIBRATED.human_set == seed004_fit.HUMAN_SET
    assert all(e.scope == "seed004_frontend" for e in CALIBRATED.entries)
    assert HUMAN.entries and all(e.scope == "human" for e in HUMAN.entries) and HUMAN.human_set is None
    assert "Ivarsson" in HUMAN.provenance["reference"]
    p = default_params("shape1")
    for e in HUMAN.entries + CALIBRATED.entries:
        np.testing.assert_allclose(float(getattr(p, e.name)), e.value, rtol=1e-6, err_msg=e.name)


def test_the_human_is_off_its_bounds_and_inside_its_sourced_range_and_the_car_records_its_bound():
    """Reference: the 2 % (in log) margin of the issue's standard (``lsq.BOUND_LOG_MARGIN``); the sourced EI range
    of the study components (cortical E and area).  A car input on its bound is a finding the set must record
    (``provenance["on_bound"]``), not hide: today the BLE scale (the car cannot be softer than x0.1 of its
    curve, docs/calibration.md)."""
    from mjxleg.calibration.lsq import BOUND_LOG_MARGIN
    from mjxleg.studies import components

    def near(e):
        return min(np.log(e.value / e.lower), np.log(e.upper / e.value)) < BOUND_LOG_MARGIN

    assert not any(near(e) for e in HUMAN.entries)
    assert sorted(e.name for e in CALIBRATED.entries if near(e)) == sorted(CALIBRATED.provenance["on_bound"])
    lo, hi = components.ei_sourced_range()
    bone = {e.name: e.value for e in HUMAN.entries}["bone_stiffness_scale"]
    assert lo <= bone <= hi


def test_a_car_set_with_a_human_entry_of_its_own_is_refused():
    text = CALIBRATED.to_json().replace('"scope": "seed004_frontend"', '"scope": "human"', 1)
    with pytest.raises(ParamError, match="must hold no human entry"):
        paramsets.from_json(text)


def test_assumed_set_is_the_constants():
    p = default_params("shape1", paramsets.ASSUMED)
    for name in ("bumper_stiffness_scale", "ble_stiffness_scale", "lbs_stiffness_scale", "bone_stiffness_scale"):
        assert float(getattr(p, name)) == 1.0, name   # the scales' definition: 1
    np.testing.assert_allclose(float(p.frontend_damping), float(C.FRONTEND_DAMPING))
    np.testing.assert_allclose(float(p.lig_rupture_strain), float(C.LIG_RUPTURE_STRAIN))
    for e in CALIBRATED.entries + HUMAN.entries:   # each fit records the assumed value it started from
        np.testing.assert_allclose(float(getattr(p, e.name)), e.start, rtol=1e-6, err_msg=e.name)


def test_default_is_the_calibrated_set():
    p = default_params("shape2")
    for e in CALIBRATED.entries:
        np.testing.assert_allclose(float(getattr(p, e.name)), e.value, rtol=1e-6, err_msg=e.name)
    assert mjxleg.Scenario().param_set == paramsets.DEFAULT


def test_human_scope_leaves_the_front_end_alone():
    p = default_params("shape1", scopes=("human",))
    human = {e.name for e in HUMAN.entries}
    assert human, "the human set has no entry"
    for e in CALIBRATED.entries + HUMAN.entries:
        want = e.value if e.name in human else float(getattr(default_params("shape1", paramsets.ASSUMED), e.name))
        np.testing.assert_allclose(float(getattr(p, e.name)), want, rtol=1e-6, err_msg=e.name)


def test_calibrated_entries_are_recorded_and_inside_their_bounds():
    names = [e.name for e in CALIBRATED.entries]
    assert names == list(seed004_fit.FREE)
    for e in CALIBRATED.entries:
        assert e.name in FIELDS and e.scope in paramsets.SCOPES
        assert e.lower <= e.value <= e.upper, e
        lo, hi = RANGES[e.name][:2]
        assert lo <= e.lower < e.upper <= hi
        assert e.unit == RANGES[e.name][2]
        assert "seed 004" in e.source
    prov = CALIBRATED.provenance
    for key in ("reference", "columns", "loss", "starts", "n_simulations", "wall_s", "git_revision", "cases"):
        assert key in prov, key
    assert prov["quick"] is False, "the checked-in set comes from a quick (test) run"


def test_recorded_fit_matches_what_the_study_reads_today():
    """The set names the fit's columns and the digest of the table it read; both must still hold, or the
    checked-in set is stale and ``mjxleg run seed004_fit`` must be rerun."""
    prov = CALIBRATED.provenance
    assert tuple(prov["columns"]) == seed004_fit.FIT_COLUMNS
    assert tuple(prov["cases"]) == seed004_fit.FIT_SHAPES
    digest = hashlib.sha256(data.path("seed004_tables_A1_A2.csv").read_bytes()).hexdigest()
    assert prov["reference_sha256"] == digest


def test_json_round_trip():
    again = paramsets.from_json(CALIBRATED.to_json())
    assert again == dataclasses.replace(CALIBRATED, provenance=again.provenance)
    assert again.provenance == CALIBRATED.provenance


def test_unknown_set_names_the_known_ones():
    with pytest.raises(ParamError, match=r"param_set must be one of .*assumed.*seed004_fullbody"):
        default_params("shape1", "nope")
    with pytest.raises(ParamError, match="param_set must be one of"):
        mjxleg.Scenario(param_set="nope")


def test_bad_scope_is_refused():
    with pytest.raises(ParamError, match="scopes must be a subset"):
        default_params("shape1", scopes=("car",))


def test_bad_scope_in_a_file_is_refused():
    text = HUMAN.to_json().replace('"scope": "human"', '"scope": "everywhere"')
    with pytest.raises(ParamError, match="scope 'everywhere'"):
        paramsets.from_json(text)


def test_git_revision_is_this_checkouts():
    """The revision a fit or sweep records (``store.git_revision``) is ``git rev-parse HEAD`` of the checkout
    mjxleg runs from.  Reference: git itself.  (It read the wrong folder after the package moved into
    subpackages, and recorded None.)"""
    import pathlib
    import subprocess

    from mjxleg.sweeps import store

    top = pathlib.Path(store.__file__).resolve().parents[2]
    head = subprocess.run(["git", "-C", str(top), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0 or not (top / ".git").exists():
        pytest.skip("mjxleg does not run from a git checkout here")
    rev, dirty = store.git_revision()
    assert rev == head.stdout.strip()
    assert isinstance(dirty, bool)
