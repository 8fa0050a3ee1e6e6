"""Curve algebra of force-penetration characteristics, in numpy (float64, exact): check, series, padding.

A characteristic is a ``(2, n)`` array: penetration [m] (from 0, strictly increasing) and force [N] (from 0,
non-decreasing), linearly interpolated and extrapolated as the rollout's ``forces.piecewise_linear``.
:func:`series` is the numpy twin of ``forces.series_curve`` (the traced one, for fits): both combine the
breakpoints with ``forces.series_points``.  The Bunketorp rig (``mjxleg.rigs.bunketorp``) builds its bumper
and hood-edge characteristics with these.
"""

from __future__ import annotations

import numpy as np

from mjxleg import constants as C
from mjxleg.errors import ParamError, check_range
from mjxleg.physics import forces as F

BOTTOM_POINT_FRACTION = 0.1  # tissue_curve's last point: 10 % of the thickness past bottoming (a definition)


def check_curve(curve, name: str = "curve", *, strictly_increasing_force: bool = False) -> np.ndarray:
    """A loading curve as a float array ``(2, n)``: penetration [m] (from 0, strictly increasing) and
    force [N] (from 0, non-decreasing; strictly increasing with ``strictly_increasing_force``).

    Raises:
      ParamError: naming ``name`` and what is wrong.

    Example:
      >>> check_curve(((0, 0.01), (0, 500))).shape
      (2, 2)
      >>> check_curve(((0.001, 0.01), (0, 500)), "bumper_curve")
      Traceback (most recent call last):
      ...
      mjxleg.errors.ParamError: bumper_curve penetrations must start at 0 m and increase strictly; got [0.001, 0.01]
    """
    try:
        c = np.asarray(curve, dtype=float)
    except (TypeError, ValueError):
        raise ParamError(f"{name} must be a (2, n) array of numbers: penetration [m], force [N]; "
                         f"got {curve!r}") from None
    if c.ndim != 2 or c.shape[0] != 2 or c.shape[1] < 2:
        raise ParamError(f"{name} must have shape (2, n >= 2): penetration [m], force [N]; got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ParamError(f"{name} must be finite")
    x, y = c
    if x[0] != 0.0 or np.any(np.diff(x) <= 0):
        raise ParamError(f"{name} penetrations must start at 0 m and increase strictly; got {x.tolist()}")
    if y[0] != 0.0 or np.any(np.diff(y) < 0):
        raise ParamError(f"{name} forces must start at 0 N and never decrease; got {y.tolist()}")
    if strictly_increasing_force and np.any(np.diff(y) <= 0):
        raise ParamError(f"{name} forces must increase strictly to be combined in series (a flat segment has no "
                         f"single deflection); got {y.tolist()}")
    return c


def series(curve_a, curve_b, *, names: tuple[str, str] = ("curve_a", "curve_b")) -> np.ndarray:
    r"""Two force-penetration characteristics in series: the same force, the deflections added.

    .. math:: d(F) = d_a(F) + d_b(F)

    With piecewise-linear curves (linearly extrapolated beyond their last points, as the rollout's
    ``forces.piecewise_linear``) the result is exactly piecewise linear with breakpoints at the union of
    both curves' force values, so it is exact at every force, extrapolation included.  Seed 000 (Fig. 6)
    combines the bumper with a 10 mm layer of leg soft tissue and the hood edge with a 30 mm layer of
    thigh soft tissue this way.

    Args:
      curve_a, curve_b: ``(2, n)`` arrays (or nested sequences): penetration [m], force [N], both from 0,
        the forces strictly increasing.
      names: the arguments' names in error messages.

    Returns:
      ``(2, m)`` float array: penetration [m], force [N].

    Raises:
      ParamError: a malformed curve, naming it.

    Example:
      >>> c = series(((0, 0.01), (0, 1000)), ((0, 0.01), (0, 1000)))  # two 100 N/mm springs: 50 N/mm
      >>> c[0].tolist(), c[1].tolist()
      ([0.0, 0.02], [0.0, 1000.0])
    """
    a = check_curve(curve_a, names[0], strictly_increasing_force=True)
    b = check_curve(curve_b, names[1], strictly_increasing_force=True)
    pen, force = F.series_points(a, b, xp=np)          # float64: exact
    keep = np.concatenate([[True], np.diff(force) > 0])  # a force both curves share, once
    return np.stack([pen[keep], force[keep]])


def pad_curve(curve, n: int, name: str = "curve") -> np.ndarray:
    """The same piecewise-linear curve on ``n`` points: midpoints are inserted into the longest segments
    (a point on a segment changes neither the curve nor its extrapolation).  Curves that batch together
    need the same number of points.

    Raises:
      ParamError: a malformed curve, or ``n`` below its number of points.

    Example:
      >>> pad_curve(((0, 0.02), (0, 1000)), 3).tolist()   # a midpoint on the one segment
      [[0.0, 0.01, 0.02], [0.0, 500.0, 1000.0]]
    """
    c = check_curve(curve, name)
    if not isinstance(n, (int, np.integer)) or n < c.shape[1]:
        raise ParamError(f"n must be an integer >= the {c.shape[1]} points of {name}, got {n!r}")
    x, y = c
    while len(x) < n:
        i = int(np.argmax(np.diff(x)))
        x = np.insert(x, i + 1, 0.5 * (x[i] + x[i + 1]))
        y = np.insert(y, i + 1, 0.5 * (y[i] + y[i + 1]))
    return np.stack([x, y])


def tissue_curve(stiffness: float, thickness: float,
                 bottom_stiffness: float = float(C.BUNKETORP_TISSUE_BOTTOM_STIFFNESS)) -> np.ndarray:
    """A soft-tissue layer: linear at ``stiffness`` [N/m] until compressed through its ``thickness`` [m],
    then ``bottom_stiffness`` [N/m] (bone).  Returns the ``(2, 3)`` curve.

    Example:
      >>> tissue_curve(1e5, 0.01, 1e7).tolist()   # 100 N/mm through 10 mm, then the bone's 10 kN/mm
      [[0.0, 0.01, 0.011], [0.0, 1000.0, 11000.0]]
    """
    for name, v, unit in (("stiffness", stiffness, "N/m"), ("thickness", thickness, "m"),
                          ("bottom_stiffness", bottom_stiffness, "N/m")):
        if np.ndim(v) != 0:
            raise ParamError(f"{name} must be a number, got {v!r}")
        check_range(name, v, 0.0, unit=unit, low_open=True)
    f1 = stiffness * thickness
    over = BOTTOM_POINT_FRACTION * thickness   # any point on the bone line gives the same (extrapolated) curve
    return np.array([[0.0, thickness, thickness + over], [0.0, f1, f1 + bottom_stiffness * over]])
