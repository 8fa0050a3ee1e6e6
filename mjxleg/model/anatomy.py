"""Knee ligament attachment geometry from the Lenhart et al. 2015 knee.

The bundles in ``mjxleg/model/data/knee_ligaments_lenhart2015.csv`` (extracted from
OpenSim-JAM ``lenhart2015.osim``; see ``mjxleg/model/data/README.md``) are grouped into
the ligaments of seed 002 (ACL, PCL, LCL, AMCL, PMCL and a 4-element capsule),
averaged per group, mirrored to the struck left leg and scaled to the
anthropometry.

Frames: OpenSim's right knee has x anterior, y superior, z lateral, origin in
``femur_distal_r`` (= ``tibia_proximal_r`` in the default pose).  mjxleg's
knee frame for the left leg has x medial (the direction the vehicle pushes),
y anterior, z superior, so ``(x, y, z)_osim -> (-z, x, y)``.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from mjxleg import constants as C
from mjxleg.model import data
from mjxleg.model.vocabulary import LigamentSet

LENHART_CSV = "knee_ligaments_lenhart2015.csv"

# seed 002 ligament -> Lenhart bundle name prefixes.  The capsule is four belt elements in
# seed 002; we use the four outermost non-crossing posterior-capsule bundles.
LIGAMENT_GROUPS = {
    "ACL": ("ACLam", "ACLpl"),
    "PCL": ("PCLal", "PCLpm"),
    "LCL": ("LCL",),
    "AMCL": ("MCLs",),
    "PMCL": ("MCLp",),
    "CAP1": ("pCAP1",),
    "CAP2": ("pCAP2",),
    "CAP3": ("pCAP7",),
    "CAP4": ("pCAP8",),
}
LIGAMENTS = tuple(LIGAMENT_GROUPS)
REPORTED_LIGAMENTS = ("ACL", "PCL", "LCL", "AMCL", "PMCL")



def _csv_path() -> Path:
    return data.path(LENHART_CSV)


def load_bundles() -> list[dict]:
    """Rows of the Lenhart CSV as dicts (SI units)."""
    with open(_csv_path(), newline="") as f:
        return list(csv.DictReader(f))


def osim_to_knee(p: np.ndarray) -> np.ndarray:
    """Map OpenSim right-knee coordinates to mjxleg's left-knee frame (x medial, y ant., z sup.)."""
    p = np.asarray(p, dtype=float)
    return np.stack([-p[..., 2], p[..., 0], p[..., 1]], axis=-1)


def scale_factor(anthro: C.Anthropometry) -> float:
    """Isotropic scale from the Lenhart (young adult female) knee to ``anthro``.

    The ratio of thigh lengths (hip to knee centre): ``anthro.thigh_length / 374.18 mm``.
    """
    return anthro.thigh_length / float(C.LENHART_KNEE_FROM_HIP)


@dataclasses.dataclass(frozen=True)
class LigamentGeometry:
    """Attachment sites in the knee frame (m) and the untensed length of each ligament."""

    names: tuple
    femur: np.ndarray       # (nlig, 3), knee frame, attached to the femur
    tibia: np.ndarray       # (nlig, 3), knee frame, attached to the tibia
    rest_length: np.ndarray  # (nlig,)
    anatomical_length: np.ndarray  # (nlig,) length of the scaled published geometry
    stiffness: np.ndarray   # (nlig,) N per unit strain
    source: str


def _slide_to_length(fem: np.ndarray, tib: np.ndarray, length: np.ndarray, target: np.ndarray):
    """The (n, 3) sites ``fem``, ``tib`` (now ``length`` apart) slid along their lines, midpoint and direction kept,
    to ``target`` apart."""
    mid = 0.5 * (fem + tib)
    u = (fem - tib) / length[:, None]
    return mid + 0.5 * target[:, None] * u, mid - 0.5 * target[:, None] * u


