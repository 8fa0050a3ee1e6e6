"""Knee-ligament strains under an imposed shear, bending and axial compression.

The femur is held; the tibia is moved relative to it, and each ligament is the straight line
between its femoral and tibial attachments (``anatomy.ligament_geometry``).

Frame and signs (``anatomy``, ``metrics.knee_shear_and_bending``): the knee frame of
the struck left leg, origin at the knee centre, x medial (world +x, the direction in which the
vehicle pushes), y anterior, z superior.  An attachment ``p`` of the tibia moves to::

    p' = c + R_y(theta) (p - c) + (s, 0, u)

* ``s``, the **shear** (m): the tibia's translation in +x relative to the femur (
  positive when the tibia moves in +x, the impact direction), applied after the rotation, i.e.
  the displacement of the rotation centre ``c``;
* ``theta``, the **bending angle** (rad): a rotation about +y, valgus positive (the model's
  ``knee_valgus`` hinge: it moves the ankle laterally and opens the medial side of the joint);
* ``u``, the **axial compression** (m): the tibia's translation in +z, towards the femur;
* ``c``, the **rotation centre**, on the tibial plateau under a femoral condyle: under the
  lateral condyle for valgus (``theta > 0``), under the medial condyle for varus (``theta < 0``;
  at ``theta = 0`` the two agree).  The condyles are those of ``model.build``: centres
  ``CONDYLE_SPACING / 2`` (seed 002: 50 mm apart) either side of the knee centre at y = 0, on the
  plateau plane at ``anatomy.plateau_height`` (the height of the Lenhart ACL footprint).

The translations are along the femur (knee) frame axes, as the model's knee slides.

**Strain** follows the repo's definition (``loads.limb_forces``, ``forces.ligament_force``):
``e = L / l0 - 1`` with ``l0`` the ligament's *untensed rest length* (``LigamentGeometry.rest_length``:
seed 002 Table 1 for ``wittek2000``), not its length in the unloaded pose.  In the unloaded pose
(zero shear, bending and compression) every ``wittek2000`` ligament is at seed 002's 5 %
pre-elongation (``LIG_PRESTRAIN``), so the 25 % rupture strain (``LIG_RUPTURE_STRAIN``) is reached at
``1.25 / 1.05 - 1 = 19 %`` elongation from the unloaded length.

Reported ligaments are those of ``anatomy.REPORTED_LIGAMENTS``, under the names of the result
columns (``LIGAMENT_COLUMNS``): ACL, PCL, LCL, MCL (the anterior/superficial bundle, seed
002's AMCL) and PMCL (the posterior oblique bundle).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model import anatomy
from mjxleg.model.anatomy import LIGAMENT_COLUMNS
from mjxleg.model.vocabulary import LigamentSet

CROSSING_GRID = 601     # definition: samples of the bracketing grid of find_crossings (0.1 mm over +/-30 mm)
CROSSING_XTOL = 1e-10   # definition: absolute tolerance of each refined root (units of x)
# model ligament name -> reported name (the result-column prefix, upper case: AMCL is the "MCL")
REPORT_NAMES = {k.upper(): v.upper() for k, v in LIGAMENT_COLUMNS.items()}


@dataclasses.dataclass(frozen=True)
class KneeGeometry:
    """Ligament attachments and rotation centres of one knee, in the knee frame (m).

    Attributes:
      names: reported ligament names (``REPORT_NAMES``), e.g. ``("ACL", "PCL", "LCL", "MCL", "PMCL")``.
      femur: (nlig, 3) femoral attachments.
      tibia: (nlig, 3) tibial attachments in the unloaded pose.
      rest_length: (nlig,) untensed lengths ``l0`` (strain reference).
      lateral_centre: (3,) rotation centre for valgus, on the plateau under the lateral condyle.
      medial_centre: (3,) rotation centre for varus, on the plateau under the medial condyle.
      source: where the geometry comes from.
    """

    names: tuple
    femur: np.ndarray
    tibia: np.ndarray
    rest_length: np.ndarray
    lateral_centre: np.ndarray
    medial_centre: np.ndarray
    source: str

    @property
    def unloaded_length(self) -> np.ndarray:
        """(nlig,) lengths at zero shear, bending and compression (m)."""
        return np.linalg.norm(self.tibia - self.femur, axis=-1)

    def index(self, name: str) -> int:
        """Position of ligament ``name`` in ``names``."""
        if name not in self.names:
            raise ParamError(f"ligament must be one of {self.names}, got {name!r}")
        return self.names.index(name)


def rotation_centres(anthro: C.Anthropometry) -> tuple[np.ndarray, np.ndarray]:
    """(lateral, medial) rotation centres (m, knee frame): the points of the tibial plateau under the
    femoral condyle centres of ``model.build`` (x = -/+ ``CONDYLE_SPACING / 2``, y = 0,
    z = ``anatomy.plateau_height``)."""
    half = 0.5 * float(C.CONDYLE_SPACING)
    z = anatomy.plateau_height(anthro)
    return np.array([-half, 0.0, z]), np.array([half, 0.0, z])


def knee_geometry(anthropometry: str = C.AnthropometryName.US50M, ligament_set: str = LigamentSet.WITTEK2000,
                  ligaments: tuple = anatomy.REPORTED_LIGAMENTS) -> KneeGeometry:
    """The knee of ``anthropometry`` (``constants.ANTHROPOMETRIES``) with ``ligament_set``'s sites.

    Args:
      anthropometry: ``"us50m"`` or ``"cn50m"``.
      ligament_set: ``"wittek2000"`` (seed 002) or ``"lenhart2015"`` (``anatomy.ligament_geometry``).
      ligaments: model ligament names to keep (default the five named ligaments, no capsule).

    Raises:
      ParamError: an unknown anthropometry, ligament set or ligament.
    """
    an = C.ANTHROPOMETRIES[C.AnthropometryName.check("anthropometry", anthropometry)]
    g = anatomy.ligament_geometry(an, LigamentSet.check("ligament_set", ligament_set))
    bad = [n for n in ligaments if n not in g.names]
    if bad:
        raise ParamError(f"ligaments must be among {g.names}, got {bad}")
    idx = [g.names.index(n) for n in ligaments]
    lat, med = rotation_centres(an)
    return KneeGeometry(tuple(REPORT_NAMES.get(n, n) for n in ligaments), g.femur[idx], g.tibia[idx],
                        g.rest_length[idx], lat, med,
                        f"{g.source}; {anthropometry}; rotation centres under the model's condyles")


def rot_y(theta) -> np.ndarray:
    """Rotation matrices about +y, ``(..., 3, 3)``: valgus positive, as the model's knee hinge."""
    c, s = np.cos(theta), np.sin(theta)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def tibia_points(points: np.ndarray, shear, bending, compression, lateral_centre: np.ndarray,
                 medial_centre: np.ndarray) -> np.ndarray:
    """Tibial points after the imposed motion ``p' = c + R_y(theta)(p - c) + (s, 0, u)``.

    Args:
      points: (n, 3) tibial points in the unloaded pose (m, knee frame).
      shear: ``s`` (m), any shape ``B`` (broadcast with the others).
      bending: ``theta`` (rad), valgus positive.
      compression: ``u`` (m), tibia towards the femur.
      lateral_centre, medial_centre: (3,) rotation centres for valgus / varus (m).

    Returns:
      (*B, n, 3) moved points (m).
    """
    s, th, u = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (shear, bending, compression)))
    c = np.where((th >= 0)[..., None], np.asarray(lateral_centre, float), np.asarray(medial_centre, float))
    p = np.asarray(points, float)
    R = rot_y(th)
    rel = p - c[..., None, :]                                   # (*B, n, 3)
    moved = c[..., None, :] + np.einsum("...ij,...nj->...ni", R, rel)
    offset = np.stack([s, np.zeros_like(s), u], -1)[..., None, :]
    return moved + offset


