"""Seed 000's fracturable joint (``mjxleg.physics.fracture``) and the AIS mapping (``metrics.ligament_ais``).

References: hand-computed load histories on Viano's force-duration line (constants.py: F = 23.14 kN
- 0.71 kN/ms t above the floor), the seed's linear stiffness decay over Delta T (Fig. 2b), and seed
000 Table 1's strain boundaries.  Tolerances are stated per test (one time step where the event is
discrete).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mjxleg
from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.injury import metrics
from mjxleg.physics import fracture

DT = 1e-4
FEMUR, TIBIA = 1, 4  # femur_mid and tibia_midup (model.SECTIONS order)


def _run(force_fn, n, criterion="force_duration", moment_fn=None, **over):
    """Drive one leg's 7 sections with ``force_fn(t)`` (N) on every section for n steps; returns the
    final state and the alpha history (n, 7)."""
    p = mjxleg.default_params().replace(**over)
    s0 = fracture.initial_state((1, 7), jnp.float32)

    def body(s, i):
        t = i * DT
        f = jnp.full((1, 7), force_fn(t), jnp.float32)
        m = jnp.full((1, 7), 0.0 if moment_fn is None else moment_fn(t), jnp.float32)
        s = fracture.step(s, f, m, p, t, DT, criterion)
        return s, fracture.alpha(s)[0]

    s, alphas = jax.lax.scan(body, s0, jnp.arange(n, dtype=jnp.float32))
    return s, np.asarray(alphas)


def test_breaking_duration_is_viano_line_above_the_floor():
    """T(F) = (F_instant - F) / slope (Viano 1977) to 1e-4 relative well above the floor; 'never'
    (>= 0.99 s) well below it; at F_instant and above, the numerical floor."""
    fi, ff = float(C.FEMUR_FRACTURE_FORCE_INSTANT), float(C.FEMUR_FRACTURE_FORCE_FLOOR)
    k = float(C.FRACTURE_FORCE_SLOPE)
    for f in (10e3, 15e3, 20e3):
        assert float(fracture.breaking_duration(f, fi, ff, k)) == pytest.approx((fi - f) / k, rel=1e-4)
    assert float(fracture.breaking_duration(5e3, fi, ff, k)) >= 0.99
    assert float(fracture.breaking_duration(30e3, fi, ff, k)) == pytest.approx(fracture.MIN_DURATION, rel=1e-3)


def test_constant_force_breaks_at_its_duration():
    """15 kN held from t = 0 breaks the femur at T = (23.14 - 15) / 0.71 = 11.46 ms (hand-computed), to
    one step; the tibia (its curve scaled by 291/382: T = (17.63 - 15) / 0.71 = 3.70 ms) first."""
    s, _ = _run(lambda t: 15e3, 200)
    t_f = (float(C.FEMUR_FRACTURE_FORCE_INSTANT) - 15e3) / float(C.FRACTURE_FORCE_SLOPE)
    t_t = (float(C.TIBIA_FRACTURE_FORCE_INSTANT) - 15e3) / float(C.FRACTURE_FORCE_SLOPE)
    t_init = np.asarray(s.t_init)[0]
    assert t_init[FEMUR] == pytest.approx(t_f, abs=1.01 * DT)
    assert t_init[TIBIA] == pytest.approx(t_t, abs=1.01 * DT)
    assert abs(t_f - 11.46e-3) < 1e-5 and abs(t_t - 3.70e-3) < 1e-5
    summ = fracture.summary(s)
    assert float(summ["tibia_fracture_time"]) == pytest.approx(t_t, abs=1.01 * DT)
    assert int(summ["fracture_section"]) == fracture.N_FEMUR_HINGES  # tibia_up: the first tibia section


def test_short_pulse_does_not_break():
    """15 kN for 5 ms, then nothing: shorter than the femur's 11.46 ms, so the femur stays intact
    (no initiation time, alpha = 1 to 1e-6) although the force was above the floor."""
    s, alphas = _run(lambda t: jnp.where(t < 5e-3, 15e3, 0.0), 300)
    assert np.isinf(np.asarray(s.t_init)[0, FEMUR])
    assert alphas[:, FEMUR].min() == pytest.approx(1.0, abs=1e-6)
    assert float(np.asarray(s.load_time)[0, FEMUR]) == pytest.approx(5e-3, abs=1.01 * DT)


def test_force_below_the_floor_never_breaks():
    """8 kN (below the femur's 8.9 kN floor) for 100 ms: no fracture (the floor's 'never')."""
    s, alphas = _run(lambda t: 8e3, 1000)
    assert np.isinf(np.asarray(s.t_init)[0, FEMUR]) and alphas[:, FEMUR].min() > 1 - 1e-6


def test_running_minimum_keeps_the_shortest_duration():
    """A 1 ms spike to 20 kN at t = 0 sets T_fract = (23.14 - 20) / 0.71 = 4.42 ms; the femur then
    breaks under a 9.5 kN plateau (whose own T is 19.2 ms) once loaded for 4.42 ms (to one step)."""
    s, _ = _run(lambda t: jnp.where(t < 1e-3, 20e3, 9.5e3), 300)
    t_spike = (float(C.FEMUR_FRACTURE_FORCE_INSTANT) - 20e3) / float(C.FRACTURE_FORCE_SLOPE)
    assert float(np.asarray(s.t_fract)[0, FEMUR]) == pytest.approx(t_spike, rel=1e-3)
    assert float(np.asarray(s.t_init)[0, FEMUR]) == pytest.approx(t_spike, abs=1.01 * DT)


@pytest.mark.parametrize("decay", [1e-3, 4e-3])
def test_alpha_decays_linearly_over_delta_t(decay):
    """After initiation alpha = 1 - (t - t_init) / Delta T (seed 000 Fig. 2b) to 0.02, reaching 0 after
    Delta T (to one step) and staying there."""
    s, alphas = _run(lambda t: 15e3, 200, fracture_decay_time=decay, fracture_width=1e-6)
    t0 = float(np.asarray(s.t_init)[0, FEMUR])
    t = np.arange(200) * DT
    expect = np.clip(1 - (t - t0) / decay, 0, 1)
    assert np.max(np.abs(alphas[:, FEMUR] - expect)) < 0.02 + DT / decay
    first_zero = t[np.argmax(alphas[:, FEMUR] <= 1e-6)]
    assert first_zero == pytest.approx(t0 + decay, abs=1.01 * DT)
    assert np.all(alphas[t > t0 + decay + DT, FEMUR] == 0.0)


def test_moment_criterion():
    """Moment criterion: 300 N m on every section exceeds the tibia's 291 N m (Kerrigan et al. 2003)
    at the first step but not the femur's 382 N m; 280 N m breaks neither."""
    s, _ = _run(lambda t: 0.0, 50, criterion="moment", moment_fn=lambda t: 300.0)
    t_init = np.asarray(s.t_init)[0]
    assert t_init[TIBIA] == 0.0 and np.isinf(t_init[FEMUR])
    s, _ = _run(lambda t: 0.0, 50, criterion="moment", moment_fn=lambda t: 280.0)
    assert np.all(np.isinf(np.asarray(s.t_init)))


