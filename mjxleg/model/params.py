"""``Params``: the continuous, traced, batchable, differentiable inputs of a rollout.

Every leaf is a ``jax.Array`` in SI units.  One row of a sweep is one
``Params``; a batch has a leading axis on every leaf.  Changing a leaf never
recompiles.  ``Scenario`` (``mjxleg.model.scenario``) holds the static
structure.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.errors import ParamError, check_range
from mjxleg.model import paramsets


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Params:
    """Continuous inputs of one impact (SI units).  See ``RANGES`` for units and limits."""

    butt_mass: Any
    speed: Any
    vehicle_mass: Any
    bumper_height: Any
    ble_height: Any
    lbs_height: Any
    ble_setback: Any
    lbs_setback: Any
    bumper_stiffness_scale: Any
    ble_stiffness_scale: Any
    lbs_stiffness_scale: Any
    bumper_curve: Any            # (2, n): penetration [m], force [N]
    ble_curve: Any
    lbs_curve: Any
    frontend_elastic_fraction: Any
    frontend_damping: Any
    car_friction: Any
    ground_friction: Any
    lig_stiffness_scale: Any
    lig_damping: Any
    lig_rupture_strain: Any
    lig_toe_strain: Any
    damage_width: Any
    condyle_stiffness: Any
    condyle_damping: Any
    bone_stiffness_scale: Any
    knee_muscle_tone: Any        # scale of the knee's muscle-tone restraint: 1 a living pedestrian, 0 a PMHS specimen
    support_stiffness: Any       # Kajzer rig: each femur support screw (N/m)
    plate_free: Any              # Kajzer rig: 1 = the foot plate slides freely in x (bending), 0 = fixed ground
    # seed 000 fracturable joints (mjxleg.physics.fracture; used when Scenario.fracture is not "none")
    femur_fracture_force: Any          # floor of the force-duration curve (N)
    tibia_fracture_force: Any
    femur_fracture_force_instant: Any  # force that breaks at once (N)
    tibia_fracture_force_instant: Any
    fracture_force_slope: Any          # N/s
    fracture_decay_time: Any           # Delta T of the stiffness decay (s)
    fracture_width: Any                # temperature of the initiation mask (s)
    femur_fracture_moment: Any         # moment criterion (N m)
    tibia_fracture_moment: Any

    def replace(self, **kw) -> "Params":
        unknown = set(kw) - set(FIELDS)
        if unknown:
            raise ParamError(f"unknown parameter {sorted(unknown)[0]!r}; known: {', '.join(FIELDS)}")
        vals = {}
        for k, v in kw.items():
            if isinstance(v, jax.Array):
                vals[k] = v
                continue
            try:
                vals[k] = float_array(v)
            except (TypeError, ValueError):
                raise ParamError(f"{k} must be a number or an array of numbers, got {v!r}") from None
        return dataclasses.replace(self, **vals)

    def as_dict(self) -> dict:
        return {f: getattr(self, f) for f in FIELDS}


def float_array(v) -> jax.Array:
    """``v`` as a jax array of jax's default float dtype (float32, or float64 with ``jax_enable_x64``),
    converted on the host and then put on the device.  ``jnp.asarray`` of a float64 array converts it on
    the device instead, by a small compiled program per shape: a fresh process loads ten of them before
    the quickstart's rollout (20-40 ms each on this 2-core machine).  The values are the same."""
    return jax.device_put(np.asarray(v, dtype=jax.dtypes.canonicalize_dtype(float)))


FIELDS = tuple(f.name for f in dataclasses.fields(Params))
CURVE_FIELDS = ("bumper_curve", "ble_curve", "lbs_curve")
SCALAR_FIELDS = tuple(f for f in FIELDS if f not in CURVE_FIELDS)

