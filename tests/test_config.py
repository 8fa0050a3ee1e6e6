"""Study configuration files: every kind of bad config gets its own message with the file line, before
anything is built or simulated; good configs, factorial/LHS/Sobol plans and the shipped examples."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mjxleg
import mjxleg.cli
import mjxleg.sweeps.runner
from mjxleg import rollout
from mjxleg.sweeps import config as cfglib
from mjxleg.sweeps.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "studies" / "configs").glob("*.toml"))

GOOD = """\
name = "test"
[scenario]
anthropometry = "us50m"
frontend = "shape1"
duration = 0.005
[grid]
butt_mass = [0.0, 2.0, 4.0]
bumper_height = [0.45, 0.50]
[base]
lig_stiffness_scale = 1.0
[run]
chunk_size = 4
"""
LINES = GOOD.splitlines()


@pytest.fixture(autouse=True)
def nothing_simulated(monkeypatch, programs):
    """No test here may build, trace or run a rollout."""

    def _refuse(*args, **kw):
        raise AssertionError("compiled_rollout was called: a config test reached the simulation")

    monkeypatch.setattr(rollout, "compiled_rollout", _refuse)
    with programs() as n:
        yield
    assert n.programs == 0


def edit(line: int, new: str | None) -> str:
    """GOOD with its 1-based ``line`` replaced (``None`` deletes it)."""
    lines = list(LINES)
    if new is None:
        del lines[line - 1]
    else:
        lines[line - 1] = new
    return "\n".join(lines) + "\n"


def error_of(tmp_path, text: str) -> str:
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as e:
        cfglib.load_config(path)
    assert isinstance(e.value, mjxleg.ParamError)
    msg = str(e.value)
    assert msg.startswith(str(path)), msg          # names the file
    return msg


# (id, config text, line, what the message must contain)
BAD = [
    ("unknown-key", edit(10, "lig_stifness_scale = 1.0"), 10,
     ["lig_stifness_scale", "1.0", "did you mean 'lig_stiffness_scale'", "butt_mass"]),
    ("unknown-scenario-key", edit(5, "durration = 0.005"), 5, ["durration", "0.005", "allowed keys", "duration"]),
    ("unknown-table", GOOD + "[outputs]\nx = 1\n", 13, ["outputs", "allowed keys", "grid"]),
    ("negative-mass", edit(7, "butt_mass = [0.0, -2.0, 4.0]"), 7, ["butt_mass", "-2", "[0, 60] kg", "out of range"]),
    ("negative-mass-base", edit(10, "vehicle_mass = -1500.0"), 10,
     ["[base] vehicle_mass", "-1500", "[1, 100000] kg"]),
    ("nan-axis", edit(7, "butt_mass = [0.0, nan, 4.0]"), 7, ["butt_mass", "nan", "finite", "[0, 60] kg"]),
    ("nan-base", edit(10, "lig_stiffness_scale = nan"), 10, ["lig_stiffness_scale", "nan", "finite", "[0.05, 20] 1"]),
    ("bumper-above-hip", edit(8, "bumper_height = [0.45, 0.95]"), 8,
     ["bumper_height", "0.95", "above the hip", "[0.05, 0.9152] m"]),
    ("empty-grid", edit(8, None).replace("butt_mass = [0.0, 2.0, 4.0]\n", ""), 6, ["[grid] is empty"]),
    ("empty-axis", edit(7, "butt_mass = []"), 7, ["butt_mass", "[]", "empty"]),
    ("wrong-type-chunk", edit(12, 'chunk_size = "4"'), 12, ["chunk_size", "'4'", "wrong type", "integer >= 1"]),
    ("wrong-type-duration", edit(5, 'duration = "short"'), 5, ["duration", "'short'", "wrong type", "(0, 1] s"]),
    ("wrong-type-axis", edit(7, "butt_mass = 3.0"), 7, ["butt_mass", "3.0", "wrong type", "array of numbers",
                                                        "[0, 60] kg"]),
    ("wrong-type-value", edit(7, 'butt_mass = [0.0, "heavy"]'), 7, ["butt_mass", "'heavy'", "wrong type",
                                                                    "[0, 60] kg"]),
    ("duplicate-axis-toml", edit(8, "butt_mass = [1.0]"), 8,
     ["duplicate key 'butt_mass'", "first given on line 7", "once"]),
    ("duplicate-axis-grid-and-base", edit(10, "butt_mass = 1.0"), 10,
     ["duplicate axis 'butt_mass'", "[grid] (line 7)", "[base]"]),
    ("duplicate-table", GOOD + "[grid]\nspeed = [10.0]\n", 13, ["duplicate key 'grid'", "first given on line 6"]),
    ("unknown-anthropometry", edit(3, 'anthropometry = "martian"'), 3, ["anthropometry", "'martian'", "cn50m, us50m"]),
    ("unknown-frontend", edit(4, 'frontend = "shape9"'), 4, ["frontend", "'shape9'", "shape0", "shape3"]),
    ("unknown-setup", GOOD.replace('frontend = "shape1"', 'frontend = "shape1"\nsetup = "flying"'), 5,
     ["setup", "'flying'", "isolated, standing"]),
    ("unknown-parameter-axis", edit(7, "bogus = [1.0]"), 7, ["bogus", "known parameters", "butt_mass"]),
    ("chunk-size-zero", edit(12, "chunk_size = 0"), 12, ["chunk_size = 0", "out of range", "integer >= 1"]),
    ("unknown-channel", GOOD + 'record = ["knee_shar"]\n', 13, ["knee_shar", "did you mean 'knee_shear'"]),
    ("toml-syntax", edit(5, "duration = "), 5, ["not valid TOML", "duration ="]),
    ("grid-and-sampling", GOOD + "[sampling]\nmethod = \"lhs\"\n", 13, ["either [grid]", "not both"]),
    ("unknown-method", edit(6, "[sampling]").replace("butt_mass = [0.0, 2.0, 4.0]\nbumper_height = [0.45, 0.50]",
                                                     'method = "halton"\nn = 8'), 7, ["halton", "lhs, sobol"]),
    ("range-above-limit", edit(6, "[sampling]").replace(
        "butt_mass = [0.0, 2.0, 4.0]\nbumper_height = [0.45, 0.50]",
        'method = "lhs"\nn = 8\n[sampling.ranges]\nspeed = [5.0, 50.0]'), 10, ["speed", "50", "(0, 16.6667] m/s"]),
    ("record-every-too-large", GOOD + "record_every = 1000\n", 13, ["record_every", "1000", "[1, 50]"]),
]


@pytest.mark.parametrize("text, line, parts", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_config_names_key_value_range_and_line(tmp_path, text, line, parts):
    msg = error_of(tmp_path, text)
    assert f", line {line}:" in msg, msg
    for p in parts:
        assert p in msg, f"{p!r} not in {msg!r}"


def test_at_least_ten_kinds_of_bad_config():
    kinds = {b[0].split("-")[0] for b in BAD} | {"unreadable"}
    assert len(BAD) >= 10 and len(kinds) >= 10, kinds


def test_unreadable_files(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(ConfigError, match="cannot read the config file") as e:
        cfglib.load_config(missing)
    assert str(missing) in str(e.value)
    with pytest.raises(ConfigError, match="cannot read the config file"):
        cfglib.load_config(tmp_path)                       # a directory
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"name = \"\xff\xfe\"\n")
    with pytest.raises(ConfigError, match="not UTF-8"):
        cfglib.load_config(binary)


def test_no_plan(tmp_path):
    msg = error_of(tmp_path, GOOD.split("[grid]")[0])
    assert "no plan" in msg and "[grid]" in msg and "[sampling]" in msg


def test_cli_sweep_bad_config_exits_2_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(edit(7, "butt_mass = [0.0, -2.0, 4.0]"))
    out = tmp_path / "out"
    assert mjxleg.cli.main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "error" in err and "line 7" in err and "butt_mass" in err and "[0, 60] kg" in err
    assert not out.exists()
    assert mjxleg.cli.main(["validate", str(path)]) == 2
    assert "line 7" in capsys.readouterr().err


def test_sweep_config_validates_before_writing(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(edit(12, "chunk_size = 0"))
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match="chunk_size"):
        mjxleg.sweeps.runner.sweep_config(path, out)
    assert not out.exists()


def test_good_config(tmp_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD + 'record = ["part_force", "knee_shear"]\nrecord_every = 5\n')
    cfg = cfglib.load_config(path)
    assert cfg.name == "test" and cfg.method == "grid" and cfg.chunk_size == 4
    assert cfg.n_variants == 6 and cfg.n_chunks == 2
    assert cfg.scenario == mjxleg.Scenario(anthropometry="us50m", frontend="shape1", duration=0.005,
                                           record=("part_force", "knee_shear"), record_every=5, batch_size=4)
    expect = pd.DataFrame({"butt_mass": np.repeat([0.0, 2.0, 4.0], 2), "bumper_height": np.tile([0.45, 0.50], 3)})
    pd.testing.assert_frame_equal(cfg.plan, expect)       # full factorial, the last axis fastest
    assert float(cfg.base_params().lig_stiffness_scale) == 1.0
    assert mjxleg.cli.main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "ok" in out and "6 variants" in out and "butt_mass" in out


def test_linspace_axis_and_defaults():
    cfg = cfglib.parse_config("[grid]\nspeed = {start = 8.0, stop = 12.0, num = 5}\n")
    np.testing.assert_allclose(cfg.plan["speed"], np.linspace(8, 12, 5))
    assert cfg.scenario == mjxleg.Scenario(batch_size=cfglib.DEFAULT_CHUNK) and cfg.chunk_size == cfglib.DEFAULT_CHUNK


SAMPLED = """\
[scenario]
duration = 0.005
[sampling]
method = "{method}"
n = 64
seed = {seed}
[sampling.ranges]
butt_mass = [0.0, 7.0]
bumper_height = [0.40, 0.60]
lig_stiffness_scale = [0.5, 2.0]
"""


@pytest.mark.parametrize("method", ["lhs", "sobol"])
def test_sampling_plans_are_reproducible_and_in_range(method):
    a = cfglib.parse_config(SAMPLED.format(method=method, seed=3)).plan
    b = cfglib.parse_config(SAMPLED.format(method=method, seed=3)).plan
    c = cfglib.parse_config(SAMPLED.format(method=method, seed=4)).plan
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a.to_numpy(), c.to_numpy())
    assert len(a) == 64 and list(a.columns) == ["butt_mass", "bumper_height", "lig_stiffness_scale"]
    for col, (lo, hi) in {"butt_mass": (0, 7), "bumper_height": (0.4, 0.6), "lig_stiffness_scale": (0.5, 2)}.items():
        v = a[col].to_numpy()
        assert v.min() >= lo and v.max() <= hi, col
        # one point in each of 64 equal strata (LHS by construction; Sobol with n = 2^6 too)
        strata = np.floor((v - lo) / (hi - lo) * 64).clip(max=63)
        assert len(np.unique(strata)) == 64, col


def test_factorial_sampling():
    text = SAMPLED.format(method="factorial", seed=0).replace("n = 64\nseed = 0\n", "levels = 3\n")
    plan = cfglib.parse_config(text).plan
    assert len(plan) == 27
    np.testing.assert_allclose(np.unique(plan["butt_mass"]), [0.0, 3.5, 7.0])
    msg = str(pytest.raises(ConfigError, cfglib.parse_config,
                            SAMPLED.format(method="factorial", seed=0)).value)
    assert "levels" in msg and "line 5" in msg


def test_duplicate_axis_in_sampling_ranges_and_base():
    text = SAMPLED.format(method="lhs", seed=0) + "[base]\nbutt_mass = 1.0\n"
    msg = str(pytest.raises(ConfigError, cfglib.parse_config, text).value)
    assert "duplicate axis 'butt_mass'" in msg and "[sampling.ranges] (line 8)" in msg and "line 12" in msg


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_configs_validate(path):
    cfg = cfglib.load_config(path)
    assert cfg.n_variants >= 1
    assert len(EXAMPLES) >= 3


# ---------------------------------------------------------------------------
# [scenario]: every Scenario choice, from the Scenario's own declarations
# ---------------------------------------------------------------------------

def test_scenario_schema_is_the_scenarios():
    """The [scenario] keys are the Scenario's fields but the [run] ones, their choices and ranges its own."""
    from mjxleg.model import paramsets
    from mjxleg.model import scenario as S

    fields = [f.name for f in dataclasses.fields(S.Scenario) if f.name not in S.RUN_FIELDS]
    assert list(cfglib.SCENARIO_SCHEMA) == fields
    for name, spec in cfglib.SCENARIO_SCHEMA.items():
        if spec[0] == "choice":
            assert spec[1] == S.allowed(name) and all(type(v) is str for v in spec[1]), name
        elif spec[0] == "number":
            assert spec[1] is S.RANGES[name], name
        else:
            assert name in S.FLAGS, name
    assert cfglib.SCENARIO_SCHEMA["param_set"] == ("choice", paramsets.names())


