"""Kajzer's shearing and bending rigs (seed 002 Fig. 1): parameters, reading and calibration.

The rig is ``Scenario(setup="kajzer")`` (``model.build(body="kajzer")``): the leg hangs from a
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
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.sweeps import results

RIGS = ("shearing", "bending")
# the five named ligaments: summary column prefix -> name (results.LIGAMENT_COLUMNS read backwards)
LIGAMENTS = {col: key.upper() for key, col in results.LIGAMENT_COLUMNS.items()}
MCL_PARTS = ("AMCL", "PMCL")   # seed 002's "MCL" is its anterior and posterior bundles
CRUCIATE_OR_COLLATERAL = ("ACL", "PCL", "LCL", "AMCL", "PMCL")


def impact_height(rig: str, anthropometry: str = "us50m") -> float:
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
    """Params of the rig common to both set-ups: the 6.25 kg impactor and its contact curve."""
    # the impactor is a front-end of its own: only the human entries of the parameter set apply
    p = P.default_params(scopes=("human",)).replace(vehicle_mass=float(C.KAJZER_IMPACTOR_MASS),
                                   bumper_curve=np.array(C.KAJZER_IMPACTOR_CURVE, dtype=float))
    return p.replace(**overrides) if overrides else p


def rig_columns(rig: str, anthropometry: str = "us50m") -> dict:
    """The ``Params`` leaves that make ``rig`` out of the common rig (SI)."""
    return {"bumper_height": impact_height(rig, anthropometry), "plate_free": 0.0 if rig == "shearing" else 1.0}


def rig_params(rig: str, speed_kmh: float, anthropometry: str = "us50m", **overrides) -> P.Params:
    """Validated Params of one Kajzer test: ``rig`` at ``speed_kmh`` with optional overrides (SI)."""
    if not (isinstance(speed_kmh, (int, float)) and 1.0 <= speed_kmh <= 100.0):
        raise ParamError(f"speed_kmh must be in [1, 100] km/h, got {speed_kmh!r}")
    p = base_params(speed=speed_kmh / 3.6, **rig_columns(rig, anthropometry))
    if overrides:
        p = p.replace(**overrides)
    return P.validate(p, _anthro(anthropometry).hip_height)


def scenario(impact_side: str = "lateral", *, duration: float = 0.050, record=(), record_every: int = 5,
             anthropometry: str = "us50m") -> Scenario:
    """The Kajzer rig scenario (seed 002 set-up: US 50th male, Wittek ligaments, ankle free)."""
    return Scenario(anthropometry=anthropometry, setup="kajzer", ligament_set="wittek2000", duration=duration,
                    record=tuple(record), record_every=record_every, impact_side=impact_side)


def leg_mass(anthropometry: str = "us50m") -> float:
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


# ----------------------------------------------------------------------------------------------
# Calibration through mjxleg.calibrate (seed 002's two calibrated quantities)
# ----------------------------------------------------------------------------------------------
SUPPORT_BOUNDS = (1.0e3, 1.0e6)          # N/m: searched range of the support screw stiffness
RUPTURE_STRAIN_BOUNDS = (0.08, 0.30)     # searched range of the common rupture strain (literature 10-30 %)


def calibrate_supports(*, impact_side: str = "lateral", speed_kmh: float = 40.0, steps: int = 8,
                       starts=(float(C.KAJZER_SUPPORT_STIFFNESS), 0.1 * float(C.KAJZER_SUPPORT_STIFFNESS)),
                       duration: float = 0.035, verbose: bool = False, **overrides):
    """Fit ``support_stiffness`` so the trochanter support peaks at ``KAJZER_SUPPORT_FORCE_TARGET``
    in the shearing test (seed 002: ~1000 N at 40 km/h, after Kajzer et al. 1997).

    The hard peak is fitted (``smooth=False``): the support force is a smooth history, and the
    reference is a measured peak.  Damped Gauss-Newton from two starts (a decade apart) in one
    compiled step.  Returns the :class:`mjxleg.calibration.CalibrationResult`.
    """
    from mjxleg.calibration import GAUSS_NEWTON_DAMPING, GAUSS_NEWTON_OPTIMIZER, calibrate

    sc = scenario(impact_side, duration=duration)
    p0 = rig_params("shearing", speed_kmh, **overrides)
    ref = {"support_force": float(C.KAJZER_SUPPORT_FORCE_TARGET)}
    return calibrate(sc, p0, free=["support_stiffness"], reference=ref,
                     steps=steps, starts=np.asarray(starts, float).reshape(-1, 1),
                     bounds={"support_stiffness": SUPPORT_BOUNDS}, smooth=False, loss="mse_rel",
                     optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=GAUSS_NEWTON_DAMPING, verbose=verbose,
                     print_every=1 if verbose else None)


def mcl_rupture_time_loss(target_s: float):
    """Loss for ``calibrate``: relative error of the smooth MCL rupture time (the earlier of its two
    bundles, ``metrics.update_soft_rupture_time``) against ``target_s``."""
    import jax.numpy as jnp

    def loss(metrics, reference):
        t = jnp.minimum(metrics["soft_amcl_rupture_time"], metrics["soft_pmcl_rupture_time"])
        return jnp.abs(t - target_s) / target_s

    return loss


def calibrate_rupture_strain(*, impact_side: str, target_s: float, rig: str = "bending", speed_kmh: float = 40.0,
                             steps: int = 30, starts=((0.12,), (0.22,)), duration: float = 0.025,
                             verbose: bool = False, **overrides):
    """Fit the common ``lig_rupture_strain`` so the MCL of ``rig`` at ``speed_kmh`` ruptures at ``target_s``.

    The hard rupture time is a step function of the rupture strain, so the loss reads the smooth
    rupture time (time integral of the intact fraction), with the rupture mask annealed from wide
    to sharp by ``calibrate``.  Returns the :class:`mjxleg.calibration.CalibrationResult`.
    """
    from mjxleg.calibration import calibrate

    sc = scenario(impact_side, duration=duration)
    p0 = rig_params(rig, speed_kmh, **overrides)
    return calibrate(sc, p0, free=["lig_rupture_strain"], reference={"amcl_rupture_time": target_s},
                     loss=mcl_rupture_time_loss(target_s), steps=steps, starts=np.asarray(starts, float),
                     bounds={"lig_rupture_strain": RUPTURE_STRAIN_BOUNDS}, verbose=verbose,
                     print_every=2 if verbose else None)