# name -> (low, high, unit, inclusive_low).  The hip-height bound on front-end heights is
# checked against the scenario's anthropometry in ``validate``.
RANGES: Mapping[str, tuple] = {
    "butt_mass": (0.0, 60.0, "kg", True),
    # 60 km/h (constants.MAX_IMPACT_SPEED): beyond it our front-ends, which never bottom out, let the limb through
    # (max_frontend_penetration > 250 mm): Shape 0 at its defaults at 80 km/h; 75 of the 130 variants above 60 km/h
    # of a random sweep up to 108 km/h (issue 35)
    "speed": (0.0, float(C.MAX_IMPACT_SPEED), "m/s", False),
    "vehicle_mass": (1.0, 1e5, "kg", True),  # 6.25 kg Kajzer impactor to a truck
    "bumper_height": (0.05, 1.5, "m", True),
    "ble_height": (0.05, 1.5, "m", True),
    "lbs_height": (0.02, 1.5, "m", True),
    "ble_setback": (0.0, 0.5, "m", True),
    "lbs_setback": (0.0, 0.5, "m", True),
    # x10 of the generic curves is 14-300 kN at 120 mm, stiffer than any front-end of the fleet (a rigid wall); a
    # bumper beyond about x20 is unstable at the default 100 us step (issue 35).  The fit allows x0.1-x2.
    "bumper_stiffness_scale": (0.01, 10.0, "1", True),
    "ble_stiffness_scale": (0.01, 10.0, "1", True),
    "lbs_stiffness_scale": (0.01, 10.0, "1", True),
    "frontend_elastic_fraction": (0.01, 1.0, "1", True),
    # 1000 N s/m, the fit's upper bound, is 11 kN at the 11 m/s closing speed: a viscous term as large as the elastic
    # force (seed004_fit.BOUND_REASONS); larger ones made random sweeps above 12 m/s explode at the default step
    "frontend_damping": (0.0, 1e3, "N s/m", True),
    "car_friction": (0.0, 2.0, "1", True),
    "ground_friction": (0.0, 2.0, "1", True),
    "lig_stiffness_scale": (0.05, 20.0, "1", True),
    "lig_damping": (0.0, 5e3, "N s/m", True),
    "lig_rupture_strain": (0.01, 2.0, "1", True),
    "lig_toe_strain": (0.001, 0.5, "1", True),
    "damage_width": (1e-5, 0.5, "1", True),
    # below 1e5 N/m the condyles sink past MAX_CONDYLE_PENETRATION (25 mm) in the default impact: not a joint
    "condyle_stiffness": (1e5, 1e8, "N/m", True),
    # 3000 N s/m is about the critical damping 2 sqrt(k m) of the shank (~4 kg) on the default 5e5 N/m condyles;
    # an over-damped contact pulls, and larger ones made random sweeps above 12 m/s explode (issue 35)
    "condyle_damping": (0.0, 3e3, "N s/m", True),
    # x10 of the femur's EI (~6000 N m^2) is a solid steel rod of the shaft's 14 mm radius: no bone (the sourced
    # range is x0.44-x0.72, components.ei_sourced_range); x50 is unstable at the default step (issue 35)
    "bone_stiffness_scale": (0.01, 10.0, "1", True),
    "knee_muscle_tone": (0.0, 10.0, "1", True),
    "support_stiffness": (0.0, 1e8, "N/m", True),
    "plate_free": (0.0, 1.0, "1", True),
    "femur_fracture_force": (0.0, 1e5, "N", True),
    "tibia_fracture_force": (0.0, 1e5, "N", True),
    "femur_fracture_force_instant": (0.0, 1e6, "N", False),
    "tibia_fracture_force_instant": (0.0, 1e6, "N", False),
    "fracture_force_slope": (1e3, 1e9, "N/s", True),
    "fracture_decay_time": (1e-5, 0.1, "s", True),
    "fracture_width": (1e-7, 0.01, "s", True),
    "femur_fracture_moment": (1.0, 1e4, "N m", True),
    "tibia_fracture_moment": (1.0, 1e4, "N m", True),
}


