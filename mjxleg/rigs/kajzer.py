"""Kajzer's shearing and bending rigs (seed 002 Fig. 1): parameters and reading (the fits are the study's).

The rig is ``Scenario(setup="kajzer")`` (``model.build(setup="kajzer")``): the leg hangs from a
fixed torso by a ball-jointed hip, two support screws (linear springs in the impact direction)
act on the femur, the foot stands on a plate, and a 6.25 kg padded impactor moving in +x is the
only front-end part.  The two rigs differ only in ``Params`` leaves, so both run in one batch:

* shearing: the impactor axis ``KAJZER_SHEAR_IMPACT_BELOW_KNEE`` below the knee centre, the
  plate fixed (``plate_free = 0``: the fixed ground of seed 002);
* bending: the impactor axis ``KAJZER_BENDING_IMPACT_ABOVE_ANKLE`` above the ankle joint, the
  plate free in x (``plate_free = 1``).

Marker readings (seed 002 Eqs. 1-3) are ``metrics.kajzer_shear_and_bending`` and
``metrics.mertz_normalised_force``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.constants import AnthropometryName
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup, Side
from mjxleg.sweeps import results

RIGS = ("shearing", "bending")
# the five named ligaments: summary column prefix -> name (results.LIGAMENT_COLUMNS read backwards)
LIGAMENTS = {col: key.upper() for key, col in results.LIGAMENT_COLUMNS.items()}
MCL_PARTS = ("AMCL", "PMCL")   # seed 002's "MCL" is its anterior and posterior bundles
CRUCIATE_OR_COLLATERAL = ("ACL", "PCL", "LCL", "AMCL", "PMCL")


def impact_height(rig: str, anthropometry: str = AnthropometryName.US50M) -> float:
    """Height of the impactor axis above the ground (m) for ``rig``."""
    an = _anthro(anthropometry)
    if rig == "shearing":
        return an.knee_height - float(C.KAJZER_SHEAR_IMPACT_BELOW_KNEE)
    if rig == "bending":
        return an.knee_height - an.shank_length + float(C.KAJZER_BENDING_IMPACT_ABOVE_ANKLE)
    raise ParamError(f"rig must be one of {RIGS}, got {rig!r}")


def _anthro(anthropometry: str):
    if anthropometry not in C.ANTHROPOMETRIES:
        raise ParamError(f"anthropometry must be one of {sorted(C.ANTHROPOMETRIES)}, got {anthropometry!r}")
    return C.ANTHROPOMETRIES[anthropometry]


def base_params(**overrides) -> P.Params:
    """Params of the rig common to both set-ups: the 6.25 kg impactor and its contact curve, and no muscle tone in
    the knee (``knee_muscle_tone`` 0: the legs are PMHS specimens)."""
    # the impactor is a front-end of its own: only the human entries of the parameter set apply
    p = P.default_params(scopes=("human",)).replace(vehicle_mass=float(C.KAJZER_IMPACTOR_MASS),
                                   bumper_curve=np.array(C.KAJZER_IMPACTOR_CURVE, dtype=float), knee_muscle_tone=0.0)
    return p.replace(**overrides) if overrides else p


def rig_columns(rig: str, anthropometry: str = AnthropometryName.US50M) -> dict:
    """The ``Params`` leaves that make ``rig`` out of the common rig (SI)."""
    return {"bumper_height": impact_height(rig, anthropometry), "plate_free": 0.0 if rig == "shearing" else 1.0}


def rig_params(rig: str, speed_kmh: float, anthropometry: str = AnthropometryName.US50M, **overrides) -> P.Params:
    """Validated Params of one Kajzer test: ``rig`` at ``speed_kmh`` with optional overrides (SI)."""
    if not (isinstance(speed_kmh, (int, float)) and 1.0 <= speed_kmh <= 100.0):
        raise ParamError(f"speed_kmh must be in [1, 100] km/h, got {speed_kmh!r}")
    p = base_params(speed=speed_kmh / 3.6, **rig_columns(rig, anthropometry))
    if overrides:
        p = p.replace(**overrides)
    return P.validate(p, _anthro(anthropometry).hip_height)


def scenario(impact_side: str = Side.LATERAL, *, duration: float = 0.050, record=(), record_every: int = 5,
             anthropometry: str = AnthropometryName.US50M) -> Scenario:
    """The Kajzer rig scenario (seed 002 set-up: US 50th male, ankle free), with the human's knee (the Scenario's
    default ligament set, ``vivaplus``): the rig tests our human, not seed 002's Wittek knee."""
    return Scenario(anthropometry=anthropometry, setup=Setup.KAJZER,
                    duration=duration, record=tuple(record), record_every=record_every, impact_side=impact_side)


def leg_mass(anthropometry: str = AnthropometryName.US50M) -> float:
    """Mass of the subject's leg (thigh + shank + foot), kg: M of seed 002 Eq. (3)."""
    an = _anthro(anthropometry)
    return an.thigh_mass + an.shank_mass + an.foot_mass


def first_rupture(row: pd.Series | dict) -> tuple[str, float]:
    """(ligament, time in ms) of the first rupture among the five named ligaments of a summary row
    (``*_rupture_ms`` columns; NaN when intact), or ``("none", nan)``."""
    times = {name: float(row[f"{key}_rupture_ms"]) for key, name in LIGAMENTS.items()}
    hit = {k: v for k, v in times.items() if np.isfinite(v)}
    if not hit:
        return "none", math.nan
    name = min(hit, key=hit.get)
    return name, hit[name]


def value_at(t: np.ndarray, x: np.ndarray, t_query: float) -> float:
    """Linear interpolation of a recorded history at ``t_query`` (s); NaN beyond the record."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    if not (t[0] <= t_query <= t[-1]):
        return math.nan
    return float(np.interp(t_query, t, x))
