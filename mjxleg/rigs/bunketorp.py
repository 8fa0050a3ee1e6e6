"""The Bunketorp car-front rig of seed 000: configurations, characteristics, Params and the published tables.

Seed 000 validates its breakable-leg model against the leg-specimen tests of Bunketorp (1983) and
Aldman et al. (1985): a leg amputated with part of the pelvis, the knee extended, a concentrated
body mass on top, balanced upright and struck at 31 km/h by a simulated car front with a bumper,
a hood edge at 800 mm and a hood top.  Four configurations (seed 000 Table 2) differ in the bumper
type (rigid, less rigid, soft) and level (450 or 325 mm).

Here the rig is ``Scenario(setup="standing")`` (the limb stands on the ground with friction and
gravity, the buttock mass ``butt_mass`` at the hip is the concentrated body mass, the vehicle of
``vehicle_mass`` moves at ``speed``): the bumper is the front-end's bumper part, the hood edge its
BLE part, and the lower bumper stiffener is switched off (zero force, parked behind the bumper).
The buttock sphere (radius ``constants.BUTTOCK_SPHERE_RADIUS`` at the hip) stands for the specimen's
pelvis part and body mass: the hood edge strikes it, and the hood top behind the hood edge (the
bonnet-top contact of ``loads.bonnet_contact``) catches it (``model.build(setup="standing")``).

Soft tissue (seed 000, Fig. 6): a 10 mm compliant layer on the leg is combined in series with each
bumper structure's characteristic (:func:`characteristic`, :func:`series_curve`), and a 30 mm layer on
the thigh with the hood-edge characteristic (:func:`series`).  Every configuration's Params differ only
in leaves (``bumper_height``, ``bumper_curve``), so the four run as one batch of one compiled rollout.

The bumper structures are calibrated by :func:`calibrate_bumper` (``mjxleg.calibrate``, through
:func:`calibration_transform`) to the test-mean peak bumper forces of seed 000 Table 3: a force scale
for each type, and for the less-rigid bumper, fitted to both of its configurations (450 and 325 mm),
also a stroke (deflection) scale.  The fit is recorded in ``mjxleg/model/data/seed000_bunketorp_fit.csv``
(:func:`fitted_characteristics`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import MappingProxyType
from typing import Mapping, Sequence

import jax.numpy as jnp
import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.constants import AnthropometryName, FrontendName
from mjxleg.errors import ParamError, check_range
from mjxleg.model import data
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Fracture, LigamentSet, Setup
from mjxleg.physics.curves import pad_curve, series, tissue_curve
from mjxleg.physics.forces import series_curve

FIT_FILE = "seed000_bunketorp_fit.csv"

ANTHROPOMETRY = AnthropometryName.US50M    # the specimens were adults; de Leva's 50th male (constants.US50M)
FRONTEND = FrontendName.SHAPE0        # only the drawn part radii come from the preset (bumper and hood edge 50 mm)
LIGAMENT_SET = LigamentSet.WITTEK2000
BUMPER_TYPES = ("rigid", "less-rigid", "soft")
# a part the rig does not have: zero force for any penetration (1 m span), parked at the largest set-back
NO_PART_CURVE = ((0.0, 1.0), (0.0, 0.0))
NO_PART_SETBACK = P.RANGES["lbs_setback"][1]
# The fitted parameters of a bumper structure (calibration_transform): its force scale and its stroke
# (deflection) scale, and the ranges searched (definitions: a decade of force either way of the start
# curves and up to 5x their stroke; the stroke only where two configurations constrain it, FIT_FREE).
FORCE_SCALE = "bumper_force_scale"
STROKE_SCALE = "bumper_stroke_scale"
FIT_BOUNDS = MappingProxyType({FORCE_SCALE: (0.01, 10.0), STROKE_SCALE: (0.2, 5.0)})


@dataclasses.dataclass(frozen=True)
class Configuration:
    """One configuration of seed 000 Table 2 (heights in m)."""

    name: str
    bumper_type: str
    bumper_height: float
    hood_edge_height: float
    label: str


CONFIGURATIONS = MappingProxyType({c.name: c for c in (
    Configuration("rigid-high", "rigid", float(C.BUNKETORP_BUMPER_HEIGHT_HIGH), float(C.BUNKETORP_HOOD_EDGE_HEIGHT),
                  "Rigid-high"),
    Configuration("less-rigid-high", "less-rigid", float(C.BUNKETORP_BUMPER_HEIGHT_HIGH),
                  float(C.BUNKETORP_HOOD_EDGE_HEIGHT), "Less rigid-high"),
    Configuration("soft-high", "soft", float(C.BUNKETORP_BUMPER_HEIGHT_HIGH), float(C.BUNKETORP_HOOD_EDGE_HEIGHT),
                  "Soft-high"),
    Configuration("less-rigid-lower", "less-rigid", float(C.BUNKETORP_BUMPER_HEIGHT_LOWER),
                  float(C.BUNKETORP_HOOD_EDGE_HEIGHT), "Less rigid-lower"),
)})
# Which configurations each bumper type is fitted to, and its free parameters.  The less-rigid bumper is in
# two configurations (450 and 325 mm): its force and stroke scales are fitted to both Table-3 test means at
# once (a multi-case mjxleg.calibrate); the rigid and soft bumpers have one configuration and one free scale.
CALIBRATION_CONFIGURATION = MappingProxyType({"rigid": ("rigid-high",),
                                              "less-rigid": ("less-rigid-high", "less-rigid-lower"),
                                              "soft": ("soft-high",)})
FIT_FREE = MappingProxyType({"rigid": (FORCE_SCALE,), "less-rigid": (FORCE_SCALE, STROKE_SCALE),
                             "soft": (FORCE_SCALE,)})


def configuration(name: str) -> Configuration:
    """The configuration ``name`` (a key of ``CONFIGURATIONS``).

    Raises:
      ParamError: an unknown name, naming the field and the allowed values.
    """
    if not isinstance(name, str) or name not in CONFIGURATIONS:
        raise ParamError(f"configuration must be one of {', '.join(CONFIGURATIONS)}, got {name!r}")
    return CONFIGURATIONS[name]


def check_bumper_type(bumper_type: str) -> str:
    """``bumper_type`` if it is one of ``BUMPER_TYPES``, else a ParamError naming them."""
    if not isinstance(bumper_type, str) or bumper_type not in BUMPER_TYPES:
        raise ParamError(f"bumper_type must be one of {', '.join(BUMPER_TYPES)}, got {bumper_type!r}")
    return bumper_type


# ----------------------------------------------------------------------------------------------
# Characteristics: soft-tissue layers in series with the car-front parts
# ----------------------------------------------------------------------------------------------
def leg_tissue_curve() -> np.ndarray:
    """The 10 mm leg layer of seed 000 (``constants.BUNKETORP_LEG_TISSUE_*``)."""
    return tissue_curve(float(C.BUNKETORP_LEG_TISSUE_STIFFNESS), float(C.BUNKETORP_LEG_TISSUE_THICKNESS))


def thigh_tissue_curve() -> np.ndarray:
    """The 30 mm thigh layer of seed 000 (``constants.BUNKETORP_THIGH_TISSUE_*``)."""
    return tissue_curve(float(C.BUNKETORP_THIGH_TISSUE_STIFFNESS), float(C.BUNKETORP_THIGH_TISSUE_THICKNESS))


STRUCTURE_POINTS = max(len(c[0]) for c in C.BUNKETORP_BUMPER_CURVES.values())
TISSUE_POINTS = 3   # tissue_curve


def structure_curve(bumper_type: str) -> np.ndarray:
    """The start characteristic of bumper ``bumper_type``'s structure alone (``constants.BUNKETORP_BUMPER_CURVES``),
    on ``STRUCTURE_POINTS`` points (so the three types batch)."""
    return pad_curve(C.BUNKETORP_BUMPER_CURVES[check_bumper_type(bumper_type)], STRUCTURE_POINTS,
                     f"BUNKETORP_BUMPER_CURVES[{bumper_type}]")


def characteristic(structure, force_scale=1.0, stroke_scale=1.0) -> jnp.ndarray:
    """The bumper-leg characteristic of seed 000 Fig. 6: the bumper structure's curve with its forces scaled by
    ``force_scale`` and its penetrations by ``stroke_scale``, in series with the 10 mm leg-tissue layer
    (:func:`series_curve`; traceable, so the scales can be fitted by gradient).  ``(2, CURVE_POINTS)``."""
    s = jnp.asarray(structure)
    scaled = jnp.stack([s[0] * stroke_scale, s[1] * force_scale])
    return series_curve(scaled, jnp.asarray(leg_tissue_curve(), scaled.dtype))


def _raw_hood_edge_thigh_curve() -> np.ndarray:
    return series(C.BUNKETORP_HOOD_EDGE_CURVE, thigh_tissue_curve(),
                  names=("BUNKETORP_HOOD_EDGE_CURVE", "thigh tissue"))


# the rollout stacks the three part curves, and a batch stacks the configurations: one length for all
CURVE_POINTS = STRUCTURE_POINTS + TISSUE_POINTS
if _raw_hood_edge_thigh_curve().shape[1] > CURVE_POINTS:   # pragma: no cover - a guard on the constants
    raise ValueError("the hood-edge + thigh characteristic has more points than CURVE_POINTS")


def bumper_leg_curve(bumper_type: str, force_scale: float = 1.0, stroke_scale: float = 1.0) -> np.ndarray:
    """Bumper ``bumper_type`` (its structure scaled, :func:`characteristic`) in series with the 10 mm leg layer,
    on ``CURVE_POINTS`` points, float64."""
    f = _fit_value(FORCE_SCALE, force_scale)
    s = _fit_value(STROKE_SCALE, stroke_scale)
    return np.asarray(characteristic(structure_curve(bumper_type), f, s), float)


def _fit_value(name: str, value) -> float:
    """A fitted scale as a float, checked against ``FIT_BOUNDS`` by ``errors.check_range``."""
    return float(check_range(name, value, *FIT_BOUNDS[name]))


def hood_edge_thigh_curve() -> np.ndarray:
    """The hood edge in series with the 30 mm thigh layer, on ``CURVE_POINTS`` points."""
    return pad_curve(_raw_hood_edge_thigh_curve(), CURVE_POINTS)


def no_part_curve() -> np.ndarray:
    """``NO_PART_CURVE`` (zero force) on ``CURVE_POINTS`` points."""
    return pad_curve(NO_PART_CURVE, CURVE_POINTS, "NO_PART_CURVE")


# ----------------------------------------------------------------------------------------------
# Scenario and Params
# ----------------------------------------------------------------------------------------------
def scenario(*, duration: float = float(C.DEFAULT_DURATION), record: Sequence[str] = (), record_every: int = 5,
             timestep: float = float(C.DEFAULT_TIMESTEP), fracture: str = Fracture.FORCE_DURATION) -> Scenario:
    """The rig: the standing US 50th-male limb (seed 002 ligaments, ankle free) struck by a moving car front.

    ``fracture`` is ``Scenario.fracture``: the breakable leg of seed 000 (its force-duration criterion,
    ``mjxleg.physics.fracture``) by default, in the calibration and in the study."""
    return Scenario(anthropometry=ANTHROPOMETRY, setup=Setup.STANDING, frontend=FRONTEND, ligament_set=LIGAMENT_SET,
                    duration=duration, timestep=timestep, record=tuple(record), record_every=record_every,
                    fracture=fracture)


def base_params(**overrides) -> P.Params:
    """Params common to the four configurations (every value from ``constants``; not validated).

    The concentrated body mass is ``butt_mass``; the hood edge is the BLE part with the thigh layer in
    series; the rig has no lower bumper stiffener (``NO_PART_CURVE``, parked at ``NO_PART_SETBACK``); the
    characteristics have no added viscous term (``BUNKETORP_FRONTEND_DAMPING``); the ligaments rupture at
    seed 000's 20 % strain; the knee has no muscle tone (``knee_muscle_tone`` 0: the legs are PMHS specimens).
    The bumper fields are those of rigid-high.
    """
    rh = CONFIGURATIONS["rigid-high"]
    # the Bunketorp car is a front-end of its own: only the human entries of the parameter set apply
    p = P.default_params(FRONTEND, scopes=("human",)).replace(
        butt_mass=float(C.BUNKETORP_BODY_MASS), speed=float(C.BUNKETORP_SPEED),
        vehicle_mass=float(C.BUNKETORP_CAR_MASS),
        bumper_height=rh.bumper_height, bumper_curve=bumper_leg_curve(rh.bumper_type), bumper_stiffness_scale=1.0,
        ble_height=rh.hood_edge_height, ble_setback=float(C.BUNKETORP_HOOD_EDGE_SETBACK),
        ble_curve=hood_edge_thigh_curve(), lbs_curve=no_part_curve(), lbs_setback=NO_PART_SETBACK,
        frontend_damping=float(C.BUNKETORP_FRONTEND_DAMPING), lig_rupture_strain=float(C.BUNKETORP_LIG_RUPTURE_STRAIN),
        knee_muscle_tone=0.0)
    return p.replace(**overrides) if overrides else p


Fit = Mapping[str, Mapping[str, float]]   # bumper_type -> {FORCE_SCALE: f, STROKE_SCALE: s} (missing: 1)


def _fit_of(fit: Fit | None, bumper_type: str) -> tuple[float, float]:
    """(force scale, stroke scale) of ``bumper_type`` in ``fit`` (1 where absent), checked."""
    if fit is None:
        return 1.0, 1.0
    if not isinstance(fit, Mapping):
        raise ParamError(f"fit must be a mapping bumper_type -> {{{FORCE_SCALE!r}: f, {STROKE_SCALE!r}: s}}, "
                         f"got {fit!r}")
    unknown = [k for k in fit if k not in BUMPER_TYPES]
    if unknown:
        raise ParamError(f"fit: unknown bumper type {unknown[0]!r}; known: {', '.join(BUMPER_TYPES)}")
    row = fit.get(bumper_type, {})
    bad = [k for k in row if k not in FIT_BOUNDS]
    if bad:
        raise ParamError(f"fit[{bumper_type!r}]: unknown parameter {bad[0]!r}; known: {', '.join(FIT_BOUNDS)}")
    return (_fit_value(FORCE_SCALE, row.get(FORCE_SCALE, 1.0)),
            _fit_value(STROKE_SCALE, row.get(STROKE_SCALE, 1.0)))


def configuration_params(name: str, force_scale: float = 1.0, stroke_scale: float = 1.0, **overrides) -> P.Params:
    """Validated Params of configuration ``name``, its bumper structure scaled by ``force_scale`` (forces) and
    ``stroke_scale`` (penetrations) before the leg tissue is put in series (:func:`bumper_leg_curve`).

    Raises:
      ParamError: an unknown configuration, a scale or an override out of range (naming the field).
    """
    c = configuration(name)
    p = base_params(bumper_height=c.bumper_height, ble_height=c.hood_edge_height,
                    bumper_curve=bumper_leg_curve(c.bumper_type, force_scale, stroke_scale))
    if overrides:
        p = p.replace(**overrides)
    return P.validate(p, C.ANTHROPOMETRIES[ANTHROPOMETRY].hip_height)


def batch_params(names: Sequence[str] = tuple(CONFIGURATIONS), fit: Fit | None = None, **overrides) -> P.Params:
    """One batched Params, a row per configuration of ``names``, each bumper with the scales of
    ``fit[bumper_type]`` (default 1: the start characteristics)."""
    if isinstance(names, str) or not len(names):
        raise ParamError(f"names must be a non-empty sequence of configurations ({', '.join(CONFIGURATIONS)}), "
                         f"got {names!r}")
    _fit_of(fit, BUMPER_TYPES[0])   # check the whole mapping once
    rows = [configuration_params(n, *_fit_of(fit, configuration(n).bumper_type), **overrides) for n in names]
    return P.stack(rows)


def simulate(sc: Scenario, names: Sequence[str] = tuple(CONFIGURATIONS), fit: Fit | None = None,
             **overrides) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Run the configurations ``names`` as one batch of one compiled rollout (``rollout.compiled_rollout``).

    The configurations differ in a curve leaf (``bumper_curve``), which ``mjxleg.sweep``'s scalar grid cannot
    vary, so the batch is built here with :func:`batch_params`.

    Returns:
      (summary rows as ``mjxleg.sweep`` gives them, with ``configuration`` first; the recorded channels in
      long format, ``variant`` = position in ``names``, or None when ``sc`` records nothing).
    """
    from mjxleg import rollout
    from mjxleg.sweeps import results

    names = tuple(names)
    pb = batch_params(names, fit, **overrides)
    metrics, recs = rollout.compiled_rollout(sc)(pb)
    df = results.rows(pb, metrics)
    df.insert(0, "configuration", list(names))
    hist = results.history_rows(recs, np.arange(len(names))) if sc.record else None
    return df, hist