def default_params(frontend: str = C.FrontendName.SHAPE1, param_set: str = paramsets.DEFAULT, *,
                   scopes: tuple = paramsets.SCOPES) -> Params:
    """The reference parameters: every value from ``mjxleg.constants``, then the overrides of the
    named parameter set (``mjxleg.model.paramsets``; ``"assumed"`` applies none).

    Args:
      frontend: front-end preset (``constants.FRONTENDS``): heights, set-backs and curves.
      param_set: name of the parameter set (default ``paramsets.DEFAULT``, the seed-004 full-body fit).
      scopes: which of the set's entries apply: ``("human",)`` for a rig with a front-end of its own
        (Kajzer impactor, Bunketorp car), both scopes (default) for seed 004's front-ends.

    Raises:
      ParamError: an unknown front-end, parameter set or scope.
    """
    fe = C.FRONTENDS[C.FrontendName.check("frontend", frontend)]
    f = float_array
    p = Params(
        butt_mass=f(0.0), speed=f(float(C.IMPACT_SPEED)), vehicle_mass=f(float(C.VEHICLE_MASS)),
        bumper_height=f(fe.bumper_height), ble_height=f(fe.ble_height), lbs_height=f(fe.lbs_height),
        ble_setback=f(fe.ble_setback), lbs_setback=f(fe.lbs_setback),
        bumper_stiffness_scale=f(1.0), ble_stiffness_scale=f(1.0), lbs_stiffness_scale=f(1.0),
        bumper_curve=f(np.array(fe.bumper_curve)), ble_curve=f(np.array(fe.ble_curve)),
        lbs_curve=f(np.array(fe.lbs_curve)),
        frontend_elastic_fraction=f(float(C.FRONTEND_ELASTIC_FRACTION)),
        frontend_damping=f(float(C.FRONTEND_DAMPING)),
        car_friction=f(float(C.CAR_LEG_FRICTION)), ground_friction=f(float(C.GROUND_FRICTION)),
        lig_stiffness_scale=f(1.0), lig_damping=f(float(C.LIG_DAMPING)),
        lig_rupture_strain=f(float(C.LIG_RUPTURE_STRAIN)), lig_toe_strain=f(float(C.LIG_TOE_STRAIN)),
        damage_width=f(float(C.LIG_DAMAGE_WIDTH)),
        condyle_stiffness=f(float(C.CONDYLE_STIFFNESS)), condyle_damping=f(float(C.CONDYLE_DAMPING)),
        bone_stiffness_scale=f(1.0), knee_muscle_tone=f(float(C.KNEE_MUSCLE_TONE)),
        support_stiffness=f(float(C.KAJZER_SUPPORT_STIFFNESS)), plate_free=f(0.0),
        femur_fracture_force=f(float(C.FEMUR_FRACTURE_FORCE_FLOOR)),
        tibia_fracture_force=f(float(C.TIBIA_FRACTURE_FORCE_FLOOR)),
        femur_fracture_force_instant=f(float(C.FEMUR_FRACTURE_FORCE_INSTANT)),
        tibia_fracture_force_instant=f(float(C.TIBIA_FRACTURE_FORCE_INSTANT)),
        fracture_force_slope=f(float(C.FRACTURE_FORCE_SLOPE)), fracture_decay_time=f(float(C.FRACTURE_DECAY_TIME)),
        fracture_width=f(float(C.FRACTURE_TIME_WIDTH)),
        femur_fracture_moment=f(float(C.FEMUR_FAILURE_MOMENT)), tibia_fracture_moment=f(float(C.TIBIA_FAILURE_MOMENT)),
    )
    over = paramsets.load(param_set).overrides(scopes)
    return p.replace(**over) if over else p


def from_spec(frontend: str, spec, name: str = "params", param_set: str = paramsets.DEFAULT) -> Params:
    """A ``Params`` from ``spec``: a ``Params`` as is, a mapping of overrides of the frontend's
    defaults (those of ``param_set``), or None for the defaults.  Not validated (callers validate at
    their own point)."""
    if spec is None:
        return default_params(frontend, param_set)
    if isinstance(spec, Params):
        return spec
    if isinstance(spec, Mapping):
        return default_params(frontend, param_set).replace(**dict(spec))
    raise ParamError(f"{name} must be a Params, a mapping of overrides or None, got {type(spec).__name__}")