def test_bad_fracture_settings():
    """An unknown criterion names the allowed ones; a fracture parameter out of range names its range."""
    with pytest.raises(ParamError, match="fracture must be one of"):
        mjxleg.Scenario(fracture="brittle")
    with pytest.raises(ParamError, match="fracture_decay_time"):
        mjxleg.model.params.make_params({"fracture_decay_time": -1.0})


@pytest.mark.parametrize("strain, ais", [(0.0, 1), (0.1199, 1), (0.12, 2), (0.15, 2), (0.1501, 3), (0.1999, 3),
                                         (0.20, 3), (0.6, 3)])
def test_ligament_ais_table1_boundaries(strain, ais):
    """Seed 000 Table 1: < 12 % -> 0-1 (reported 1), 12-15 % -> 2, 15-20 % -> 3-, >= 20 % -> 3 (exact)."""
    assert int(metrics.ligament_ais(strain)) == ais
    assert int(metrics.ligament_ais(np.float32(strain))) == ais  # float32 strains from the rollout


@pytest.mark.slow
def test_rollout_fractures_the_tibia_and_reports_it():
    """In the rollout (isolated cn50m limb, Shape 1, 40 km/h, 10 ms): with a 2 kN tibia floor
    and a 6 kN instant force (T = 3.4 ms at the ~3.6 kN section loads of this impact) the tibia fractures
    (a tibia section, at 2-8 ms), alpha falls and the tibia-up moment peak is below the intact one; with the
    default curve (floor 6.78 kN, above those loads) it does not."""
    # the assumed set: the docstring's ~3.6 kN section loads are those of its (uncalibrated) front-end
    sc = mjxleg.Scenario(anthropometry="cn50m", duration=0.010, fracture="force_duration", param_set="assumed")
    grid = {"butt_mass": [2.0, 2.0], "tibia_fracture_force": [2000.0, float(C.TIBIA_FRACTURE_FORCE_FLOOR)],
            "tibia_fracture_force_instant": [6000.0, float(C.TIBIA_FRACTURE_FORCE_INSTANT)]}
    df = mjxleg.sweep(sc, grid, progress=False)
    low, default = df.iloc[0], df.iloc[1]
    assert (df["status"] == "ok").all()
    assert bool(low["tibia_fractured"]) and 2.0 < low["tibia_fracture_time_ms"] < 8.0
    assert low["fracture_section"].startswith("tibia_") and low["tibia_min_alpha"] < 0.5
    assert not bool(default["tibia_fractured"]) and np.isnan(default["tibia_fracture_time_ms"])
    assert default["fracture_section"] == "" and default["tibia_min_alpha"] > 0.999
    assert low["tibia_up_moment_Nm"] < default["tibia_up_moment_Nm"]
    assert not low["femur_fractured"] and not default["femur_fractured"]