def ligament_geometry(anthro: C.Anthropometry, parameter_set: str = LigamentSet.WITTEK2000) -> LigamentGeometry:
    """Ligament sites and rest lengths for one anthropometry.

    Args:
      anthro: the leg anthropometry (sets the scale).
      parameter_set: ``"wittek2000"`` (seed 002: Table 1 untensed lengths, 5 % pre-elongation,
        1000 N per 10 % for every ligament), ``"lenhart2015"`` (the published slack lengths and
        summed bundle stiffnesses, scaled) or ``"vivaplus"`` (the ACL, PCL, LCL and MCL of the VIVA+ model:
        its reported lengths, pretension and the last slope of its force-elongation curves,
        ``constants.LIG_*_VIVAPLUS``, placed on Lenhart's attachment lines as ``wittek2000`` places seed 002's;
        Lenhart's posterior oblique bundle and capsule as in ``lenhart2015``).

    For ``wittek2000`` the published attachment line of each ligament keeps its midpoint and
    direction, and its two sites are moved along it so that the initial length is
    ``(1 + 5 %) x`` the Table 1 length.  The capsule, which Table 1 omits, keeps its anatomical
    length with 5 % pre-elongation.

    Raises:
      ParamError: ``parameter_set`` is not a ``vocabulary.LigamentSet``.
    """
    parameter_set = LigamentSet.check("ligament_set", parameter_set)
    rows = load_bundles()
    s = scale_factor(anthro)
    fem, tib, l0_pub, k_pub, names = [], [], [], [], []
    for lig, prefixes in LIGAMENT_GROUPS.items():
        sel = [r for r in rows if r["name"].rstrip("0123456789") in prefixes or r["name"] in prefixes]
        if not sel:
            raise RuntimeError(f"no Lenhart bundle for ligament {lig}")
        p1 = np.array([[float(r["P1_x_m"]), float(r["P1_y_m"]), float(r["P1_z_m"])] for r in sel])
        p2 = np.array([[float(r["P2_x_m"]), float(r["P2_y_m"]), float(r["P2_z_m"])] for r in sel])
        fem.append(osim_to_knee(p1.mean(0)) * s)
        tib.append(osim_to_knee(p2.mean(0)) * s)
        l0_pub.append(np.mean([float(r["slack_length_m"]) for r in sel]) * s)
        k_pub.append(sum(float(r["linear_stiffness_N_per_strain"]) for r in sel))
        names.append(lig)
    fem, tib = np.array(fem), np.array(tib)
    anat = np.linalg.norm(fem - tib, axis=1)
    pre = float(C.LIG_PRESTRAIN)
    if parameter_set == LigamentSet.WITTEK2000:
        rest = np.array([float(C.LIG_REST_LENGTH_SEED002[n]) if n in C.LIG_REST_LENGTH_SEED002
                         else anat[i] / (1 + pre) for i, n in enumerate(names)])
        fem, tib = _slide_to_length(fem, tib, anat, rest * (1 + pre))
        stiff = np.full(len(names), float(C.LIG_STIFFNESS))
        src = "seed 002 Table 1 lengths + 5 % pre-elongation on Lenhart 2015 attachment lines"
    elif parameter_set == LigamentSet.LENHART2015:
        rest = np.array(l0_pub)
        stiff = np.array(k_pub)
        src = "Lenhart et al. 2015 bundle slack lengths and stiffnesses (group means / sums), scaled"
    else:   # LigamentSet.VIVAPLUS
        rest, stiff = np.array(l0_pub), np.array(k_pub)
        # VIVA+'s four ligaments; the MCL's posterior oblique bundle and the capsule stay Lenhart's, as above
        viva = [i for i, n in enumerate(names) if n in C.LIG_REST_LENGTH_VIVAPLUS]
        rest[viva] = [float(C.LIG_REST_LENGTH_VIVAPLUS[names[i]]) for i in viva]
        pre_viva = np.array([float(C.LIG_PRESTRAIN_VIVAPLUS[names[i]]) for i in viva])
        fem[viva], tib[viva] = _slide_to_length(fem[viva], tib[viva], anat[viva], rest[viva] * (1 + pre_viva))
        stiff[viva] = [float(C.LIG_STIFFNESS_VIVAPLUS[names[i]]) * 1e3 * rest[i] for i in viva]
        src = ("VIVA+ ACL, PCL, LCL and MCL (reported lengths, Adouni 2020 pretension, Kunitomi 2017 stiffness) on "
               "Lenhart 2015 attachment lines; Lenhart's other bundles")
    return LigamentGeometry(tuple(names), fem, tib, rest, anat, stiff, src)


def plateau_height(anthro: C.Anthropometry) -> float:
    """Height of the tibial plateau relative to the knee centre, in the knee frame (m)."""
    return float(C.TIBIAL_PLATEAU_Y_LENHART) * scale_factor(anthro)


# ligament keys in the metrics -> column prefix.  MCL is the superficial (anterior) MCL, as the
# MCL of seed 004; PMCL is the posterior oblique part.
LIGAMENT_COLUMNS = {"amcl": "mcl", "acl": "acl", "pcl": "pcl", "lcl": "lcl", "pmcl": "pmcl"}
