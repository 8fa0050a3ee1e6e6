"""Bad input to the public API raises ``ParamError`` naming the field and the allowed range,
before anything is compiled or simulated."""

from __future__ import annotations

import pytest

import mjxleg
import mjxleg.cli
import mjxleg.rollout
import mjxleg.studies
from mjxleg import ParamError, Scenario

US_HIP_M = "0.915"   # US 50th male hip height, 0.4930 + 0.4222 = 0.9152 m


@pytest.fixture(autouse=True)
def nothing_compiled(monkeypatch, programs):
    """Every test here must fail before a rollout is built, traced or run."""

    def _refuse(*args, **kw):
        raise AssertionError("compiled_rollout was called: bad input reached the simulation")

    monkeypatch.setattr(mjxleg.rollout, "compiled_rollout", _refuse)
    with programs() as n:
        yield
    assert n.programs == 0


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------

def test_simulate_negative_butt_mass():
    with pytest.raises(ParamError) as e:
        mjxleg.simulate(Scenario(), butt_mass=-1.0)
    msg = str(e.value)
    assert "butt_mass" in msg and "[0, 60] kg" in msg


def test_simulate_nan_speed():
    with pytest.raises(ParamError) as e:
        mjxleg.simulate(Scenario(), speed=float("nan"))
    msg = str(e.value)
    assert "speed" in msg and "finite" in msg and "(0, 16.6667] m/s" in msg


def test_simulate_unknown_parameter():
    with pytest.raises(ParamError) as e:
        mjxleg.simulate(Scenario(), not_a_param=1)
    msg = str(e.value)
    assert "not_a_param" in msg and "butt_mass" in msg   # names the bad key and lists the known ones


def test_simulate_bumper_above_hip():
    with pytest.raises(ParamError) as e:
        mjxleg.simulate(Scenario(), bumper_height=1.2)
    msg = str(e.value)
    assert "bumper_height" in msg and "hip" in msg
    assert f"[0.05, {US_HIP_M}" in msg   # the upper bound is the US 50th hip, not RANGES' 1.5 m


def test_simulate_unknown_parameter_in_params_mapping():
    with pytest.raises(ParamError, match="bogus"):
        mjxleg.simulate(Scenario(), params={"bogus": 1.0})


def test_simulate_params_of_wrong_type():
    with pytest.raises(ParamError, match="params must be"):
        mjxleg.simulate(Scenario(), params=3)


def test_simulate_non_numeric_value():
    with pytest.raises(ParamError, match="butt_mass"):
        mjxleg.simulate(Scenario(), butt_mass="heavy")


# ---------------------------------------------------------------------------
# sweep
# ---------------------------------------------------------------------------

def test_sweep_out_of_range_row():
    with pytest.raises(ParamError) as e:
        mjxleg.sweep(Scenario(), {"butt_mass": [0, -2]})
    msg = str(e.value)
    assert "butt_mass" in msg and "-2" in msg and "[0, 60] kg" in msg


def test_sweep_empty_grid():
    with pytest.raises(ParamError, match="empty"):
        mjxleg.sweep(Scenario(), {})


def test_sweep_empty_column():
    with pytest.raises(ParamError, match="empty"):
        mjxleg.sweep(Scenario(), {"butt_mass": []})


def test_sweep_length_mismatch():
    with pytest.raises(ParamError) as e:
        mjxleg.sweep(Scenario(), {"butt_mass": [1, 2], "speed": [10.0]})
    msg = str(e.value)
    assert "length" in msg and "butt_mass" in msg and "speed" in msg


def test_sweep_unknown_column():
    with pytest.raises(ParamError) as e:
        mjxleg.sweep(Scenario(), {"bogus": [1]})
    msg = str(e.value)
    assert "bogus" in msg and "butt_mass" in msg


def test_sweep_curve_column_is_not_a_grid_parameter():
    with pytest.raises(ParamError, match="bumper_curve"):
        mjxleg.sweep(Scenario(), {"bumper_curve": [1.0]})


def test_sweep_chunk_size_zero():
    with pytest.raises(ParamError) as e:
        mjxleg.sweep(Scenario(), {"butt_mass": [1]}, chunk_size=0)
    msg = str(e.value)
    assert "chunk_size" in msg and ">= 1" in msg


def test_sweep_non_numeric_column_names_the_field():
    try:
        mjxleg.sweep(Scenario(), {"butt_mass": ["heavy"]})
    except ParamError as e:
        assert "butt_mass" in str(e)
        return
    raise AssertionError("no error raised")


# ---------------------------------------------------------------------------
# Scenario
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("kw, field, allowed", [
    (dict(setup="flying"), "setup", "isolated"),
    (dict(anthropometry="xx"), "anthropometry", "us50m"),
    (dict(timestep=1.0), "timestep", "[1e-6, 1e-3] s"),
    (dict(record=("nope",)), "nope", "qpos"),
    (dict(frontend="shape9"), "frontend", "shape1"),
    (dict(duration=float("nan")), "duration", "(0, 1] s"),
])
def test_scenario_bad_field(kw, field, allowed):
    with pytest.raises(ParamError) as e:
        Scenario(**kw)
    msg = str(e.value)
    assert field in msg and allowed in msg


# ---------------------------------------------------------------------------
# studies and the CLI
# ---------------------------------------------------------------------------

def test_unknown_study(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(ParamError) as e:
        mjxleg.studies.run("no_such_study", out)
    msg = str(e.value)
    assert "no_such_study" in msg and "quickstart" in msg   # names it and lists the known studies
    assert not out.exists()                                 # nothing written


def test_cli_unknown_study_exit_code_2(tmp_path, capsys):
    rc = mjxleg.cli.main(["run", "no_such_study", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert rc == 2
    assert "no_such_study" in captured.err and "error" in captured.err
    assert captured.out == ""