def grid(names: Sequence[str] = tuple(CONFIGURATIONS)) -> pd.DataFrame:
    """The scalar leaves that differ between configurations (SI), a row per configuration: the
    ``mjxleg.sweep`` grid for a base whose bumper curve is that row's (see :class:`PlanBase`)."""
    return pd.DataFrame([{"bumper_height": configuration(n).bumper_height,
                          "ble_height": configuration(n).hood_edge_height} for n in names])


@dataclasses.dataclass(frozen=True)
class PlanBase:
    """The base of a render plan whose variants differ in a curve leaf.

    ``mjxleg render`` applies each plan row with ``base.replace(**row)``; plan rows hold scalars only, so
    the row's ``configuration_index`` (a column of the plan) picks the configuration whose bumper curve,
    with the scales of ``fit``, the returned :class:`mjxleg.Params` carries.
    """

    names: tuple
    fit: tuple = ()   # (bumper_type, ((name, value), ...)) pairs: a hashable Fit

    def replace(self, configuration_index: float = 0.0, **row) -> P.Params:
        i = int(round(float(configuration_index)))
        if not 0 <= i < len(self.names):
            raise ParamError(f"configuration_index must be an integer in [0, {len(self.names) - 1}], "
                             f"got {configuration_index!r}")
        fit = {t: dict(v) for t, v in self.fit}
        return configuration_params(self.names[i], *_fit_of(fit, configuration(self.names[i]).bumper_type)
                                    ).replace(**row)