@pytest.mark.parametrize("key, value", [("setup", "kajzer"), ("impact_side", "medial"), ("fracture", "moment"),
                                        ("engine", "mjx"), ("ligament_set", "lenhart2015"), ("param_set", "assumed"),
                                        ("anthropometry", "cn50m"), ("frontend", "shape3")])
def test_every_scenario_choice_reaches_the_scenario(key, value):
    extra = 'setup = "kajzer"\n' if key == "impact_side" else ""
    cfg = cfglib.parse_config(f'[scenario]\n{key} = "{value}"\n{extra}[grid]\nspeed = [10.0]\n')
    assert getattr(cfg.scenario, key) == value and type(getattr(cfg.scenario, key)) is str


def test_unknown_param_set_names_the_sets(tmp_path):
    from mjxleg.model import paramsets

    msg = error_of(tmp_path, GOOD.replace('frontend = "shape1"', 'frontend = "shape1"\nparam_set = "tuned"'))
    assert "param_set" in msg and "'tuned'" in msg and ", line 5:" in msg
    assert ", ".join(paramsets.names()) in msg


def test_medial_impact_needs_the_kajzer_setup(tmp_path):
    msg = error_of(tmp_path, GOOD.replace('frontend = "shape1"', 'frontend = "shape1"\nimpact_side = "medial"'))
    assert "impact_side" in msg and "only for setup 'kajzer'" in msg