def ligament_lengths(kg: KneeGeometry, shear, bending, compression) -> np.ndarray:
    """Straight-line lengths (m), ``(*B, nlig)``, of ``kg``'s ligaments under the imposed motion
    (``tibia_points``; shear and compression in m, bending in rad, broadcast to ``B``)."""
    t = tibia_points(kg.tibia, shear, bending, compression, kg.lateral_centre, kg.medial_centre)
    return np.linalg.norm(t - kg.femur, axis=-1)


def ligament_strain(kg: KneeGeometry, shear, bending, compression) -> np.ndarray:
    """Strains ``L / l0 - 1``, ``(*B, nlig)``, with ``l0`` the untensed rest length (module docstring)."""
    return ligament_lengths(kg, shear, bending, compression) / kg.rest_length - 1.0


def critical_shear_exact(kg: KneeGeometry, name: str, bending: float, compression: float,
                         strain: float) -> np.ndarray:
    """The shears (m) at which ligament ``name`` reaches ``strain``, in closed form.

    The shear adds ``s`` to the x component of the ligament vector ``a`` (tibia - femur attachment
    after bending and compression), so ``|a + s e_x| = (1 + strain) l0`` gives
    ``s = -a_x -/+ sqrt(((1 + strain) l0)^2 - a_y^2 - a_z^2)``.  Returns the 0 or 2 real roots,
    ascending (a tangent double root counts twice).  Used to check :func:`find_crossings`.
    """
    i = kg.index(name)
    a = tibia_points(kg.tibia[i:i + 1], 0.0, bending, compression, kg.lateral_centre, kg.medial_centre)[0]
    a = a - kg.femur[i]
    disc = ((1.0 + strain) * kg.rest_length[i]) ** 2 - a[1] ** 2 - a[2] ** 2
    if disc < 0:
        return np.array([])
    r = np.sqrt(disc)
    return np.array([-a[0] - r, -a[0] + r])


