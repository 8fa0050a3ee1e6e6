"""Regulation injury criteria of pedestrian lower-legform tests, with their sources.

Each function takes the *peak* values of a test (magnitudes, >= 0) in SI units (m, rad, m/s^2,
N m) and works elementwise on Python numbers, numpy arrays and jax arrays (broadcast together; a
jax input gives a jax output, and under ``jit`` the value checks are skipped).  The limits are the
constants of ``mjxleg.constants`` (section "Regulation injury criteria"), each with its source:

* **EEVC WG17 legform** (EEVC WG17 report, 1998, updated 2002): knee shearing displacement
  6 mm, knee bending angle 15 deg, upper-tibia acceleration 150 g -> :func:`eevc_pass`.
* **UN R127 Flex-PLI** (UN Regulation No. 127, as amended in 2013): tibia bending moment
  340 N m, MCL elongation 22 mm, ACL and PCL elongation 13 mm -> :func:`flexpli_r127_pass`.
  R127's relaxation zone (a higher tibia limit over a nominated bumper width) is not implemented.
* **Euro NCAP Flex-PLI** (Euro NCAP Pedestrian Assessment Protocol, Flex-PLI era 2014-2022) ->
  :func:`euroncap_points`.  The scoring rule implemented is:

  - a sliding scale per criterion (:func:`sliding_scale`): full score at or below the higher
    performance limit, zero at or above the lower performance limit, linear interpolation in
    between (the protocol's "Points Calculation": Euro NCAP VRU protocol text);
  - tibia: ``0.5 * sliding_scale(M_tibia, 282, 340 N m)`` with ``M_tibia`` the worst of the four
    tibia bending moments;
  - knee: ``0.5 * sliding_scale(MCL, 19, 22 mm)``, and zero when the ACL or the PCL elongation
    reaches 10 mm (10.00 mm included);
  - the score of one test point is tibia + knee, in [0, 1] point.

  The limits were read in the source list (``docs/references.md``); the 0.5 + 0.5 split and the ACL/PCL rule were
  read in a secondary source (the crashmetrics documentation), not in the protocol itself: their
  constants are marked *verify*.  The protocol's grid (symmetry, worst adjacent point, scaling of
  the grid to 6 points) is not implemented: this is the score of one test point.
* **Euro NCAP aPLI** (the advanced pedestrian legform, scored from 2023) is **not implemented**:
  the source list (``docs/references.md``) gives only its mass (25 kg, the FlexPLI-UBM adding 7 kg), not its injury
  criteria, limits or scoring, and no other source was read.

"At the limit" passes for EEVC WG17 and R127 (their texts read "shall not exceed").  A value within
``LIMIT_RTOL`` of a limit, relative to the limit, counts as at the limit: ``LIMIT_RTOL`` is 4 units in
the last place of a double (``4 * 2**-52``, about 8.9e-16, dimensionless), the rounding of a unit
conversion of a few operations (``13 * 1e-3`` is one unit in the last place above ``0.013``), and
nothing more: 9.9999999999 mm (1e-11 below 10 mm) is below 10 mm, 22.0000000001 mm is above 22 mm.
A float32 value is rounded to float32 first (``float32(0.006)`` is 8.7e-9 above 6 mm and fails).

Bad input (not a real number, NaN, infinite, negative) raises :class:`mjxleg.errors.ParamError`
naming the argument and its allowed range; so do array arguments whose shapes do not broadcast
together (the message names each argument and its shape).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.errors import ParamError, check_range

# definition (dimensionless, relative to the limit): "at the limit" to the rounding of a unit conversion, 4 units in
# the last place of a float64 (module docstring)
LIMIT_RTOL = 4.0 * float(np.finfo(np.float64).eps)

ArrayLike = Any  # float, numpy array or jax array


def _broadcast(**named):
    """The broadcast shape of the checked arguments ``named``; ParamError naming each one's shape if none."""
    shapes = {n: tuple(np.shape(v)) for n, v in named.items()}
    try:
        return np.broadcast_shapes(*shapes.values())
    except ValueError:
        got = ", ".join(f"{n} {s}" for n, s in shapes.items())
        raise ParamError(f"{', '.join(shapes)} must have shapes that broadcast together (along each axis, "
                         f"from the last, equal sizes or 1); got {got}") from None


def _xp(*arrays):
    return jnp if any(isinstance(a, jax.Array) for a in arrays) else np


def _out(x):
    """numpy 0-d results as numpy scalars; arrays (numpy or jax) unchanged."""
    return x[()] if isinstance(x, np.ndarray) and x.ndim == 0 else x


def at_or_below(value: ArrayLike, limit: float) -> ArrayLike:
    """``value <= limit`` with ``LIMIT_RTOL`` (a value at the limit, to rounding, passes)."""
    return value <= limit * (1.0 + LIMIT_RTOL)