def plan_base(names: Sequence[str], fit: Fit | None = None) -> PlanBase:
    """A :class:`PlanBase` of ``names`` with the bumper scales of ``fit``."""
    _fit_of(fit, BUMPER_TYPES[0])
    return PlanBase(tuple(names), tuple((t, tuple(sorted(dict(v).items()))) for t, v in (fit or {}).items()))


# ----------------------------------------------------------------------------------------------
# The calibration's parameters (the fit itself is the study's: studies.bunketorp1983.calibrate_bumper)
# ----------------------------------------------------------------------------------------------
def calibration_params(name: str) -> P.Params:
    """The calibration base of configuration ``name``: its Params with the bumper *structure* curve
    (:func:`structure_curve`) in ``bumper_curve``; :func:`calibration_transform` makes the characteristic."""
    c = configuration(name)
    return configuration_params(name).replace(bumper_curve=structure_curve(c.bumper_type))


def calibration_transform(p: P.Params, values: Mapping) -> P.Params:
    """``mjxleg.calibrate``'s transform: the bumper structure of ``p.bumper_curve`` (:func:`calibration_params`)
    scaled by ``values[FORCE_SCALE]`` and ``values[STROKE_SCALE]`` (1 when not free) and put in series with the
    leg tissue (:func:`characteristic`).  Traced; one function for every type, so the fits share compiles."""
    return dataclasses.replace(p, bumper_curve=characteristic(p.bumper_curve, values[FORCE_SCALE],
                                                             values.get(STROKE_SCALE, 1.0)))