ASSUMED = """\
name = "assumed"
[scenario]
param_set = "assumed"
duration = 0.0005
[grid]
butt_mass = [2.0]
[run]
chunk_size = 1
"""


class TestParamSetRuns:
    """A config that selects a parameter set runs on that set's values (the only test here that simulates)."""

    @pytest.fixture(autouse=True)
    def nothing_simulated(self):   # overrides the module's guard: these tests run a rollout
        yield

    def test_assumed_param_set_validates_and_runs(self, tmp_path, monkeypatch):
        from mjxleg.model import params as P
        from mjxleg.sweeps import runner

        path = tmp_path / "assumed.toml"
        path.write_text(ASSUMED)
        cfg = cfglib.load_config(path)
        assert cfg.scenario.param_set == "assumed"
        assumed, fitted = P.default_params(cfg.scenario.frontend, "assumed"), P.default_params(cfg.scenario.frontend)
        assert float(assumed.bone_stiffness_scale) != float(fitted.bone_stiffness_scale)   # the sets differ

        used = []
        real = runner.local_chunks

        def spy(scenario, cols, base, chunk_size, todo):
            used.append((scenario, base))
            return real(scenario, cols, base, chunk_size, todo)

        monkeypatch.setattr(runner, "local_chunks", spy)
        df = runner.sweep_config(path, tmp_path / "out", progress=False)
        assert len(df) == 1 and df["status"].iloc[0] == "ok", df["status"].tolist()
        (scenario, base), = used
        assert scenario.param_set == "assumed"
        for name in P.FIELDS:   # every value the rollout started from is the assumed set's (and butt_mass the axis)
            if name != "butt_mass":
                np.testing.assert_array_equal(np.asarray(getattr(base, name)), np.asarray(getattr(assumed, name)),
                                              err_msg=name)