def eevc_pass(shear_m: ArrayLike, bending_rad: ArrayLike, tibia_accel_ms2: ArrayLike) -> ArrayLike:
    """EEVC WG17 legform-to-bumper criteria: pass when all three peaks are at or below their limits.

    Limits (``constants.EEVC_*``; EEVC WG17 report 1998/2002, via docs/references.md): knee shearing
    displacement 6 mm, knee bending angle 15 deg, upper-tibia acceleration 150 g.  A value exactly
    at its limit passes ("shall not exceed").

    Args:
      shear_m: peak knee shearing displacement (m, >= 0).
      bending_rad: peak knee bending angle (rad, >= 0).
      tibia_accel_ms2: peak upper-tibia acceleration (m/s^2, >= 0).

    Returns:
      Boolean, the broadcast shape of the inputs (numpy, or jax for a jax input).

    Raises:
      ParamError: an input that is not a real number, or NaN, infinite or negative; shapes that do not broadcast.

    Example:
      >>> bool(eevc_pass(0.006, 0.1, 1000.0))
      True
    """
    s = check_range("shear_m", shear_m, 0.0, unit="m", dtype=float)
    b = check_range("bending_rad", bending_rad, 0.0, unit="rad", dtype=float)
    a = check_range("tibia_accel_ms2", tibia_accel_ms2, 0.0, unit="m/s^2", dtype=float)
    _broadcast(shear_m=s, bending_rad=b, tibia_accel_ms2=a)
    ok = (at_or_below(s, float(C.EEVC_KNEE_SHEAR_LIMIT)) & at_or_below(b, float(C.EEVC_KNEE_BENDING_LIMIT))
          & at_or_below(a, float(C.EEVC_TIBIA_ACCEL_LIMIT)))
    return _out(ok)


def flexpli_r127_pass(tibia_moment_Nm: ArrayLike, mcl_m: ArrayLike, acl_m: ArrayLike, pcl_m: ArrayLike) -> ArrayLike:
    """UN R127 Flex-PLI criteria: pass when every peak is at or below its limit.

    Limits (``constants.R127_FLEXPLI_*``; UN Regulation No. 127 as amended in 2013, via
    docs/references.md): tibia bending moment 340 N m, MCL elongation 22 mm, ACL and PCL elongation
    13 mm.  A value exactly at its limit passes ("shall not exceed").  The relaxation zone is not
    implemented.

    Args:
      tibia_moment_Nm: peak tibia bending moment, the worst of the four tibia gauges (N m, >= 0).
      mcl_m, acl_m, pcl_m: peak elongations of the Flex-PLI knee ligaments (m, >= 0).

    Returns:
      Boolean, the broadcast shape of the inputs.

    Raises:
      ParamError: an input that is not a real number, or NaN, infinite or negative; shapes that do not broadcast.

    Example:
      >>> bool(flexpli_r127_pass(300.0, 0.020, 0.008, 0.008))
      True
    """
    m = check_range("tibia_moment_Nm", tibia_moment_Nm, 0.0, unit="N m", dtype=float)
    mcl = check_range("mcl_m", mcl_m, 0.0, unit="m", dtype=float)
    acl = check_range("acl_m", acl_m, 0.0, unit="m", dtype=float)
    pcl = check_range("pcl_m", pcl_m, 0.0, unit="m", dtype=float)
    _broadcast(tibia_moment_Nm=m, mcl_m=mcl, acl_m=acl, pcl_m=pcl)
    cru = float(C.R127_FLEXPLI_CRUCIATE_LIMIT)
    ok = (at_or_below(m, float(C.R127_FLEXPLI_TIBIA_MOMENT_LIMIT)) & at_or_below(mcl, float(C.R127_FLEXPLI_MCL_LIMIT))
          & at_or_below(acl, cru) & at_or_below(pcl, cru))
    return _out(ok)


def sliding_scale(value: ArrayLike, higher: float, lower: float, *, name: str = "value", unit: str = "") -> ArrayLike:
    """Euro NCAP sliding scale: the fraction of the points a value scores.

    ``1`` at or below the higher performance limit ``higher``, ``0`` at or above the lower
    performance limit ``lower``, linear in between: ``(lower - value) / (lower - higher)`` clipped
    to [0, 1] (continuous, so the ends need no convention).

    Args:
      value: the peak value (>= 0, same unit as the limits).
      higher: the higher performance (more demanding) limit.
      lower: the lower performance limit, ``> higher``.
      name, unit: how an error message names ``value``.

    Returns:
      The fraction in [0, 1], the shape of ``value``.

    Raises:
      ParamError: a bad ``value``, or ``lower <= higher``.

    Example:
      >>> float(sliding_scale(311.0, 282.0, 340.0))   # half-way between the higher and the lower limit
      0.5
      >>> float(sliding_scale(250.0, 282.0, 340.0)), float(sliding_scale(400.0, 282.0, 340.0))
      (1.0, 0.0)
    """
    if not (np.isfinite(higher) and np.isfinite(lower) and lower > higher):
        raise ParamError(f"sliding scale limits must be finite with lower > higher, got higher={higher!r}, "
                         f"lower={lower!r}")
    v = check_range(name, value, 0.0, unit=unit, dtype=float)
    xp = _xp(v)
    return _out(xp.clip((lower - v) / (lower - higher), 0.0, 1.0))