def find_crossings(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, level: float, *,
                   n: int = CROSSING_GRID, xtol: float = CROSSING_XTOL) -> np.ndarray:
    """Every ``x`` in ``[lo, hi]`` where ``f(x)`` crosses ``level``.

    ``f`` is sampled at ``n`` equally spaced points; each sign change of ``f - level`` between
    neighbours (or a sample exactly at the level) brackets a root, which Brent's method refines
    to ``xtol``.  Two roots closer than the grid spacing, or a tangency, can be missed; the
    ligament strains here are convex in the shear (the norm of an affine function), so they have
    at most two roots, far apart unless the ligament is just at its rupture strain.

    Args:
      f: a vectorised function of ``x`` (an array of samples -> an array of values).
      lo, hi: the search interval, ``lo < hi``.
      level: the value to cross.
      n: number of samples (>= 2).
      xtol: absolute tolerance of each root.

    Returns:
      The roots, ascending (empty when there is none).
    """
    from scipy.optimize import brentq

    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ParamError(f"the search interval must be finite with lo < hi, got lo={lo!r}, hi={hi!r}")
    if not (isinstance(n, int) and n >= 2):
        raise ParamError(f"n must be an integer >= 2, got {n!r}")
    x = np.linspace(lo, hi, n)
    g = np.asarray(f(x), dtype=float) - level
    if g.shape != x.shape:
        raise ParamError(f"f must return one value per sample, got shape {g.shape} for {x.shape}")
    roots = list(x[g == 0.0])
    for k in np.flatnonzero(g[:-1] * g[1:] < 0):
        roots.append(brentq(lambda v: float(np.asarray(f(np.array([v])))[0]) - level, x[k], x[k + 1], xtol=xtol))
    return np.array(sorted(roots))


def critical_shears(kg: KneeGeometry, name: str, bending: float, compression: float, strain: float,
                    shear_limit: float) -> np.ndarray:
    """Signed shears (m) within ``+/- shear_limit`` at which ligament ``name`` reaches ``strain``
    at the given bending (rad) and compression (m): :func:`find_crossings` of ``ligament_strain``."""
    i = kg.index(name)
    return find_crossings(lambda s: ligament_strain(kg, s, bending, compression)[..., i],
                          -shear_limit, shear_limit, strain)


def critical_bendings(kg: KneeGeometry, name: str, shear: float, compression: float, strain: float,
                      bending_limit: float) -> np.ndarray:
    """Bending angles (rad) within ``+/- bending_limit`` at which ligament ``name`` reaches ``strain``
    at the given shear and compression (m)."""
    i = kg.index(name)
    return find_crossings(lambda b: ligament_strain(kg, shear, b, compression)[..., i],
                          -bending_limit, bending_limit, strain)


def reduced_pose(knee_q: np.ndarray, kg: KneeGeometry) -> dict:
    """The imposed-motion parameters closest to a model knee pose.

    The model places the tibia at ``t + R p`` with ``t = q[0:3]`` and ``R = R_y(q3) R_x(q4) R_z(q5)``
    about the knee centre (``knee.knee_pose``).  Dropping flexion ``q4`` and axial rotation
    ``q5``, ``t + R_y(theta) p = c + R_y(theta)(p - c) + d`` with ``d = t - c + R_y(theta) c``, so
    the shear is ``d_x`` and the compression ``d_z`` about the same rotation centre ``c`` as
    :func:`tibia_points`; ``d_y`` (anterior drawer) has no counterpart here and is returned apart.

    Args:
      knee_q: (..., 6) knee DOFs (``model.KNEE_JOINTS``: slides x, y, z (m), valgus, flexion,
        axial rotation (rad)).

    Returns:
      dict of arrays ``(...)``: ``shear``, ``bending``, ``compression``, ``drawer`` (m, rad) and the
      dropped ``flexion``, ``axial_rotation`` (rad).
    """
    q = np.asarray(knee_q, dtype=float)
    th = q[..., 3]
    c = np.where((th >= 0)[..., None], kg.lateral_centre, kg.medial_centre)
    d = q[..., :3] - c + np.einsum("...ij,...j->...i", rot_y(th), c)
    return dict(shear=d[..., 0], bending=th, compression=d[..., 2], drawer=d[..., 1], flexion=q[..., 4],
                axial_rotation=q[..., 5])