# The bumper and the lower stiffener must strike the limb below the hip; the BLE may sit higher
# (seed 004 Fig. 15: the buttock meets the Shape 3 BLE).
HIP_BOUNDED = ("bumper_height", "lbs_height")


def field_range(name: str, hip_height: float | None) -> tuple[float, float, str, bool]:
    """``RANGES[name]`` (lo, hi, unit, lo_inclusive), its upper end lowered to the hip for ``HIP_BOUNDED``.

    >>> field_range("bumper_height", 0.9)
    (0.05, 0.9, 'm', True)
    """
    lo, hi, unit, incl = RANGES[name]
    if name in HIP_BOUNDED and hip_height is not None:
        hi = min(hi, hip_height)
    return lo, hi, unit, incl


def check_field(name: str, value, hip_height: float | None) -> None:
    """Check one ``Params`` field (scalar or batched) against ``RANGES`` and, for ``HIP_BOUNDED``, the hip.

    >>> check_field("speed", 11.1, None)
    >>> check_field("bumper_height", 1.2, 0.9)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mjxleg.errors.ParamError: bumper_height = 1.2 m is out of range (the front-end ...); allowed range [0.05, 0.9] m
    """
    lo, hi, unit, incl = field_range(name, hip_height)
    above_hip = hi < RANGES[name][1]
    # the ends as a leaf of this dtype stores them: a closed end given as a float32 leaf (0.01 -> 0.00999999978)
    # is the end, not below it
    dt = getattr(value, "dtype", None)
    store = dt if dt is not None and np.issubdtype(dt, np.floating) else np.float64
    lo, hi = float(np.asarray(lo, store)), float(np.asarray(hi, store))
    check_range(name, value, lo, hi, unit, low_open=not incl,
                note=" (the front-end part would be above the hip)" if above_hip and np.any(
                    np.asarray(value, float) > hi) else "")


def validate(params: Params, hip_height: float | None = None) -> Params:
    """Check every leaf of ``params`` (scalar or batched) against ``RANGES``.

    Raises:
      ParamError: naming the field, the offending value and the allowed range.
    """
    for name in SCALAR_FIELDS:
        check_field(name, getattr(params, name), hip_height)
    for name in CURVE_FIELDS:
        curve = np.asarray(getattr(params, name), dtype=float)
        if curve.ndim < 2 or curve.shape[-2] != 2 or curve.shape[-1] < 2:
            raise ParamError(f"{name} must have shape (2, n>=2): penetration [m], force [N]; got {curve.shape}")
        if not np.all(np.isfinite(curve)):
            raise ParamError(f"{name} must be finite")
        x, y = curve[..., 0, :], curve[..., 1, :]
        if np.any(np.diff(x, axis=-1) <= 0) or np.any(x[..., 0] != 0):
            raise ParamError(f"{name} penetrations must start at 0 m and increase strictly")
        if np.any(y < 0) or np.any(y[..., 0] != 0):
            raise ParamError(f"{name} forces must start at 0 N and be >= 0")
    return params


def make_params(overrides: Mapping[str, Any] | None = None, *, frontend: str = C.FrontendName.SHAPE1,
                hip_height: float | None = None) -> Params:
    """Default params with ``overrides`` applied and validated.

    Raises:
      ParamError: for an unknown name or a value out of range.
    """
    p = default_params(frontend)
    if overrides:
        p = p.replace(**dict(overrides))
    return validate(p, hip_height)


def stack(rows: list[Params]) -> Params:
    """Stack a list of Params into one batched Params (leading axis)."""
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *rows)


def broadcast(p: Params, n: int) -> Params:
    """Repeat an unbatched Params ``n`` times along a new leading axis (on the host, as :func:`float_array`,
    unless ``p`` holds tracers)."""
    def rep(x):
        try:
            host = np.asarray(x)
        except jax.errors.TracerArrayConversionError:
            return jnp.broadcast_to(x, (n,) + jnp.shape(x))
        return jax.device_put(np.broadcast_to(host, (n,) + host.shape))
    return jax.tree_util.tree_map(rep, p)