def euroncap_tibia_points(tibia_moment_Nm: ArrayLike) -> ArrayLike:
    """Euro NCAP Flex-PLI tibia points of one test point: ``0.5 * sliding_scale(M, 282, 340 N m)``.

    Args:
      tibia_moment_Nm: peak tibia bending moment, the worst of the four tibia gauges (N m, >= 0).

    Returns:
      Points in [0, ``EURONCAP_FLEXPLI_TIBIA_POINTS``].

    Example:
      >>> float(euroncap_tibia_points(282.0))   # at the higher limit: the tibia's full half point
      0.5
    """
    frac = sliding_scale(tibia_moment_Nm, float(C.EURONCAP_FLEXPLI_TIBIA_HIGHER),
                         float(C.EURONCAP_FLEXPLI_TIBIA_LOWER), name="tibia_moment_Nm", unit="N m")
    return _out(float(C.EURONCAP_FLEXPLI_TIBIA_POINTS) * frac)


def euroncap_knee_points(mcl_m: ArrayLike, acl_m: ArrayLike, pcl_m: ArrayLike) -> ArrayLike:
    """Euro NCAP Flex-PLI knee points of one test point.

    ``0.5 * sliding_scale(MCL, 19, 22 mm)``, and zero when the ACL or the PCL elongation reaches
    ``EURONCAP_FLEXPLI_CRUCIATE_CAP`` (10 mm; a value at 10 mm, to ``LIMIT_RTOL``, scores zero; 9.9999999999 mm
    keeps the MCL points).

    Args:
      mcl_m, acl_m, pcl_m: peak elongations of the Flex-PLI knee ligaments (m, >= 0).

    Returns:
      Points in [0, ``EURONCAP_FLEXPLI_KNEE_POINTS``], the broadcast shape of the inputs.

    Raises:
      ParamError: an input that is not a real number, or NaN, infinite or negative; shapes that do not broadcast.

    Example:
      >>> float(euroncap_knee_points(0.022, 0.0, 0.0))   # the MCL at the lower limit, 22 mm
      0.0
    """
    frac = sliding_scale(mcl_m, float(C.EURONCAP_FLEXPLI_MCL_HIGHER), float(C.EURONCAP_FLEXPLI_MCL_LOWER),
                         name="mcl_m", unit="m")
    acl = check_range("acl_m", acl_m, 0.0, unit="m", dtype=float)
    pcl = check_range("pcl_m", pcl_m, 0.0, unit="m", dtype=float)
    _broadcast(mcl_m=frac, acl_m=acl, pcl_m=pcl)
    cap = float(C.EURONCAP_FLEXPLI_CRUCIATE_CAP) * (1.0 - LIMIT_RTOL)
    xp = _xp(frac, acl, pcl)
    intact = (acl < cap) & (pcl < cap)
    return _out(float(C.EURONCAP_FLEXPLI_KNEE_POINTS) * xp.where(intact, frac, 0.0))


def euroncap_points(tibia_moment_Nm: ArrayLike, mcl_m: ArrayLike, acl_m: ArrayLike, pcl_m: ArrayLike) -> ArrayLike:
    """Euro NCAP Flex-PLI score of one test point: tibia points + knee points, in [0, 1].

    The rule (module docstring): tibia ``0.5 * sliding_scale(M, 282, 340 N m)``; knee
    ``0.5 * sliding_scale(MCL, 19, 22 mm)``, zero when ACL or PCL reach 10 mm.  Source: Euro NCAP
    Pedestrian Assessment Protocol (Flex-PLI, 2014-2022); limits via docs/references.md, the point
    split and the ACL/PCL rule via a secondary source (*verify*, ``constants``).

    Args:
      tibia_moment_Nm: peak tibia bending moment, the worst of the four tibia gauges (N m, >= 0).
      mcl_m, acl_m, pcl_m: peak elongations of the Flex-PLI knee ligaments (m, >= 0).

    Returns:
      Points, the broadcast shape of the inputs.

    Raises:
      ParamError: an input that is not a real number, or NaN, infinite or negative; shapes that do not broadcast.

    Example:
      >>> round(float(euroncap_points(311.0, 0.0205, 0.005, 0.006)), 9)   # half-way on both scales
      0.5
    """
    tibia = euroncap_tibia_points(tibia_moment_Nm)
    knee = euroncap_knee_points(mcl_m, acl_m, pcl_m)
    _broadcast(tibia_moment_Nm=tibia, mcl_m=mcl_m, acl_m=acl_m, pcl_m=pcl_m)
    return _out(tibia + knee)