FIT_COLUMNS = ("bumper_type", "fitted_to", "target_peak_force_kN", "model_peak_force_kN", FORCE_SCALE,
               STROKE_SCALE, "free", "start_values", "final_loss", "steps", "n_simulations",
               "calibration_duration_ms", "wall_s")


def fitted_characteristics(path: str | Path | None = None) -> dict[str, dict[str, float]] | None:
    """The fitted bumper scales ``{bumper_type: {FORCE_SCALE: f, STROKE_SCALE: s}}`` recorded in
    ``mjxleg/model/data/seed000_bunketorp_fit.csv`` (written by ``mjxleg run bunketorp1983``, which puts the same
    file into its output as ``fitted_characteristics.csv``; provenance in the file's header), or None when the file is
    absent.  A scale column that is missing counts as 1 (not fitted)."""
    f = Path(path) if path is not None else data.path(FIT_FILE)
    if not f.exists():
        return None
    df = pd.read_csv(f, comment="#")
    missing = [t for t in BUMPER_TYPES if t not in set(df["bumper_type"])]
    if missing:
        raise ParamError(f"{f} has no fitted scales for bumper type {missing[0]!r}")
    df = df.set_index("bumper_type")
    return {t: {n: _fit_value(n, df.loc[t, n] if n in df.columns else 1.0) for n in FIT_BOUNDS}
            for t in BUMPER_TYPES}


def fitted_curve(bumper_type: str, fit: Fit | None) -> np.ndarray:
    """The fitted bumper + leg-tissue characteristic of ``bumper_type`` (SI, ``CURVE_POINTS`` points)."""
    return bumper_leg_curve(bumper_type, *_fit_of(fit, bumper_type))
