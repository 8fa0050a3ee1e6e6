"""Every physical constant of mjxleg, once, with its unit and its source.

Values are SI (m, kg, s, N, N·m, rad) unless the unit says otherwise.  Each
entry is a :class:`Constant`; ``float(C)`` gives the number.  Where no primary
source was available the source string starts with ``ASSUMPTION`` and says
what the number rests on; those are the first candidates for calibration
(``mjxleg.calibrate``), never for hand tuning.

Seed files are the studies in the seed papers (``docs/references.md``):

* seed 000 -- Kajzer/Yang et al., "Development and validation of a
  mathematical breakable leg model" (fracturable joint, Bunketorp tests).
* seed 002 -- Wittek, Ishikawa, Matsui, Konosu, "Validation and parameter
  study of a multi-body model ... knee joint responses in lateral impacts"
  (JARI; Kajzer shearing/bending rigs).
* seed 004 -- Ma, Mao, Li, Yan, Mo, "Could an isolated human body lower limb
  model predict leg biomechanical response of Chinese pedestrians...",
  Acta Bioeng. Biomech. 22(3), 2020.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from types import MappingProxyType

from mjxleg.errors import ParamError


@dataclasses.dataclass(frozen=True)
class Constant:
    """A physical constant: value, SI unit and where the value comes from."""

    value: float
    unit: str
    source: str

    def __float__(self) -> float:
        return float(self.value)


def _c(value: float, unit: str, source: str) -> Constant:
    return Constant(float(value), unit, source)


class Choice(enum.StrEnum):
    """A closed set of names (a Scenario field's vocabulary).  Each member is its string: it compares, hashes
    and formats as its value, so code writes the member and files, tables and messages keep the strings."""

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """The members' values, as plain strings, in declaration order."""
        return tuple(m.value for m in cls)

    @classmethod
    def check(cls, field: str, value) -> str:
        """``value`` (a member or its string) as a plain string.

        Raises:
          ParamError: ``value`` is none of the names, naming ``field`` and the allowed names.
        """
        if not (isinstance(value, str) and value in cls.values()):
            raise ParamError(f"{field} must be one of {cls.values()}, got {value!r}")
        return str(value)


KMH = _c(1.0 / 3.6, "m/s per km/h", "definition")
G0 = _c(9.80665, "m/s^2", "standard gravity, CGPM 1901")

# --------------------------------------------------------------------------
# Knee (seed 002 unless stated)
# --------------------------------------------------------------------------
CONDYLE_SPACING = _c(0.050, "m", "seed 002, Knee joint model: centres of condyle ellipsoids 50 mm apart")
EMINENCE_HEIGHT = _c(0.005, "m", "seed 002, Knee joint model: tibial eminence height 5 mm")
EMINENCE_HALF_WIDTH = _c(
    0.008, "m",
    "ASSUMPTION: base of each eminence plane 8 mm from the knee midline (seed 002 gives only the height; "
    "intercondylar eminence width ~15 mm in adult tibiae)")
CONDYLE_STIFFNESS = _c(500e3, "N/m", "seed 002, Knee joint model: condyle-plateau contact 500 N/mm")
CONDYLE_DAMPING = _c(
    500.0, "N s/m",
    "ASSUMPTION: ~20 % of critical damping of 500 N/mm against a ~3 kg shank (2*0.2*sqrt(5e5*3))")
CONDYLE_RADIUS = _c(
    0.020, "m",
    "ASSUMPTION: frontal-plane radius of the femoral condyles ~20 mm (the source list, docs/references.md, lists "
    "condyle radii as unsourced; Kurosawa et al. 1985 report posterior condyle radii of ~20 mm)")
KNEE_ROT_DAMPING = _c(
    0.5, "N m s/rad",
    "ASSUMPTION: small passive damping of the three knee rotations, for numerical regularity")
KNEE_SOFT_TISSUE_TRANS = _c(
    2.0e4, "N/m",
    "ASSUMPTION: muscles, tendons and skin crossing the knee as a weak linear restraint of the three knee "
    "translations (20 N/mm, ~5 % of one ligament); keeps a knee whose ligaments have all ruptured together")
KNEE_SOFT_TISSUE_ROT = _c(
    20.0, "N m/rad",
    "ASSUMPTION: same soft-tissue restraint on the three knee rotations (linear part)")
KNEE_SOFT_TISSUE_ROT3 = _c(
    500.0, "N m/rad^3",
    "ASSUMPTION: cubic hardening of the knee soft tissue (skin, pes anserinus, gastrocnemius): 82 N m at 30 deg, "
    "600 N m at 60 deg; bounds the bending of a knee whose ligaments have all ruptured. Calibrate against "
    "post-rupture PMHS bending angles (seed 002 Fig. 16) before trusting results after rupture")
KNEE_MUSCLE_TONE = _c(
    1.0, "1", "definition: scale of the knee's soft-tissue restraint (KNEE_SOFT_TISSUE_*, muscle tone) in a living "
    "pedestrian (Params.knee_muscle_tone); 0 in the rigs of PMHS specimens, which have no muscle tone (active muscle "
    "raised an FE knee's lateral bending stiffness by 58 %, Soni et al. 2009; tensed muscles raised living knees' "
    "varus-valgus stiffness 2-4 x, Markolf et al. 1978)")
KNEE_TRANS_DAMPING = _c(
    20.0, "N s/m",
    "ASSUMPTION: small passive damping of the three knee translations, for numerical regularity")

LIG_PRESTRAIN = _c(0.05, "1", "seed 002: initial elongation 5 % of the untensed length, all ligaments")
LIG_STIFFNESS = _c(1000.0 / 0.10, "N per unit strain",
                   "seed 002 Fig. 2b: about 1000 N per 10 % elongation, all ligaments")
LIG_DAMPING = _c(250.0, "N s/m", "seed 002: ligament viscous damping 250 Ns/m (after Woo et al. 1997)")
LIG_RUPTURE_STRAIN = _c(0.25, "1", "seed 002: rupture at 25 % strain (average of Kennedy et al. 1976)")
LIG_TOE_STRAIN = _c(0.06, "1", "Blankevoort et al. 1991 (J Biomech Eng 113:263), toe-region strain 0.06")
LIG_DAMAGE_WIDTH = _c(
    0.002, "1",
    "ASSUMPTION: sigmoid temperature of the rupture mask; small for reporting (0.2 % strain)")

# seed 002 Table 1: lengths of the untensed ligaments
LIG_REST_LENGTH_SEED002 = MappingProxyType({
    "ACL": _c(0.025, "m", "seed 002 Table 1"),
    "PCL": _c(0.035, "m", "seed 002 Table 1"),
    "LCL": _c(0.055, "m", "seed 002 Table 1"),
    "AMCL": _c(0.065, "m", "seed 002 Table 1"),
    "PMCL": _c(0.065, "m", "seed 002 Table 1"),
})

# The "vivaplus" ligament set (model.anatomy): the VIVA+ open human body model's knee ligaments (its
# documentation and model/common/vivaplus-materials.k, LGPL; shared/sources.md) on Lenhart 2015's attachment lines.
_VIVA_DOC = "VIVA+ model documentation (secondary, citing the literature; shared/sources.md)"
_VIVA_K = "VIVA+ vivaplus-materials.k after Kunitomi et al. 2017: slope of the curve's last segment"
LIG_REST_LENGTH_VIVAPLUS = MappingProxyType({
    "ACL": _c(0.0329, "m", f"{_VIVA_DOC}: ACL 32.9 mm (male)"),
    "PCL": _c(0.035, "m", f"{_VIVA_DOC}: PCL 32-38 mm; ASSUMPTION the midpoint"),
    "LCL": _c(0.0613, "m", f"{_VIVA_DOC}: LCL 61.3 mm (male)"),
    "AMCL": _c(0.0875, "m", f"{_VIVA_DOC}: MCL 87.5 mm"),
})
LIG_PRESTRAIN_VIVAPLUS = MappingProxyType({
    "ACL": _c(0.049, "1", "VIVA+ pretension after Adouni et al. 2020: ACL 4.9 %"),
    "PCL": _c(0.030, "1", "VIVA+ pretension after Adouni et al. 2020: PCL 3.0 %"),
    "LCL": _c(0.030, "1", "VIVA+ pretension after Adouni et al. 2020: LCL 3.0 %"),
    "AMCL": _c(0.033, "1", "VIVA+ pretension after Adouni et al. 2020: MCL 3.3 %"),
})
LIG_STIFFNESS_VIVAPLUS = MappingProxyType({   # N per mm of elongation; N per unit strain = this x 1000 x length
    "ACL": _c(169.0, "N/mm", f"{_VIVA_K}: aACL 6.18->1009, 15->2500 (mm->N)"),
    "PCL": _c(317.0, "N/mm", f"{_VIVA_K}: aPCL 10->1140, 15->2500 plus pPCL 10->550, 15->775 (mm->N)"),
    "LCL": _c(65.4, "N/mm", f"{_VIVA_K}: LCL 6.91->471, 15->1000 (mm->N)"),
    "AMCL": _c(119.8, "N/mm", f"{_VIVA_K}: MCL 6.23->449, 15->1500 (mm->N)"),
})

# Lenhart 2015 knee frames, see mjxleg/model/data/README.md
LENHART_KNEE_FROM_HIP = _c(
    0.37418, "m",
    "Lenhart et al. 2015 (J Biomech Eng 137:081008) via OpenSim-JAM lenhart2015.osim: femur_distal_r "
    "origin 374.18 mm below the hip centre (docs/references.md)")

# --------------------------------------------------------------------------
# Anthropometry
# --------------------------------------------------------------------------
DELEVA = "de Leva 1996, J Biomech 29:1223, Table 4 (male)"


class AnthropometryName(Choice):
    """The keys of ``ANTHROPOMETRIES``."""

    CN50M = "cn50m"
    US50M = "us50m"


@dataclasses.dataclass(frozen=True)
class Anthropometry:
    """One leg anthropometry. Lengths in m, masses in kg."""

    name: str
    body_mass: float
    stature: float
    knee_height: float      # ground to knee joint centre
    thigh_length: float     # hip to knee joint centre
    shank_length: float     # knee joint centre to lateral malleolus
    foot_length: float
    thigh_mass: float
    shank_mass: float
    foot_mass: float
    thigh_com: float        # fraction of length from proximal end
    shank_com: float
    foot_com: float
    thigh_rg: tuple          # radii of gyration / length (sagittal, transverse, longitudinal)
    shank_rg: tuple
    foot_rg: tuple
    source: str

    @property
    def hip_height(self) -> float:
        return self.knee_height + self.thigh_length

    @property
    def ankle_height(self) -> float:
        return self.knee_height - self.shank_length


_US_BODY = 73.0
US50M = Anthropometry(
    name=AnthropometryName.US50M.value,
    body_mass=_US_BODY, stature=1.741,
    knee_height=0.493,
    thigh_length=0.4222, shank_length=0.4340, foot_length=0.2581,
    thigh_mass=0.1416 * _US_BODY, shank_mass=0.0433 * _US_BODY, foot_mass=0.0137 * _US_BODY,
    thigh_com=0.4095, shank_com=0.4459, foot_com=0.4415,
    thigh_rg=(0.329, 0.329, 0.149), shank_rg=(0.255, 0.249, 0.103), foot_rg=(0.257, 0.245, 0.124),
    source=f"{DELEVA}; knee height 493 mm from seed 004 Sec. 1 (US 50th male)",
)

_CN_BODY = 69.7
_CN_SCALE = 0.442 / 0.493
CN50M = Anthropometry(
    name=AnthropometryName.CN50M.value,
    body_mass=_CN_BODY, stature=1.713,
    knee_height=0.442,
    thigh_length=0.4222 * 1.713 / 1.741, shank_length=0.4340 * _CN_SCALE,
    foot_length=0.2581 * _CN_SCALE,
    thigh_mass=0.1416 * _CN_BODY, shank_mass=0.0433 * _CN_BODY, foot_mass=0.0137 * _CN_BODY,
    thigh_com=0.4095, shank_com=0.4459, foot_com=0.4415,
    thigh_rg=(0.329, 0.329, 0.149), shank_rg=(0.255, 0.249, 0.103), foot_rg=(0.257, 0.245, 0.124),
    source=("seed 004 Sec. 1-2.1: 1713 mm, 69.7 kg, knee height 442 mm. ASSUMPTION: segment lengths are "
            "de Leva's scaled by the knee-height ratio 442/493 and masses are de Leva's fractions of 69.7 kg "
            "(GB/T 17245-2004 not transcribed)"),
)

ANTHROPOMETRIES = MappingProxyType({a.name: a for a in (US50M, CN50M)})

# Bone sections of seed 004 Fig. 4, as fractions of segment length from the proximal joint.
FEMUR_SECTIONS = MappingProxyType({"femur_up": 0.25, "femur_mid": 0.50, "femur_low": 0.75})
TIBIA_SECTIONS = MappingProxyType({"tibia_up": 0.20, "tibia_midup": 0.40, "tibia_midlow": 0.60,
                                   "tibia_low": 0.80})
SECTION_SOURCE = ("seed 004 Fig. 4 names the sections; ASSUMPTION: their positions are at equal "
                  "intervals along each bone (the figure gives no coordinates)")

# Flexural rigidity of the long bones (the source list, docs/references.md, lists EI as unsourced).
TIBIA_EI = _c(270.0, "N m^2",
              "ASSUMPTION: E = 17 GPa cortical bone (Reilly & Burstein 1975) x I ~ 1.6e-8 m^4 tibial mid-shaft")
FEMUR_EI = _c(600.0, "N m^2",
              "ASSUMPTION: E = 17 GPa cortical bone (Reilly & Burstein 1975) x I ~ 3.5e-8 m^4 femoral mid-shaft")
# Bone failure (docs/references.md "Bone failure"): lateral-bending failure moments of PMHS long bones.
TIBIA_FAILURE_MOMENT = _c(291.0, "N m", "Kerrigan et al. SAE 2003-01-0895: tibia lateral bending 291 +/- 69 N m")
FEMUR_FAILURE_MOMENT = _c(382.0, "N m", "Kerrigan et al. SAE 2003-01-0895: femur lateral bending 382 +/- 103 N m")
FEMUR_CORTICAL_E_VIVA = _c(16.4e9, "Pa", "VIVA+ model documentation: femur cortical bone E = 16.4 GPa (*secondary*)")
FEMUR_CORTICAL_E_REILLY = _c(17.0e9, "Pa", "Reilly & Burstein 1975 (J Biomech 8:393): cortical bone E ~ 17 GPa")
FEMUR_CORTICAL_AREA = (_c(193e-6, "m^2", "VIVA+ model documentation: femoral cortical area 193 mm^2 (least, along the "
                          "shaft, its 50th-percentile female; *secondary*)"),
                       _c(372e-6, "m^2", "VIVA+ model documentation: femoral cortical area 372 mm^2 (most; "
                          "*secondary*)"))
FEMUR_SHAFT_OUTER_RADIUS = _c(
    0.014, "m", "ASSUMPTION: outer radius of the femoral mid-shaft ~14 mm (diameter ~28 mm, the width of the foam pad "
    "SAFER lays over it in the Ivarsson 2009 tests, constants.IVARSSON_FOAM_WIDTH)")
BONE_DAMPING_RATIO = _c(0.05, "1", "ASSUMPTION: 5 % of critical damping of each bending hinge")

# Flesh as wobbling masses (Scenario(flesh="wobbling"), model.build): each bone piece keeps the rigid share of
# its mass and carries the rest on a lateral spring-damper (a slide along the piece's x, the impact direction).
WOBBLING_MASS_FRACTION = _c(
    0.5, "1", "Nigg & Herzog, Biomechanics of the Musculo-skeletal System (secondary, sources.md 'Flesh as wobbling "
    "masses'): about half of the thigh's and the shank's mass is in the rigid part")
WOBBLING_FREQUENCY = _c(
    15.0, "Hz", "ASSUMPTION: natural frequency of each wobbling mass on its piece; soft-tissue vibrations of the "
    "thigh and shank are reported at about 10-50 Hz, lower for relaxed muscle (no source in sources.md)")
WOBBLING_DAMPING_RATIO = _c(
    0.3, "1", "ASSUMPTION: damping ratio of each wobbling mass on its piece (soft-tissue vibrations die out within "
    "a few cycles; no source in sources.md)")

# Seed 000's fracturable joint (Sec. "Modelling fracturable joint", Figs. 2-3).  The force-duration
# characteristic is Viano's (1977) femur criterion, F = 23.14 kN - 0.71 kN/ms * t for t < 20 ms, then
# 8.9 kN (docs/references.md "Bone failure", marked *verify*): a force F breaks the bone after acting
# T(F) = (F_instant - F) / slope, never below F_floor.  Seed 000 Fig. 3b's own curve is not given
# in numbers.  The tibia curve is an ASSUMPTION: Viano's shape scaled by the tibia/femur
# lateral-bending failure moments (Kerrigan et al. 2003: 291 / 382 = 0.76), to be calibrated.
FEMUR_FRACTURE_FORCE_INSTANT = _c(23140.0, "N", "Viano 1977 femur criterion intercept 23.14 kN (docs/references.md)")
FEMUR_FRACTURE_FORCE_FLOOR = _c(8900.0, "N", "Viano 1977 femur criterion: 8.9 kN for t >= 20 ms (docs/references.md)")
FRACTURE_FORCE_SLOPE = _c(710.0e3, "N/s", "Viano 1977 femur criterion slope 0.71 kN/ms (docs/references.md)")
TIBIA_FRACTURE_FORCE_INSTANT = _c(
    17630.0, "N", "ASSUMPTION: Viano 1977 intercept x 291/382 (Kerrigan et al. 2003 tibia/femur moments)")
TIBIA_FRACTURE_FORCE_FLOOR = _c(
    6780.0, "N", "ASSUMPTION: Viano 1977 floor x 291/382; inside Kress & Porta's 1.19-7.07 kN tibia range")
FRACTURE_DECAY_TIME = _c(
    1.0e-3, "s", "ASSUMPTION: seed 000 Fig. 2b Delta T (not given in numbers): 1 ms from initiation to alpha = 0")
FRACTURE_ONSET_FORCE = _c(200.0, "N", "definition: a segment is loaded (its load time runs) above 200 N")
FRACTURE_FORCE_WIDTH = _c(
    20.0, "N", "definition: temperature of the loaded/floor masks (unloaded, the load time runs at 5e-5 of real time)")
FRACTURE_TIME_WIDTH = _c(1.0e-4, "s", "definition: temperature of the smooth initiation mask (one default step)")
FRACTURE_MOMENT_WIDTH = _c(2.0, "N m", "definition: temperature of the smooth moment-criterion mask")
FRACTURE_NEVER = _c(1.0, "s", "definition: breaking duration below the floor force (longer than any impact)")

# Seed 000 Table 1: ligament strain -> AIS of the ligament damage (after Butler et al. 1986).
LIG_AIS_STRAIN = (_c(0.12, "1", "seed 000 Table 1: 12 % strain, first sign of partial rupture (AIS 2)"),
                  _c(0.15, "1", "seed 000 Table 1: above 15 %, AIS 3- (reported as 3)"),
                  _c(0.20, "1", "seed 000 Table 1: 20 % and above, total rupture (AIS 3)"))
AIS_FEMUR_FRACTURE = _c(3, "AIS", "seed 000 Sec. 'Model validation': a femur fracture is AIS 3")
AIS_TIBIA_FRACTURE = _c(2, "AIS", "seed 000: a leg fracture is AIS 2 (3 if open, displaced or comminuted; we report 2)")
AIS_CONDYLE_FRACTURE = _c(3, "AIS", "seed 000: a condyle fracture is AIS 3")


# Flesh radii used for front-end contact (capsule radius of each segment).
THIGH_RADIUS = (_c(0.080, "m", "ASSUMPTION: ~50th male thigh circumference 0.50 m near the hip"),
                _c(0.072, "m", "ASSUMPTION: mid-thigh"), _c(0.064, "m", "ASSUMPTION: distal thigh"),
                _c(0.055, "m", "ASSUMPTION: knee circumference ~0.37 m"))
SHANK_RADIUS = (_c(0.050, "m", "ASSUMPTION: below knee"), _c(0.057, "m", "ASSUMPTION: calf circumference ~0.37 m"),
                _c(0.050, "m", "ASSUMPTION"), _c(0.042, "m", "ASSUMPTION"),
                _c(0.036, "m", "ASSUMPTION: ankle circumference ~0.23 m"))

BUTTOCK_SPHERE_RADIUS = _c(
    0.10, "m", "ASSUMPTION: the buttock mass as a uniform sphere of 100 mm radius at the hip centre (I = 0.4 m r^2)")
TIBIAL_PLATEAU_Y_LENHART = _c(
    -0.0212, "m",
    "derived from mjxleg/model/data/knee_ligaments_lenhart2015.csv: height of the ACL tibial footprint centroid "
    "(which lies on "
    "the plateau) in the Lenhart knee frame, unscaled")
FOOT_HEEL_FRACTION = _c(0.20, "1", "ASSUMPTION: the heel lies 20 % of the foot length behind the ankle joint")
FOOT_CONTACT_HALF_WIDTH = _c(0.035, "m", "ASSUMPTION: heel and forefoot contact points 35 mm medial and lateral")
FOOT_CONTACT_RADIUS = _c(0.010, "m", "ASSUMPTION: radius of the four foot-ground contact spheres")

ANKLE_STIFFNESS = _c(20.0, "N m/rad", "ASSUMPTION: weak passive ankle (inversion/eversion and flexion)")
ANKLE_DAMPING = _c(0.5, "N m s/rad", "ASSUMPTION")

# --------------------------------------------------------------------------
# Ground and foot
# --------------------------------------------------------------------------
GROUND_FRICTION = _c(0.2, "1", "seed 002: reference foot-ground friction 0.2; seed 004 standing set-up")
GROUND_STIFFNESS = _c(2.0e5, "N/m", "ASSUMPTION: shoe/heel pad ~200 N/mm per contact point")
GROUND_DAMPING = _c(1.0e3, "N s/m", "ASSUMPTION: ~ critical for 2 points under a 15 kg leg")
FRICTION_VEL_EPS = _c(0.01, "m/s", "ASSUMPTION: regularisation speed of Coulomb friction (tanh)")

# --------------------------------------------------------------------------
# Vehicle
# --------------------------------------------------------------------------
VEHICLE_MASS = _c(1400.0, "kg", "seed 004 (Ma et al. 2020): 1400 kg vehicle")
IMPACT_SPEED = _c(40.0 / 3.6, "m/s", "seed 004 Sec. 2.3 and EEVC WG17: 40 km/h")
MAX_IMPACT_SPEED = _c(
    60.0 / 3.6, "m/s", "ASSUMPTION (the declared domain, issue 35): 60 km/h, 1.5 x the 40 km/h of the references "
    "(seeds 002 and 004, Kajzer 20-40 km/h, Bunketorp 31 km/h, EEVC WG17 / Euro NCAP 40 km/h). Our front-end "
    "curves are tabulated to 120 mm and never bottom out: the default Shapes 0-3 crush 140-225 mm at 60 km/h in the "
    "isolated limb and Shape 0 passes MAX_FRONTEND_PENETRATION at 80 km/h (docs/performance.md#stability-over-the-"
    "declared-ranges)")
CAR_LEG_FRICTION = _c(0.3, "1", "ASSUMPTION: car-front to leg friction commonly taken as 0.3")
FRONTEND_DAMPING = _c(100.0, "N s/m", "ASSUMPTION: small viscous term on each front-end characteristic")
FRONTEND_DAMPING_RAMP = _c(
    0.005, "m",
    "ASSUMPTION: the front-end damper c pen_rate builds up linearly over the first 5 mm of penetration (a "
    "regularised Hunt & Crossley 1975, J Appl Mech 42:440: contact damping that grows with the penetration, so the "
    "force is continuous at first touch; a full c pen_rate at once made the peaks jump in the parameters). 5 mm is "
    "small next to the 100-150 mm crush and, at the 11 m/s closing speed, spans 0.45 ms: two steps of the largest "
    "timestep the bench tries (200 us), so first touch is resolved at every step we use; 2 mm gave peaks 1-1.5 % "
    "lower (docs/performance.md#continuous-in-the-parameters)")
FRONTEND_ELASTIC_FRACTION = _c(
    0.3, "1", "ASSUMPTION: unloading returns 30 % of the peak penetration (foam/plastic bumper hysteresis)")
INITIAL_GAP = _c(0.002, "m", "definition: bumper face 2 mm from the leg flesh at t = 0")


@dataclasses.dataclass(frozen=True)
class FrontEnd:
    """A vehicle front-end: three horizontal parts (bumper, BLE, lower bumper stiffener).

    Heights are those of each part's axis above the ground. ``*_setback`` is how far the part's
    front face lies behind the bumper's front face. Characteristics are loading curves
    (penetration [m] -> force [N]) of the combined part + flesh.
    """

    name: str
    bumper_height: float
    ble_height: float
    lbs_height: float
    ble_setback: float
    lbs_setback: float
    bumper_radius: float
    ble_radius: float
    lbs_radius: float
    bumper_curve: tuple
    ble_curve: tuple
    lbs_curve: tuple
    source: str


_PENETRATION = (0.0, 0.02, 0.05, 0.08, 0.12)
_BUMPER_F = (0.0, 1500.0, 4000.0, 7000.0, 15000.0)
_BLE_F = (0.0, 1000.0, 3000.0, 6000.0, 14000.0)
_LBS_F = (0.0, 1000.0, 3000.0, 6000.0, 14000.0)
_FE_SOURCE = ("BLE heights: seed 004 Sec. 4.2 (609, 664, 754, 869 mm). ASSUMPTION: bumper/LBS heights, "
              "setbacks and force-penetration curves are our own generic sedan-to-SUV values of the order of "
              "the European fleet corridors (Martinez et al. 2007, ESV 07-0341, not transcribed)")


def _frontend(name, ble, bumper, lbs, ble_setback):
    return FrontEnd(name=name, bumper_height=bumper, ble_height=ble, lbs_height=lbs,
                    ble_setback=ble_setback, lbs_setback=0.04,
                    bumper_radius=0.05, ble_radius=0.05, lbs_radius=0.02,
                    bumper_curve=(_PENETRATION, _BUMPER_F), ble_curve=(_PENETRATION, _BLE_F),
                    lbs_curve=(_PENETRATION, _LBS_F), source=_FE_SOURCE)


class FrontendName(Choice):
    """The keys of ``FRONTENDS``: seed 004's Shapes 0-3."""

    SHAPE0 = "shape0"
    SHAPE1 = "shape1"
    SHAPE2 = "shape2"
    SHAPE3 = "shape3"


FRONTENDS = MappingProxyType({fe.name: fe for fe in (
    _frontend(FrontendName.SHAPE0.value, ble=0.609, bumper=0.450, lbs=0.250, ble_setback=0.10),
    _frontend(FrontendName.SHAPE1.value, ble=0.664, bumper=0.490, lbs=0.280, ble_setback=0.12),
    _frontend(FrontendName.SHAPE2.value, ble=0.754, bumper=0.550, lbs=0.330, ble_setback=0.14),
    _frontend(FrontendName.SHAPE3.value, ble=0.869, bumper=0.620, lbs=0.400, ble_setback=0.16),
)})

# --------------------------------------------------------------------------
# Bunketorp car-front rig (seed 000)
# --------------------------------------------------------------------------
# Seed 000 validates its breakable-leg model against the leg-specimen tests of Bunketorp (1983) and
# Aldman et al. (1985): a leg with part of the pelvis, knee extended, a concentrated body mass on top,
# balanced upright and struck by a simulated car front (bumper, hood edge, hood top) at 31 km/h.
# The rig is Scenario(setup="standing"); mjxleg.rigs.bunketorp builds its Params from the values below.
# Curves are (penetration [m], force [N]) loading curves of the structure alone; the soft-tissue
# layers are combined with them in series (mjxleg.physics.curves.series).  The bumper curves are start
# values: their force scale is fitted by mjxleg.calibrate to seed 000 Table 3 (study bunketorp1983;
# the fitted values are in mjxleg/model/data/seed000_bunketorp_fit.csv), never tuned by hand.
BUNKETORP_SPEED = _c(31.0 / 3.6, "m/s", "seed 000 Sec. 'Model set-up of car-pedestrian impact' and Tables 3-6: 31 km/h")
BUNKETORP_BUMPER_HEIGHT_HIGH = _c(
    0.450, "m", "seed 000 Table 2: bumper level 450 mm (rigid-high, less rigid-high, soft-high)")
BUNKETORP_BUMPER_HEIGHT_LOWER = _c(0.325, "m", "seed 000 Table 2: bumper level 325 mm (less rigid-lower)")
BUNKETORP_HOOD_EDGE_HEIGHT = _c(0.800, "m", "seed 000 Table 2: hood edge level 800 mm in all four configurations")
BUNKETORP_HOOD_EDGE_SETBACK = _c(
    0.10, "m", "ASSUMPTION: hood edge 100 mm behind the bumper face (seed 000: the bumper lead was varied in the "
    "tests but is not given; ~100 mm is typical of a late-1970s sedan front such as the Pontiac LeMans of the tests)")
BUNKETORP_BODY_MASS = _c(
    22.0, "kg", "ASSUMPTION: seed 000 gives no number for the concentrated body mass; taken as the upper-body weight "
    "one leg carries in double stance: half of head + trunk + arms of a 73 kg 50th male (de Leva 1996 Table 4: "
    "0.0694 + 0.4346 + 2 x 0.0494 = 0.604 -> 44 kg / 2)")
BUNKETORP_CAR_MASS = _c(
    1400.0, "kg", "ASSUMPTION: the simulated car front runs on a heavy sled (mass not given); at 31 km/h its speed "
    "barely changes in 50 ms for any mass >> the 37 kg specimen, so the passenger-car value is used")
BUNKETORP_FRONTEND_DAMPING = _c(
    0.0, "N s/m", "seed 000 Fig. 6: the bumper characteristics are dynamic force-deformation relationships (rate "
    "effects included), so no viscous term is added: the generic FRONTEND_DAMPING (100 N s/m) would add c v = 0.86 kN "
    "per contact segment at first touch at 31 km/h, of the order of the 2.2-2.6 kN Table-3 peaks")
BUNKETORP_LIG_RUPTURE_STRAIN = _c(
    0.20, "1", "seed 000 Sec. 'Model set-up' and Table 1: 20 % calculated ligament strain corresponds to total "
    "rupture (instead of seed 002's 25 %)")
BUNKETORP_LEG_TISSUE_THICKNESS = _c(
    0.010, "m", "seed 000: 'a compliant layer of 10 mm on the leg was considered for effect of the soft tissue'")
BUNKETORP_THIGH_TISSUE_THICKNESS = _c(
    0.030, "m", "seed 000: 'a compliant layer of 30 mm was also taken into account for the effect of thigh soft "
    "tissue'")
BUNKETORP_LEG_TISSUE_STIFFNESS = _c(
    1.0e5, "N/m", "ASSUMPTION: stiffness of the 10 mm leg layer until it is compressed through: E A / h with "
    "E ~ 0.25 MPa (soft tissue at impact rates) over a 4000 mm^2 patch (the 60 mm tube of seed 000 x 70 mm)")
BUNKETORP_THIGH_TISSUE_STIFFNESS = _c(
    BUNKETORP_LEG_TISSUE_STIFFNESS.value * BUNKETORP_LEG_TISSUE_THICKNESS.value
    / BUNKETORP_THIGH_TISSUE_THICKNESS.value, "N/m",
    "ASSUMPTION: the same E A as the leg layer over the 30 mm thigh layer (E A / h, a third of the leg's stiffness)")
BUNKETORP_TISSUE_BOTTOM_STIFFNESS = _c(
    5.0e6, "N/m", "ASSUMPTION: a layer compressed through its thickness stiffens to the bone's contact stiffness, "
    "5 kN/mm (10 x the condyle contact of seed 002)")
# Structure-alone loading curves (start values of the bumpers; the hood edge is not fitted).
BUNKETORP_BUMPER_CURVES = MappingProxyType({
    "rigid": ((0.0, 0.005, 0.010, 0.020), (0.0, 10000.0, 20000.0, 40000.0)),
    "less-rigid": ((0.0, 0.020, 0.050, 0.080, 0.100), (0.0, 1500.0, 2500.0, 3500.0, 10000.0)),
    "soft": ((0.0, 0.030, 0.070, 0.100, 0.120), (0.0, 1000.0, 1800.0, 3000.0, 10000.0)),
})
BUNKETORP_BUMPER_CURVES_SOURCE = (
    "ASSUMPTION (start values for mjxleg.calibrate): seed 000 derives them from static tests (a 60 mm iron tube "
    "pressed on the bumper, then modified for the dynamic response, Fig. 6), but gives no numbers. Rigid: a steel "
    "production bumper, ~2 kN/mm. Less rigid and soft: energy-absorbing bumpers with a force plateau of ~1.5-3 kN "
    "before bottoming out at 80-120 mm (the compliant bumpers of Aldman et al. 1985)")
BUNKETORP_HOOD_EDGE_CURVE = (_PENETRATION, _BLE_F)
BUNKETORP_HOOD_EDGE_CURVE_SOURCE = (
    "ASSUMPTION: seed 000 gives no numbers for the hood edge; the generic bonnet-leading-edge curve of "
    "constants.FRONTENDS (stiffening, 6 kN at 80 mm) is taken as the structure alone (a yielding 4 kN curve tried "
    "first let the hood edge crush 120 mm into the thigh)")

# --------------------------------------------------------------------------
# Numerics
# --------------------------------------------------------------------------
SOFT_PEAK_TEMPERATURE = MappingProxyType({   # keyed by what it smooths: the channel, or any contact force
    "section_moment": _c(1.0, "N m", "definition: temperature of the log-sum-exp (smooth) peak of section moments"),
    "lig_elongation": _c(1e-4, "m", "definition: same, ligament elongations"),
    "force": _c(10.0, "N", "definition: same, front-end forces"),
})
MAX_CONDYLE_PENETRATION = _c(
    0.025, "m", "definition: status 'penetration' beyond 25 mm (12.5 kN at 500 N/mm; seed 000 Table 5 peaks at 9.8 kN)")
MAX_FRONTEND_PENETRATION = _c(0.25, "m", "definition: status 'penetration' beyond 250 mm into the front-end")
ACCEL_CFC = 180  # SAE J211/1: channel frequency class for the tibia acceleration (legform practice, EEVC WG17)
DEFAULT_TIMESTEP = _c(1e-4, "s", "ASSUMPTION (project requirement): 1e-4 s or finer "
                      "(stability checked in tests/test_model.py)")
DEFAULT_DURATION = _c(0.050, "s", "seed 004 (Ma et al. 2020): 50 ms of impact")
EXPLODE_SPEED = _c(200.0, "m/s", "definition: the least generalised speed (m/s or rad/s) that marks a variant "
                   "'exploded' (the threshold is the larger of it and EXPLODE_RATE x the impact speed)")
EXPLODE_RATE = _c(50.0, "1/m", "definition (issue 35): a variant is 'exploded' when a generalised speed exceeds this "
                  "x the impact speed: twice the impact speed over a 40 mm arm (the bone hinges' short segments); "
                  "random sweeps above 12 m/s reached 200-850 rad/s, the same at 25 us as at 100 us")


def table() -> list[tuple[str, float, str, str]]:
    """All scalar constants of this module as (name, value, unit, source) rows."""
    rows = []
    for name, val in sorted(globals().items()):
        if isinstance(val, Constant):
            rows.append((name, val.value, val.unit, val.source))
        elif isinstance(val, tuple) and val and all(isinstance(v, Constant) for v in val):
            for i, v in enumerate(val):
                rows.append((f"{name}[{i}]", v.value, v.unit, v.source))
        elif isinstance(val, MappingProxyType):
            for k, v in val.items():
                if isinstance(v, Constant):
                    rows.append((f"{name}[{k}]", v.value, v.unit, v.source))
    return rows




# --------------------------------------------------------------------------
# Full-body pedestrian: upper body, hips, walking stance
# --------------------------------------------------------------------------
# de Leva 1996 Table 4 (male), fractions of body mass; the arms are lumped into the torso.
UPPER_BODY_MASS_FRACTION = MappingProxyType({
    "pelvis": _c(0.1117, "1", f"{DELEVA}: lower trunk (omphalion - mid-hip)"),
    "torso": _c(0.1633 + 0.1596, "1", f"{DELEVA}: middle + upper trunk"),
    "arms": _c(2 * (0.0271 + 0.0162 + 0.0061), "1", f"{DELEVA}: 2 x (upper arm + forearm + hand), lumped in the torso"),
    "head": _c(0.0694, "1", f"{DELEVA}: head and neck"),
})
# Lengths (m) of the US 50th male (de Leva's 1741 mm reference body); scaled per anthropometry so the
# vertex lies at the stature (model.build).
LOWER_TRUNK_LENGTH = _c(0.1457, "m", f"{DELEVA}: lower trunk, omphalion to mid-hip (lumbar joint height)")
TRUNK_LENGTH = _c(0.5319, "m", f"{DELEVA}: trunk, mid-hip to C7 (neck joint height)")
TRUNK_COM_FROM_C7 = _c(0.4486, "1", f"{DELEVA}: trunk CoM, fraction of trunk length from C7")
LOWER_TRUNK_COM_FROM_OMPH = _c(0.6115, "1", f"{DELEVA}: lower-trunk CoM, fraction of its length from the omphalion")
TRUNK_RG = (_c(0.372, "1", f"{DELEVA}: trunk radius of gyration, sagittal"),
            _c(0.347, "1", f"{DELEVA}: trunk, transverse"), _c(0.191, "1", f"{DELEVA}: trunk, longitudinal"))
HEAD_LENGTH = _c(0.2033, "m", f"{DELEVA}: head, vertex to mid-gonion")
HEAD_COM_FROM_VERTEX = _c(0.5976, "1", f"{DELEVA}: head CoM, fraction of head length from the vertex")
HEAD_RG = (_c(0.362, "1", f"{DELEVA}: head radius of gyration, sagittal"),
           _c(0.376, "1", f"{DELEVA}: head, transverse"), _c(0.312, "1", f"{DELEVA}: head, longitudinal"))
ARM_COM_BELOW_SHOULDER = _c(
    0.298, "m", f"derived from {DELEVA}: mass-weighted CoM of upper arm, forearm and hand hanging straight")
SHOULDER_HALF_WIDTH = _c(0.195, "m", "ASSUMPTION: half the biacromial breadth of a 50th male (~0.39 m)")
SHOULDER_BELOW_C7 = _c(0.05, "m", "ASSUMPTION: shoulder joint centres 50 mm below C7")
HIP_JOINT_SEPARATION = _c(
    0.175, "m", "ASSUMPTION: hip joint centres ~0.1 x stature apart (adult males 160-190 mm, Harrington et al. 2007, "
    "J Biomech 40:595); scaled by stature")
PELVIS_HALF_BREADTH = _c(0.16, "m", "ASSUMPTION: half the hip breadth of a 50th male (~0.35 m), flesh contact")
PELVIS_RADIUS = _c(0.10, "m", "ASSUMPTION: flesh radius of the pelvis contact capsule")
TORSO_RADIUS = _c(0.12, "m", "ASSUMPTION: chest depth ~0.24 m")
HEAD_RADIUS = _c(0.09, "m", "ASSUMPTION: head breadth ~0.155 m, depth ~0.195 m")
HIP_STIFFNESS = _c(50.0, "N m/rad", "ASSUMPTION: passive hip resistance (no muscle tone), each axis")
HIP_DAMPING = _c(5.0, "N m s/rad", "ASSUMPTION")
LUMBAR_STIFFNESS = _c(
    300.0, "N m/rad", "ASSUMPTION: passive lumbar bending ~5 N m/deg, of the order of in-vitro lumbar spine "
    "flexion stiffness (McGill 1994 order of magnitude)")
LUMBAR_DAMPING = _c(10.0, "N m s/rad", "ASSUMPTION")
NECK_STIFFNESS = _c(30.0, "N m/rad", "ASSUMPTION: passive neck ~0.5 N m/deg")
NECK_DAMPING = _c(1.0, "N m s/rad", "ASSUMPTION")
WALKING_HIP_FLEXION = _c(
    0.35, "rad", "ASSUMPTION: ~20 deg hip flexion of the forward (non-struck) leg, hip flexion at heel strike "
    "20-25 deg (Perry & Burnfield 2010, Gait Analysis); seed 004 Fig. 3b gives no angle")
BONNET_STIFFNESS = _c(1.0e5, "N/m", "ASSUMPTION: bonnet top ~100 N/mm against the pelvis, torso and head")
BONNET_DAMPING = _c(1.0e3, "N s/m", "ASSUMPTION")
BONNET_DEPTH = _c(0.15, "m", "definition: a point deeper than this under the bonnet top is not on the bonnet")

# --------------------------------------------------------------------------
# Kajzer shearing and bending rigs (seed 002 Fig. 1)
# --------------------------------------------------------------------------
KAJZER_IMPACTOR_MASS = _c(6.25, "kg", "seed 002, Lower extremity model: impactor mass m = 6.25 kg")
KAJZER_SPEEDS = (_c(20.0 / 3.6, "m/s", "seed 002 / Kajzer et al. 1999: 20 km/h"),
                 _c(40.0 / 3.6, "m/s", "seed 002 / Kajzer et al. 1997: 40 km/h"))
KAJZER_IMPACTOR_RADIUS = _c(
    0.05, "m", "ASSUMPTION: radius of the padded cylindrical impactor face (seed 002 draws an ellipsoid, no size)")
KAJZER_IMPACTOR_CURVE = (
    (0.0, 0.010, 0.020, 0.035, 0.050),
    (0.0, 500.0, 1500.0, 4000.0, 10000.0))  # penetration [m], force [N]; 5 points like the front-end curves
KAJZER_IMPACTOR_CURVE_SOURCE = (
    "ASSUMPTION: padded impactor against leg flesh, stiffening ~1 kN/cm to ~4 kN/cm over 50 mm. Seed 002 derives its "
    "curve from Kajzer et al. 1997 Fig. 5 (not in the seed) and recalibrates it; neither curve is given")
KAJZER_SHEAR_IMPACT_BELOW_KNEE = _c(
    0.08, "m", "ASSUMPTION: shearing test, impactor axis 80 mm below the knee joint centre (seed 002: 'slightly "
    "below the knee joint', Kajzer 1997: proximal tibia)")
KAJZER_BENDING_IMPACT_ABOVE_ANKLE = _c(
    0.05, "m", "ASSUMPTION: bending test, impactor axis 50 mm above the ankle joint centre (seed 002: 'at the ankle')")
KAJZER_MARKER_G = _c(0.050, "m", "seed 002 Eq. (1): marker P2 50 mm below the knee centre along the leg axis (g)")
KAJZER_MARKER_P3_ABOVE_KNEE = _c(
    0.050, "m", "seed 002, Study limitations: femur and tibia markers 'at around 50 mm from the center of the knee'")
KAJZER_MARKER_P1_ABOVE_ANKLE = _c(
    0.10, "m", "ASSUMPTION: marker P1 on the distal tibia shaft 100 mm above the ankle joint (seed 002 Fig. 3 not "
    "in the text)")
KAJZER_SUPPORT_DEPTHS = (
    _c(0.10, "m", "ASSUMPTION: trochanter support screw 100 mm below the hip centre (greater trochanter level)"),
    _c(0.21, "m", "ASSUMPTION: second femur support screw at mid-thigh, 210 mm below the hip centre"))
KAJZER_SUPPORT_STIFFNESS = _c(
    2.0e5, "N/m", "ASSUMPTION (start value): stiffness of each femur support screw; the study kajzer fits it with "
    "mjxleg.calibrate so that the trochanter support peaks at KAJZER_SUPPORT_FORCE_TARGET (seed 002)")
KAJZER_SUPPORT_FORCE_TARGET = _c(
    1000.0, "N", "seed 002, Screws supporting the femur: max trochanter support force ~1000 N in the 40 km/h "
    "shearing test (Kajzer et al. 1997)")
KAJZER_PLATE_MASS = _c(2.0, "kg", "ASSUMPTION: plywood plate under the foot in the bending test, free in x")
KAJZER_STANDARD_LEG_MASS = _c(
    14.4978, "kg", "seed 002 Eq. (3), Mertz 1984: M_s, the 50th-male leg (thigh + shank + foot of US50M, de Leva "
    "1996: 10.3368 + 3.1609 + 1.0001 kg)")

# --------------------------------------------------------------------------
# PMHS component tests (mjxleg.rigs.components, study components)
# --------------------------------------------------------------------------
_SAFER_IVARSSON = ("github.com/saferhbm/validation (branch build_jupyter_book, commit c6b2675d, "
                   "validation/Ivarsson-2009-femur-shaft/)")
BOSE_VALGUS_RATE = _c(
    math.radians(1.5) / 1e-3, "rad/s", "Bose et al. 2008 (J Biomech Eng 130:031008) knee 4-point valgus bending at "
    "about 1.5 deg/ms, as the VIVA+ validation catalogue describes the set-up (docs/references.md, *secondary*)")
COMPONENT_KNEE_MAX_ANGLE = _c(math.radians(30.0), "rad", "definition: the knee valgus rig bends to 30 deg at most")
IVARSSON_CUP_DEPTH = _c(
    0.047, "m", f"depth of each potting cup, 185-232 mm along the shaft in dyna/potting_cups.key of {_SAFER_IVARSSON}")
IVARSSON_PIVOT_IN_CUP = _c(
    0.5, "1", "ASSUMPTION: each support pivot (the potting cup's centre of rotation) at mid-depth of its cup, so the "
    "span is the free length + one cup depth; SAFER's notes place the shaft ends on the line through the cups' centres "
    "of rotation but the key files fix no pivot (span range: free length to free length + 2 cup depths)")
IVARSSON_FOAM_THICKNESS = _c(
    0.00864, "m", f"foam pad thickness, node extent 45.01-53.65 mm in dyna/Foam.key of {_SAFER_IVARSSON}")
IVARSSON_FOAM_WIDTH = _c(
    0.0276, "m", f"foam pad width across the shaft, node extent 97.4-125.0 mm in dyna/Foam.key of {_SAFER_IVARSSON}")
IVARSSON_IMPACTOR_WIDTH = _c(
    0.0254, "m", f"impactor nose width along the shaft (25.4 mm, nodes 245.2-270.6 mm in dyna/setup_impactor.key of "
    f"{_SAFER_IVARSSON})")
IVARSSON_PAD_AREA = _c(
    IVARSSON_IMPACTOR_WIDTH.value * IVARSSON_FOAM_WIDTH.value, "m^2",
    "ASSUMPTION: the foam carries the load over the impactor nose width x the pad width (25.4 x 27.6 mm)")
COMPONENT_ONSET_FRACTION = _c(
    0.02, "1", "definition: a test's contact onset is the last sample before its force peak below 2 % of the peak; "
    "the impactor displacement is prescribed from there")
KERRIGAN_SPAN_FRACTION = _c(
    0.6, "1", "ASSUMPTION: span of the Kerrigan 2003 / Funk 2004 3-point bending tests 60 % of the bone length, "
    "centred on the mid-shaft (the abstracts give no span; the failure moment they report does not depend on it)")
KERRIGAN_IMPACTOR_SPEED = _c(
    1.5, "m/s", "ASSUMPTION: impactor speed of the Kerrigan 2003 / Funk 2004 dynamic 3-point bending tests (a "
    "pedestrian-impact loading rate; not in the abstracts)")

# --------------------------------------------------------------------------
# Regulation injury criteria of pedestrian legforms (mjxleg.injury.criteria)
# --------------------------------------------------------------------------
# The limits were read in docs/references.md "Legforms and criteria"; each names the regulation document
# it comes from.  Every limit applies to the peak value of its channel (a magnitude) over the test.
_SOURCES_MD = "docs/references.md 'Legforms and criteria'"
EEVC_KNEE_SHEAR_LIMIT = _c(
    0.006, "m", f"EEVC WG17 report 'Improved test methods to evaluate pedestrian protection afforded by passenger "
    f"cars' (1998, updated September 2002), legform to bumper: maximum dynamic knee shearing displacement "
    f"6.0 mm ({_SOURCES_MD})")
EEVC_KNEE_BENDING_LIMIT = _c(
    math.radians(15.0), "rad", f"EEVC WG17 report (1998, updated 2002), legform to bumper: maximum dynamic knee "
    f"bending angle 15.0 deg ({_SOURCES_MD})")
EEVC_TIBIA_ACCEL_LIMIT = _c(
    150.0 * G0.value, "m/s^2", f"EEVC WG17 report (1998, updated 2002), legform to bumper: maximum lateral "
    f"acceleration of the upper tibia 150 g ({_SOURCES_MD}; g = G0)")
R127_FLEXPLI_TIBIA_MOMENT_LIMIT = _c(
    340.0, "N m", f"UN Regulation No. 127 (pedestrian safety), Flex-PLI lower legform to bumper (as amended in "
    f"2013): maximum dynamic tibia bending moment 340 N m ({_SOURCES_MD}; R127's relaxation zone is not used)")
R127_FLEXPLI_MCL_LIMIT = _c(
    0.022, "m", f"UN Regulation No. 127, Flex-PLI: maximum dynamic MCL elongation 22 mm ({_SOURCES_MD})")
R127_FLEXPLI_CRUCIATE_LIMIT = _c(
    0.013, "m", f"UN Regulation No. 127, Flex-PLI: maximum dynamic ACL and PCL elongation 13 mm ({_SOURCES_MD})")
_EURONCAP_FLEXPLI = ("Euro NCAP Assessment Protocol - Pedestrian Protection, Flex-PLI lower legform (2014 to "
                     "2022, up to VRU protection v10.0.5)")
_SECONDARY = ("read in a secondary source (the crashmetrics documentation, github vsk1729/crashmetrics "
              "docs/guides/flexpli-ais100.md and docs/protocol-notes.md), not in the protocol: *verify*")
EURONCAP_FLEXPLI_TIBIA_HIGHER = _c(
    282.0, "N m", f"{_EURONCAP_FLEXPLI}: tibia bending moment, higher performance limit 282 N m ({_SOURCES_MD})")
EURONCAP_FLEXPLI_TIBIA_LOWER = _c(
    340.0, "N m", f"{_EURONCAP_FLEXPLI}: tibia bending moment, lower performance limit 340 N m ({_SOURCES_MD})")
EURONCAP_FLEXPLI_MCL_HIGHER = _c(
    0.019, "m", f"{_EURONCAP_FLEXPLI}: MCL elongation, higher performance limit 19 mm ({_SOURCES_MD})")
EURONCAP_FLEXPLI_MCL_LOWER = _c(
    0.022, "m", f"{_EURONCAP_FLEXPLI}: MCL elongation, lower performance limit 22 mm ({_SOURCES_MD})")
EURONCAP_FLEXPLI_CRUCIATE_CAP = _c(
    0.010, "m", f"{_EURONCAP_FLEXPLI}: ACL and PCL elongation 10 mm ({_SOURCES_MD}); reaching it (10.00 mm "
    f"included) scores the knee zero: {_SECONDARY}")
EURONCAP_FLEXPLI_TIBIA_POINTS = _c(
    0.5, "points", f"{_EURONCAP_FLEXPLI}: a test point is worth 1 point, 0.5 for the tibia (worst of the tibia "
    f"moments) on its sliding scale: {_SECONDARY}")
EURONCAP_FLEXPLI_KNEE_POINTS = _c(
    0.5, "points", f"{_EURONCAP_FLEXPLI}: the other 0.5 for the knee (MCL on its sliding scale, zero when ACL or "
    f"PCL reach the 10 mm limit): {_SECONDARY}")


# --------------------------------------------------------------------------
# EEVC WG17 legform impactor (mjxleg.rigs.legform)
# --------------------------------------------------------------------------
# Values marked *verify* in docs/references.md are the EEVC WG17 report's (1998, updated 2002) as read there,
# not yet checked against the report.  "recalled" marks a value of the EEVC WG17 report's legform specification
# that is in no file of this project (docs/references.md has only the masses, CoGs, inertias and corridors):
# the source string says ASSUMPTION and *verify* for each.
_LEGFORM_MD = "docs/references.md 'Legforms and criteria'"
_EEVC_RECALLED = ("ASSUMPTION: EEVC WG17 report (1998, updated 2002) legform specification as recalled, not in "
                  "docs/references.md: *verify*")
LEGFORM_MASS = _c(13.4, "kg", f"EEVC WG17 legform total mass 13.4 kg ({_LEGFORM_MD})")
LEGFORM_FEMUR_MASS = _c(8.6, "kg", f"EEVC WG17 legform femur mass 8.6 kg ({_LEGFORM_MD}, *verify*)")
LEGFORM_TIBIA_MASS = _c(
    4.8, "kg", f"EEVC WG17 legform tibia mass 4.8 kg, the foot lumped in, no ankle ({_LEGFORM_MD}, *verify*)")
LEGFORM_FEMUR_COG = _c(
    0.217, "m", f"EEVC WG17 legform femur CoG 217 mm above the knee centre ({_LEGFORM_MD}, *verify*)")
LEGFORM_TIBIA_COG = _c(
    0.233, "m", f"EEVC WG17 legform tibia CoG 233 mm below the knee centre ({_LEGFORM_MD}, *verify*)")
LEGFORM_FEMUR_INERTIA = _c(
    0.127, "kg m^2", f"EEVC WG17 legform femur moment of inertia about its CoG, transverse axes ({_LEGFORM_MD}, "
    f"*verify*; applied about both transverse axes)")
LEGFORM_TIBIA_INERTIA = _c(
    0.120, "kg m^2", f"EEVC WG17 legform tibia moment of inertia about its CoG, transverse axes ({_LEGFORM_MD}, "
    f"*verify*; applied about both transverse axes)")
LEGFORM_AXIAL_RADIUS = _c(
    0.050, "m", "ASSUMPTION: radius of gyration of each segment about its long axis 0.05/sqrt(2) m, i.e. "
    "I_axial = m (0.05 m)^2 / 2 (a solid cylinder between the 35 mm tube and the 66 mm flesh radius); the axial "
    "inertia plays no part in a lateral impact")
LEGFORM_FEMUR_LENGTH = _c(0.432, "m", f"{_EEVC_RECALLED}: femur 432 mm from the knee centre to its top")
LEGFORM_TIBIA_LENGTH = _c(0.494, "m", f"{_EEVC_RECALLED}: tibia 494 mm from the knee centre to its bottom "
                          f"(926 mm overall)")
LEGFORM_BONE_RADIUS = _c(0.035, "m", f"{_EEVC_RECALLED}: femur and tibia 70 mm in diameter")
LEGFORM_FOAM_THICKNESS = _c(0.025, "m", "EEVC WG17 legform flesh: 25 mm Confor foam (CF-45), as quoted in the "
                            "study brief; "
                            "not in docs/references.md: *verify*")
LEGFORM_SKIN_THICKNESS = _c(0.006, "m", "EEVC WG17 legform skin: 6 mm neoprene, as quoted in the study brief; not in "
                            "docs/references.md: *verify*")
LEGFORM_GROUND_CLEARANCE = _c(
    0.025, "m", f"{_EEVC_RECALLED}: the bottom of the legform 25 mm above the ground reference level at first "
    f"contact (the legform flies freely; this only places the knee centre, 519 mm above the ground)")
LEGFORM_ACCEL_OFFSET = _c(
    0.066, "m", f"{_EEVC_RECALLED}: the upper-tibia accelerometer 66 mm below the knee centre, on the non-impacted "
    f"side, sensitive axis in the impact direction (as quoted in the study brief)")
LEGFORM_SPEED = _c(40.0 / 3.6, "m/s", f"EEVC WG17 legform to bumper: 40 km/h ({_LEGFORM_MD})")

_KNEE_CERT = ("ASSUMPTION: a certification-like characteristic, not fitted to the EEVC corridors (static knee "
              "corridors are in no file of this project; the dynamic ones in docs/references.md, bending 6.2-8.2 deg, "
              "shear 3.5-6.0 mm, are not checked)")
# Knee bending (moment-angle), odd in the angle: the TRL legform's bending element is a pair of deformable
# steel 'ligaments' that yield; modelled as elastic with a steep rise to yield at ~3 deg, then a hardening
# plateau reaching ~400 N m at the 15 deg limit.
LEGFORM_KNEE_BENDING_ANGLE = tuple(_c(math.radians(a), "rad", f"{_KNEE_CERT}: bending angle {a:g} deg")
                                   for a in (0.0, 3.0, 15.0, 30.0))
LEGFORM_KNEE_BENDING_MOMENT = tuple(_c(m, "N m", f"{_KNEE_CERT}: bending moment {m:g} N m (elastic rise to yield "
                                       f"at 3 deg, ~400 N m at the 15 deg EEVC limit, then hardening)")
                                    for m in (0.0, 300.0, 400.0, 500.0))
# Knee shear (force-displacement), odd in the displacement: the shear spring, stiff first millimetre, ~4 kN at
# the 6 mm EEVC limit, then a steep end stop.
LEGFORM_KNEE_SHEAR_DISP = tuple(_c(x * 1e-3, "m", f"{_KNEE_CERT}: shear displacement {x:g} mm")
                                for x in (0.0, 1.0, 6.0, 8.0))
LEGFORM_KNEE_SHEAR_FORCE = tuple(_c(f, "N", f"{_KNEE_CERT}: shear force {f:g} N (1.5 kN/mm to 1 mm, ~4 kN at the "
                                    f"6 mm EEVC limit, end stop 4 kN/mm beyond)")
                                 for f in (0.0, 1500.0, 4000.0, 12000.0))
LEGFORM_KNEE_BENDING_DAMPING = _c(
    10.0, "N m s/rad", "ASSUMPTION: ~10 % of critical damping of the first bending segment (100 N m/deg) against "
    "the tibia about the knee (0.120 + 4.8 x 0.233^2 = 0.38 kg m^2), for numerical regularity at dt = 1e-4 s")
LEGFORM_KNEE_SHEAR_DAMPING = _c(
    450.0, "N s/m", "ASSUMPTION: ~10 % of critical damping of the first shear segment (1.5 kN/mm) against the "
    "reduced mass of femur and tibia (8.6 x 4.8 / 13.4 = 3.1 kg), the TRL knee's shear damper made generic")
# The flesh: 25 mm foam + 6 mm neoprene over the 35 mm tube, crossed with a horizontal front-end cylinder.
# Contact patch ~ 2 pi pen sqrt(R_leg R_fe) (~3.6e3 mm^2 at 10 mm against a 50 mm bumper), times a foam
# crush stress rising from ~0.3 MPa to densification at ~80 % of the 31 mm, then the tube bottoms out.
_FLESH = ("ASSUMPTION: flesh (25 mm Confor foam + 6 mm neoprene) force-penetration for a crossed-cylinder "
          "contact, patch area ~2 pi pen sqrt(R1 R2) times a ~0.3-0.5 MPa crush stress, densifying at ~25 mm; "
          "not fitted to the foam's test data")
LEGFORM_FLESH_PEN = tuple(_c(x * 1e-3, "m", f"{_FLESH}: penetration {x:g} mm")
                          for x in (0.0, 5.0, 10.0, 20.0, 25.0, 28.0))
LEGFORM_FLESH_FORCE = tuple(_c(f, "N", f"{_FLESH}: force {f:g} N")
                            for f in (0.0, 400.0, 1100.0, 3500.0, 7000.0, 20000.0))
LEGFORM_CONTACT_BLEND = _c(
    0.001, "m", "ASSUMPTION (a regularisation): a front-end part near the knee presses on femur and tibia in the "
    "proportion sigmoid((pen_femur - pen_tibia) / 1 mm), so its load does not jump between the segments; the real "
    "legform's flesh is continuous over the knee")

# --------------------------------------------------------------------------
# Study bumper_height: legform against the human limb over bumper heights
# --------------------------------------------------------------------------
BUMPER_STUDY_HALF_UPPER_BODY_MASS = _c(
    28.0, "kg", "study brief: the isolated limb with 'about 28 kg (half the upper body) at the femoral head'")
BUMPER_STUDY_RIGID_BONE_SCALE = _c(
    20.0, "1", "definition: 'rigid bones' = bone bending stiffness x 20, the stiffest of 10, 15, 20, 30, 100 that "
    "stays finite at the default timestep (1e-4 s) in a 40 km/h isolated-limb impact (30 and 100 went NaN)")
