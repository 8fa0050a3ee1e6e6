"""The EEVC WG17 legform (``mjxleg.rigs.legform``): knee characteristics, mass properties, MJX against MuJoCo C,
a batched impact and bad input."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model import paramsets
from mjxleg.physics.loads import accumulate_wrenches, kin_from_mjx
from mjxleg.rigs import legform as L

STATIC_RTOL = 5e-3       # settled knee displacement/angle against the input curve (relative)
MASS_TOL = 1e-6          # kg, m, kg m^2: compiled mass properties against the constants
MJX_C_ATOL = 1e-5        # m and rad: MJX (float32) against MuJoCo C (float64) over a 15 ms impact
STATIC_DT = 5e-4         # s: the quasi-static settling step (the equilibrium does not depend on it)
STATIC_STEPS = 2000      # 1 s of settling


def _settle(loads_shear, moments):
    """Clamp the femur (``build(free=False)``), apply a constant force (+x, at the knee centre) or moment
    (+y) to the tibia through ``xfrc_applied`` and step the MJX model with heavy knee damping until it rests.
    Returns the final (shear [m], bending [rad]) per load case."""
    lf = L.build(STATIC_DT, free=False)
    m = mjx.put_model(lf.mj, impl="jax")
    # critical damping of the softest segment of each curve (tibia 4.8 kg in shear; 0.38 kg m^2 about the knee)
    i_knee = float(C.LEGFORM_TIBIA_INERTIA) + float(C.LEGFORM_TIBIA_MASS) * float(C.LEGFORM_TIBIA_COG) ** 2
    k_shear = np.min(np.diff(L.SHEAR_CURVE[1]) / np.diff(L.SHEAR_CURVE[0]))
    k_bend = np.min(np.diff(L.BENDING_CURVE[1]) / np.diff(L.BENDING_CURVE[0]))
    damping = dict(shear_damping=2.0 * np.sqrt(k_shear * float(C.LEGFORM_TIBIA_MASS)),
                   bending_damping=2.0 * np.sqrt(k_bend * i_knee))

    def run(force, moment):
        def step(d, _):
            d = mjx.fwd_position(m, d)
            d = mjx.fwd_velocity(m, d)
            k = kin_from_mjx(d)
            pt = k.xpos[lf.tibia_body][None]
            xfrc = accumulate_wrenches(lf.mj.nbody, k, np.array([lf.tibia_body]), pt,
                               jnp.stack([force, 0.0 * force, 0.0 * force])[None])
            xfrc = xfrc.at[lf.tibia_body, 4].add(moment)
            d = d.replace(qfrc_applied=L.knee_qfrc(lf, d.qpos, d.qvel, **damping), xfrc_applied=xfrc)
            d = mjx.fwd_actuation(m, d)
            d = mjx.fwd_acceleration(m, d)
            d = d.replace(qacc=d.qacc_smooth)
            return mjx.euler(m, d), None

        d, _ = jax.lax.scan(step, mjx.make_data(m), None, length=STATIC_STEPS)
        return d.qpos[lf.shear_qadr], d.qpos[lf.bend_qadr], d.qvel

    f = jnp.concatenate([jnp.asarray(loads_shear), jnp.zeros(len(moments))])
    mo = jnp.concatenate([jnp.zeros(len(loads_shear)), jnp.asarray(moments)])
    s, b, v = jax.jit(jax.vmap(run))(f, mo)
    assert np.all(np.abs(np.asarray(v)) < 1e-4), "the knee did not come to rest"
    return np.asarray(s), np.asarray(b)


def test_static_knee_characteristic_reproduces_the_input_curves():
    """Static shear and bending of the knee in the MJX model (femur clamped, constant load on the tibia,
    settled with damping) reproduce the input characteristics ``constants.LEGFORM_KNEE_SHEAR_*`` and
    ``LEGFORM_KNEE_BENDING_*`` (the regulation limits) at points on each of their segments, each sign:
    displacement/angle within ``STATIC_RTOL`` = 0.5 % of the curve's inverse at the applied load; a pure
    moment gives no shear and a force at the knee centre no bending (1e-6 m, 1e-5 rad)."""
    shear_loads = np.array([750.0, 2500.0, 6000.0, -2500.0])    # N: segments 1, 2, 3 (and the other sign)
    moments = np.array([150.0, 350.0, 450.0, -350.0])           # N m
    s, b = _settle(shear_loads, moments)
    n = len(shear_loads)
    want_s = np.sign(shear_loads) * np.interp(np.abs(shear_loads), L.SHEAR_CURVE[1], L.SHEAR_CURVE[0])
    want_b = np.sign(moments) * np.interp(np.abs(moments), L.BENDING_CURVE[1], L.BENDING_CURVE[0])
    print("shear mm", s[:n] * 1e3, "want", want_s * 1e3)
    print("bending deg", np.degrees(b[n:]), "want", np.degrees(want_b))
    np.testing.assert_allclose(s[:n], want_s, rtol=STATIC_RTOL)
    np.testing.assert_allclose(b[n:], want_b, rtol=STATIC_RTOL)
    assert np.all(np.abs(b[:n]) < 1e-5) and np.all(np.abs(s[n:]) < 1e-6)


def test_mass_properties():
    """Compiled masses, CoGs and transverse inertias equal the EEVC WG17 values of ``constants.LEGFORM_*``
    (docs/references.md: 13.4 kg; femur 8.6 kg, 217 mm, 0.127 kg m^2; tibia 4.8 kg, 233 mm, 0.120 kg m^2)
    to ``MASS_TOL`` = 1e-6; the foot is lumped into the tibia (two bodies, no ankle)."""
    lf = L.build()
    mj = lf.mj
    assert mj.nbody == 3 and mj.njnt == 3 and mj.nv == 8
    assert abs(L.total_mass(lf) - float(C.LEGFORM_MASS)) < MASS_TOL
    for body, mass, cog, inertia, sign in ((lf.femur_body, C.LEGFORM_FEMUR_MASS, C.LEGFORM_FEMUR_COG,
                                            C.LEGFORM_FEMUR_INERTIA, 1.0),
                                           (lf.tibia_body, C.LEGFORM_TIBIA_MASS, C.LEGFORM_TIBIA_COG,
                                            C.LEGFORM_TIBIA_INERTIA, -1.0)):
        assert abs(mj.body_mass[body] - float(mass)) < MASS_TOL
        np.testing.assert_allclose(mj.body_ipos[body], [0.0, 0.0, sign * float(cog)], atol=MASS_TOL)
        np.testing.assert_allclose(mj.body_inertia[body][:2], float(inertia), atol=MASS_TOL)
        np.testing.assert_allclose(mj.body_iquat[body], [1.0, 0.0, 0.0, 0.0], atol=MASS_TOL)
    # accelerometer 66 mm below the knee centre on the tibia; knee centre 519 mm above the ground
    np.testing.assert_allclose(lf.accel_local[2], -float(C.LEGFORM_ACCEL_OFFSET), atol=MASS_TOL)
    assert abs(L.KNEE_HEIGHT - 0.519) < MASS_TOL


LOW, HIGH = 0.40, 0.06   # m below the knee centre: beyond and above the tibia's point of zero knee moment


@pytest.fixture(scope="module")
def bumper_only():
    """Two 15 ms impacts at 40 km/h of the shape1 bumper alone (BLE and LBS scaled to 2 %), 60 mm and
    400 mm below the knee centre, with histories."""
    base = P.default_params("shape1").replace(ble_stiffness_scale=0.02, lbs_stiffness_scale=0.02)
    pb = P.stack([base.replace(bumper_height=L.KNEE_HEIGHT - h) for h in (HIGH, LOW)])
    df, hist = L.simulate("shape1", pb, duration=0.015, histories=True)
    return pb, df, hist


@pytest.mark.slow
def test_batched_impact_is_physical(bumper_only):
    """A batch of two bumper-only impacts runs and is finite, and the knee bends the way rigid-body
    mechanics of the legform says (mass properties of docs/references.md): for a lateral force F at h below
    the knee of the straight legform the knee moment is ``F (0.491 h - 0.112 m)``, zero at h = 0.228 m (the
    tibia's point of zero knee moment).  So a bumper 60 mm below the knee first bends the knee in valgus
    (+, the ankle lags in -x) and one 400 mm below in varus (-); the shear force ``F (0.553 - 1.593 h)``
    is ~5x larger at 60 mm than at 400 mm, so is the peak shear (asserted: more than 2x).  Signs are read
    when |bending| first exceeds 0.5 deg."""
    pb, df, hist = bumper_only
    cols = ["peak_shear_mm", "peak_bending_deg", "peak_tibia_accel_g"]
    assert np.all(np.isfinite(df[cols].to_numpy())) and (df["status"] == "ok").all()
    assert np.all(df["peak_bumper_force_kN"] > 1.0)
    first = []
    for b in hist["bending"]:
        i = np.argmax(np.abs(b) > np.radians(0.5))
        assert abs(b[i]) > np.radians(0.5)
        first.append(np.sign(b[i]))
    assert first == [1.0, -1.0], first
    assert df["peak_shear_mm"][0] > 2.0 * df["peak_shear_mm"][1]


@pytest.mark.slow
def test_mjx_matches_mujoco_c(bumper_only):
    """MJX (impl='jax', float32) against MuJoCo C (float64) on the same model with the same custom forces
    (``legform.simulate_c``): the qpos histories of both 15 ms impacts agree to ``MJX_C_ATOL`` = 1e-5 m /
    1e-5 rad (float32 rounding over 150 steps of a stiff contact; measured ~3e-7)."""
    pb, _, hist = bumper_only
    for i in range(2):
        p = jax.tree_util.tree_map(lambda x, i=i: x[i], pb)
        ref = L.simulate_c(p, nstep=hist["qpos"].shape[1])
        err = np.max(np.abs(hist["qpos"][i] - ref["qpos"]))
        print("max |qpos MJX - C|", err)
        assert err < MJX_C_ATOL


@pytest.mark.slow
def test_same_shapes_do_not_retrace(bumper_only, programs):
    """The legform runs on the shared rollout (``rollout.loop``): a second call of the same shapes (other
    heights) reuses the compiled program (no program traced or loaded, no executable compiled or loaded,
    no jaxpr traced; ``conftest.ProgramCount``), and it gives other peaks."""
    pb, df, _ = bumper_only
    lower = pb.replace(bumper_height=pb.bumper_height - 0.02)
    with programs() as n:
        df2, _ = L.simulate("shape1", lower, duration=0.015, histories=True)
    assert (n.programs, n.executables, sum(n.traces.values())) == (0, 0, 0), (n.programs, n.executables, n.traces)
    assert not np.allclose(df2["peak_shear_mm"], df["peak_shear_mm"])


@pytest.mark.parametrize("kw, field", [
    (dict(frontend="shape9"), "frontend"),
    (dict(variants=[0.45, float("nan")]), "bumper_height"),
    (dict(variants=[0.45, 2.0]), "bumper_height"),
    (dict(variants=[0.45], speed=float("inf")), "speed"),
    (dict(variants=[0.45], speed=-1.0), "speed"),
    (dict(variants=[0.45], speed=50.0), "speed"),
    (dict(knee_height=0.2), "knee_height"),
    (dict(duration=0.0), "duration"),
    (dict(timestep=0.01), "timestep"),
    (dict(variants=P.default_params("shape1").replace(car_friction=-1.0)), "car_friction"),
])
def test_bad_input_raises_param_error(kw, field):
    """Unknown front-end, non-finite or out-of-range heights, speeds, knee height, duration, timestep or Params
    leaves raise ParamError naming the field and (for numbers) the allowed range."""
    with pytest.raises(ParamError, match=field) as e:
        L.simulate(**kw)
    if field != "frontend":
        assert "allowed range" in str(e.value)


@pytest.mark.slow
def test_legform_is_stopped_by_the_bumper_not_passed_through():
    """Momentum check (reference: the bumper impulse must stop a 13.4 kg legform at 40 km/h): with the Shape-1
    bumper alone, 80 mm below or above the knee, the legform's x velocity over the last 5 ms of 40 ms is above
    -2 m/s (it started at -11.1 m/s).  Before the slab extension of the contact (legform._contact) the rigid
    legform drove through the bumper's axis at 116 mm penetration, the force vanished and it kept -7.8 m/s."""
    from mjxleg.studies import bumper_height

    # the assumed Shape-1 bumper, the one this check was made with (the calibrated one is softer and takes
    # longer than 40 ms to stop the legform)
    assumed = P.default_params("shape1", paramsets.ASSUMED)
    fe = {n: float(getattr(assumed, n)) for n in ("bumper_stiffness_scale", "frontend_damping")}
    pb = P.stack([bumper_height.simplified_bumper(L.KNEE_HEIGHT + o, **fe) for o in (-0.08, 0.08)])
    df, h = L.simulate("shape1", pb, duration=0.04, histories=True)
    q, t = h["qpos"], h["time"]
    v = (q[:, -1, 0] - q[:, -51, 0]) / (t[:, -1] - t[:, -51])
    assert np.all(v > -2.0), v
    assert (df["status"] == "ok").all()
