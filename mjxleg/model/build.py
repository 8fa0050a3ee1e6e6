"""Build the MuJoCo model of each setup (MJCF text -> ``mujoco.MjModel``): the isolated or standing limb,
the full-body pedestrian and the Kajzer rig, one builder each (``BUILDERS``, keyed by ``vocabulary.Setup``)
behind :func:`build`.

The struck left leg, world z up, ground at z = 0; the vehicle travels in +x and
strikes the lateral side of the leg, so the leg's medial direction is +x and
its anterior direction is +y (docs/model.md).

Bodies, proximal to distal::

    femur_1 (free joint, root)  +- buttock (welded at the hip centre; mass set at run time)
      femur_2  hinge femur_up      (lateral bending, axis y, at the Femur-up section)
        femur_3  hinge femur_mid
          femur_4  hinge femur_low   (carries the femoral condyles and ligament sites)
            tibia_1  knee: slide x, y, z + hinge y (valgus), x (flexion), z (axial)
              tibia_2  hinge tibia_up
                tibia_3  hinge tibia_midup
                  tibia_4  hinge tibia_midlow
                    tibia_5  hinge tibia_low
                      foot   ankle hinges x (flexion) and y (inversion), unless locked

MuJoCo's own contact and constraints are disabled: every contact that matters
(front-end - leg, condyle - plateau, foot - ground) is a force law in JAX
(``mjxleg.physics.forces``), so the step (ours or MJX's) has no constraint solver, is cheap, and
is differentiable in reverse mode.  Ligaments are spatial tendons between
sites, so MuJoCo computes (and renders) their lengths; their forces are
computed in JAX.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from types import MappingProxyType

import mujoco
import numpy as np

from mjxleg import constants as C
from mjxleg.model import anatomy
from mjxleg.model.vocabulary import Flesh, LigamentSet, Setup, Side, check_impact_side

FEMUR_BODIES = ("femur_1", "femur_2", "femur_3", "femur_4")
TIBIA_BODIES = ("tibia_1", "tibia_2", "tibia_3", "tibia_4", "tibia_5")
SEGMENT_BODIES = FEMUR_BODIES + TIBIA_BODIES
SECTIONS = tuple(C.FEMUR_SECTIONS) + tuple(C.TIBIA_SECTIONS)
KNEE_JOINTS = ("knee_tx", "knee_ty", "knee_tz", "knee_valgus", "knee_flex", "knee_rot")
ANKLE_JOINTS = ("ankle_flex", "ankle_inv")
FRONTEND_PARTS = ("bumper", "ble", "lbs")
BUTTOCK_COMPILE_MASS = 1.0  # kg; a placeholder for the compiler, replaced at run time by Params.butt_mass
BUTTOCK_RADIUS = float(C.BUTTOCK_SPHERE_RADIUS)


def buttock_inertia(mass):
    """Principal moment of inertia (kg m^2) of the buttock mass: a solid sphere, ``2/5 m r^2``, about each
    axis.  ``mass`` may be a float or an array (traced in the rollout)."""
    return 0.4 * mass * BUTTOCK_RADIUS**2


def _piece_props(length: float, mass: float, com: float, rg: tuple, bounds: list[float]):
    """Split a segment into rigid pieces with linear mass density matching de Leva's CoM.

    Returns per piece (mass, com_from_piece_start [m], (Ixx, Iyy, Izz) about own CoM).
    The transverse inertia is topped up so the assembled straight segment has de Leva's
    radii of gyration about its CoM.
    """
    b = 12.0 * (com - 0.5)
    a = 1.0 - b / 2.0

    def m_int(s0, s1):
        return a * (s1 - s0) + b * (s1**2 - s0**2) / 2.0

    def s_int(s0, s1):
        return a * (s1**2 - s0**2) / 2.0 + b * (s1**3 - s0**3) / 3.0

    pieces = []
    for s0, s1 in zip(bounds[:-1], bounds[1:]):
        mi = mass * m_int(s0, s1)
        ci = s_int(s0, s1) / m_int(s0, s1)
        pieces.append([mi, ci, s1 - s0])
    # rod part of each piece plus the radial part implied by the longitudinal radius of gyration
    # (a slice of a solid of revolution has I_transverse = I_axial / 2 + m l^2 / 12)
    izz = [mi * (rg[2] * length) ** 2 for mi, _, _ in pieces]
    rod = sum(mi * ((ci - com) * length) ** 2 + mi * (li * length) ** 2 / 12.0 + iz / 2
              for (mi, ci, li), iz in zip(pieces, izz))
    out = []
    for (mi, ci, li), iz in zip(pieces, izz):
        own = mi * (li * length) ** 2 / 12.0 + iz / 2
        ixx, iyy = (own + max(mass * (r * length) ** 2 - rod, 0.0) * mi / mass for r in rg[:2])
        out.append((mi, ci, (ixx, iyy, iz), li))
    # convert CoM to distance from each piece's proximal end
    res = []
    for (mi, ci, inert, li), s0 in zip(out, bounds[:-1]):
        res.append((mi, (ci - s0) * length, inert, li * length))
    return res


@dataclasses.dataclass(frozen=True)
class LegModel:
    """A compiled leg model plus the static indices the force laws need.

    All arrays are numpy (static under ``jit``).  Local positions are in the named body's frame.  Each
    leg is described once, by its :class:`Limb` in ``limbs`` (the struck leg first); the struck leg's
    fields read through (``lm.knee_dof`` is ``lm.limbs[0].knee_dof``, see ``STRUCK_LEG_FIELDS``).
    """

    mj: mujoco.MjModel
    xml: str
    anthro: C.Anthropometry
    ligaments: anatomy.LigamentGeometry
    ankle_locked: bool
    buttock_body: int
    vehicle_mocap: int
    frontend_radius: np.ndarray     # (3,) bumper, BLE, LBS cylinder radii (m)
    # the legs and the whole body
    setup: str = Setup.ISOLATED.value   # the Scenario's setup (vocabulary.Setup)
    limbs: tuple = ()               # (Limb, ...): the struck left leg first, then the right leg
    contact_body: np.ndarray = None   # (nc,) every segment the front-end can strike
    contact_a: np.ndarray = None      # (nc, 3)
    contact_b: np.ndarray = None      # (nc, 3)
    contact_radius: np.ndarray = None  # (nc,)
    passive_dof: np.ndarray = None    # (np,) hips, lumbar and neck hinges with passive stiffness
    passive_stiffness: np.ndarray = None
    passive_damping: np.ndarray = None
    bonnet_body: np.ndarray = None    # (nb,) upper-body contact spheres that can land on the bonnet top
    bonnet_local: np.ndarray = None   # (nb, 3)
    bonnet_radius: np.ndarray = None  # (nb,)
    frontend_active: np.ndarray = None  # (3,) 1 for the parts that strike (the Kajzer rig: the impactor only)
    # the Kajzer rig (seed 002 Fig. 1; setup kajzer)
    marker_body: np.ndarray = None    # (3,) bodies of markers P1, P2 (tibia) and P3 (femur)
    marker_local: np.ndarray = None   # (3, 3)
    support_body: np.ndarray = None   # (2,) femur pieces carrying the support screws (trochanter first)
    support_local: np.ndarray = None  # (2, 3)
    support_x0: np.ndarray = None     # (2,) world x of the screw points at rest
    plate_body: int = -1              # the foot plate (slides in x), -1 if none
    plate_dof: int = -1

    @property
    def nlig(self) -> int:
        return len(self.ligaments.names)

    @property
    def hip_height(self) -> float:
        return self.anthro.hip_height


def _fmt(v) -> str:
    return " ".join(f"{x:.6g}" for x in np.atleast_1d(v))


def _body_xml(name, pos, inertial, joints, geoms, children, extra="", quat=None):
    mi, ipos, inert = inertial
    j = "".join(joints)
    g = "".join(geoms)
    q = "" if quat is None else f' quat="{_fmt(quat)}"'
    return (f'<body name="{name}" pos="{_fmt(pos)}"{q}>{j}'
            f'<inertial pos="{_fmt(ipos)}" mass="{mi:.6g}" diaginertia="{_fmt(inert)}"/>'
            f'{g}{extra}{children}</body>')


def _hinge(name, axis, damping=0.0):
    return f'<joint name="{name}" type="hinge" axis="{_fmt(axis)}" damping="{damping}"/>'


def _slide(name, axis, stiffness=0.0, damping=0.0):
    sd = f' stiffness="{stiffness:.6g}" damping="{damping:.6g}"' if stiffness or damping else ""
    return f'<joint name="{name}" type="slide" axis="{_fmt(axis)}"{sd}/>'


def _capsule(name, length, radius, rgba):
    return (f'<geom name="{name}" type="capsule" fromto="0 0 0 0 0 {-length:.6g}" size="{radius:.6g}" '
            f'contype="0" conaffinity="0" rgba="{rgba}"/>')


def _quat_x(angle: float) -> tuple:
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


MIRROR = np.array([-1.0, 1.0, 1.0])  # the right leg is the left one reflected in the sagittal plane x = 0


def _limb_xml(an, lig, *, prefix: str, mirror: bool, ankle_locked: bool, root_pos, root_joints,
              root_quat=None, foot_quat=None, buttock: bool = False, flesh: str):
    """MJCF of one leg (femur_1 ... foot) and its build-time data.

    The right leg (``mirror=True``) is the left one reflected in x: points have x negated, slide axes
    are reflected (S a) and hinge axes are reflected and reversed (-S a), so that the same joint
    values give the mirrored pose; the knee equilibrium, the sign conventions (valgus positive) and
    all force laws are therefore the same for both legs.

    With ``flesh="wobbling"`` each piece keeps ``1 - WOBBLING_MASS_FRACTION`` of its mass and inertia and
    carries the rest as a child body at its centre of mass (:func:`_wobbling_xml`).
    """
    S = MIRROR if mirror else np.ones(3)
    wob = float(C.WOBBLING_MASS_FRACTION) if flesh == Flesh.WOBBLING else 0.0

    def bone_share(mass, com, inert):
        # the inertial of a piece less its wobbling share: (mass, centre of mass, diagonal inertia)
        return (1 - wob) * mass, (0, 0, -com), tuple((1 - wob) * x for x in inert)

    def pt(v):
        return np.asarray(v, float) * S

    def hax(a):
        return -S * np.asarray(a, float) if mirror else np.asarray(a, float)

    def sax(a):
        return S * np.asarray(a, float)

    Lt, Ls = an.thigh_length, an.shank_length
    fb = [0.0, *C.FEMUR_SECTIONS.values(), 1.0]
    tb = [0.0, *C.TIBIA_SECTIONS.values(), 1.0]
    fem = _piece_props(Lt, an.thigh_mass, an.thigh_com, an.thigh_rg, fb)
    tib = _piece_props(Ls, an.shank_mass, an.shank_com, an.shank_rg, tb)
    frad = [float(r) for r in C.THIGH_RADIUS]
    srad = [float(r) for r in C.SHANK_RADIUS]
    bone_rgba = "0.85 0.75 0.6 1"
    flesh_rgba = "0.9 0.7 0.6 0.5" if not mirror else "0.75 0.7 0.65 0.5"

    k_f = _hinge_stiffness(fem, float(C.FEMUR_EI))
    k_t = _hinge_stiffness(tib, float(C.TIBIA_EI))
    c_f = _hinge_damping(fem, k_f)
    c_t = _hinge_damping(tib, k_t)
    body, foot_pts, pr = _foot_xml(an, prefix=prefix, S=S, hax=hax, ankle_locked=ankle_locked,
                                   pos=(0, 0, -tib[-1][3]), quat=foot_quat, rgba=bone_rgba)

    # --- tibia pieces, distal to proximal
    ph = anatomy.plateau_height(an)
    for i in reversed(range(5)):
        mi, ci, inert, li = tib[i]
        if i == 0:
            joints = [_slide(f"{prefix}knee_tx", sax((1, 0, 0))), _slide(f"{prefix}knee_ty", sax((0, 1, 0))),
                      _slide(f"{prefix}knee_tz", sax((0, 0, 1))),
                      _hinge(f"{prefix}knee_valgus", hax((0, 1, 0))), _hinge(f"{prefix}knee_flex", hax((1, 0, 0))),
                      _hinge(f"{prefix}knee_rot", hax((0, 0, 1)))]
            pos = (0, 0, -fem[-1][3])
            sites = "".join(f'<site name="{prefix}{n}_tib" pos="{_fmt(pt(lig.tibia[j]))}" size="0.002"/>'
                            for j, n in enumerate(lig.names))
            sites += f'<site name="{prefix}plateau" pos="0 0 {ph:.6g}" size="0.003"/>'
        else:
            joints = [_hinge(prefix + list(C.TIBIA_SECTIONS)[i - 1], hax((0, 1, 0)))]
            pos = (0, 0, -tib[i - 1][3])
            sites = ""
        geoms = [_capsule(f"{prefix}tibia_{i + 1}", li, srad[i], flesh_rgba)]
        sites += _wobbling_xml(f"{prefix}tibia_{i + 1}", mi, ci, inert, wob, sax)
        body = _body_xml(f"{prefix}tibia_{i + 1}", pos, bone_share(mi, ci, inert), joints, geoms, body, sites)

    # --- femur pieces
    cr = float(C.CONDYLE_RADIUS)
    half = 0.5 * float(C.CONDYLE_SPACING)
    z_cond = ph + cr  # knee frame
    knee_in_f4 = np.array([0.0, 0.0, -fem[-1][3]])
    condyles_knee = np.array([[half, 0.0, z_cond], [-half, 0.0, z_cond]]) * S  # medial, lateral
    for i in reversed(range(4)):
        mi, ci, inert, li = fem[i]
        quat = None
        if i == 0:
            joints = list(root_joints)
            pos = root_pos
            quat = root_quat
        else:
            joints = [_hinge(prefix + list(C.FEMUR_SECTIONS)[i - 1], hax((0, 1, 0)))]
            pos = (0, 0, -fem[i - 1][3])
        geoms = [_capsule(f"{prefix}femur_{i + 1}", li, frad[i], flesh_rgba)]
        extra = ""
        if i == 3:
            extra = "".join(f'<site name="{prefix}{n}_fem" pos="{_fmt(knee_in_f4 + pt(lig.femur[j]))}" size="0.002"/>'
                            for j, n in enumerate(lig.names))
            extra += "".join(
                f'<geom name="{prefix}condyle_{side}" type="sphere" pos="{_fmt(knee_in_f4 + condyles_knee[k])}" '
                f'size="{cr}" contype="0" conaffinity="0" rgba="0.95 0.95 0.9 1"/>'
                for k, side in enumerate((Side.MEDIAL, Side.LATERAL)))
        if i == 0 and buttock:
            bm = BUTTOCK_COMPILE_MASS
            bi = buttock_inertia(bm)
            extra += (f'<body name="buttock" pos="0 0 0"><inertial pos="0 0 0" mass="{bm}" '
                      f'diaginertia="{bi} {bi} {bi}"/><geom name="buttock" type="sphere" size="{BUTTOCK_RADIUS}" '
                      f'contype="0" conaffinity="0" rgba="0.6 0.6 0.8 0.4"/></body>')
        extra += _wobbling_xml(f"{prefix}femur_{i + 1}", mi, ci, inert, wob, sax)
        body = _body_xml(f"{prefix}femur_{i + 1}", pos, bone_share(mi, ci, inert), joints, geoms, body, extra, quat)

    tendons = "".join(
        f'<spatial name="{prefix}{n}" width="0.0015" rgba="0.8 0.2 0.2 1">'
        f'<site site="{prefix}{n}_fem"/><site site="{prefix}{n}_tib"/></spatial>' for n in lig.names)
    em_h = float(C.EMINENCE_HEIGHT)
    em_w = float(C.EMINENCE_HALF_WIDTH)
    slope = math.atan2(em_h, em_w)
    # plane facing the medial condyle (x > 0 on the left leg): through the apex, normal tilted medially
    em_pt = np.array([[0.0, 0.0, ph + em_h], [0.0, 0.0, ph + em_h]])
    em_n = np.array([[math.sin(slope), 0.0, math.cos(slope)], [-math.sin(slope), 0.0, math.cos(slope)]]) * S
    data = dict(pieces=fem + tib, frad=frad, srad=srad, k=k_f + k_t, c=c_f + c_t, knee_in_f4=knee_in_f4,
                condyles=knee_in_f4 + condyles_knee, cr=cr, ph=ph, em_pt=em_pt, em_n=em_n, foot_pts=foot_pts, pr=pr,
                lig_femur=knee_in_f4 + lig.femur * S, lig_tibia=lig.tibia * S)
    return body, tendons, data


def _wobbling_xml(piece: str, mass: float, com: float, inert, fraction: float, sax) -> str:
    """MJCF of a piece's wobbling mass: ``fraction`` of the piece's mass and inertia, at its centre of mass, on a
    slide along the piece's x (the lateral-medial impact direction) with a spring and a damper of natural
    frequency ``WOBBLING_FREQUENCY`` and damping ratio ``WOBBLING_DAMPING_RATIO``; "" when ``fraction`` is 0.
    At rest the piece and its wobbling mass have the piece's mass, centre of mass and inertia."""
    if not fraction:
        return ""
    mw = fraction * mass
    omega = 2.0 * math.pi * float(C.WOBBLING_FREQUENCY)
    k, c = mw * omega**2, 2.0 * float(C.WOBBLING_DAMPING_RATIO) * mw * omega
    return _body_xml(f"{piece}_flesh", (0, 0, -com), (mw, (0, 0, 0), tuple(fraction * x for x in inert)),
                     [_slide(f"{piece}_flesh_x", sax((1, 0, 0)), k, c)], [], "")


def _hinge_stiffness(pieces, ei) -> list:
    """Bending hinge stiffness between consecutive pieces: EI over the beam length each hinge represents."""
    return [ei / (0.5 * (pieces[i][3] + pieces[i + 1][3])) for i in range(len(pieces) - 1)]


def _hinge_damping(pieces, ks) -> list:
    """Bending hinge damping ``2 zeta sqrt(k I)``: the damping ratio ``BONE_DAMPING_RATIO`` of the distal piece
    turning about the hinge."""
    zeta = float(C.BONE_DAMPING_RATIO)
    out = []
    for i, k in enumerate(ks):
        m, c, inert, _ = pieces[i + 1]
        i_eff = inert[1] + m * c * c
        out.append(2 * zeta * math.sqrt(k * i_eff))
    return out


def _foot_xml(an, *, prefix: str, S, hax, ankle_locked: bool, pos, quat, rgba: str):
    """MJCF of the foot (on its ankle hinges unless locked), its ground-contact points (foot frame) and their
    radius; ``S`` mirrors points and ``hax`` hinge axes (:func:`_limb_xml`)."""
    Lf = an.foot_length
    ah = an.ankle_height
    heel_y = -float(C.FOOT_HEEL_FRACTION) * Lf
    toe_y = heel_y + Lf
    foot_com = (0.0, heel_y + an.foot_com * Lf, -ah / 2)
    foot_I = (an.foot_mass * (an.foot_rg[0] * Lf) ** 2, an.foot_mass * (an.foot_rg[2] * Lf) ** 2,
              an.foot_mass * (an.foot_rg[1] * Lf) ** 2)
    pr = float(C.FOOT_CONTACT_RADIUS)
    hw = float(C.FOOT_CONTACT_HALF_WIDTH)
    foot_pts = np.array([[sx, y, -ah + pr] for y in (heel_y + pr, toe_y - pr) for sx in (hw, -hw)]) * S
    ankle_j = [] if ankle_locked else [_hinge(f"{prefix}ankle_flex", hax((1, 0, 0))),
                                       _hinge(f"{prefix}ankle_inv", hax((0, 1, 0)))]
    foot_geom = [f'<geom name="{prefix}foot" type="box" pos="0 {0.5 * (heel_y + toe_y):.6g} {-ah / 2:.6g}" '
                 f'size="0.04 {0.5 * (toe_y - heel_y):.6g} {ah / 2:.6g}" contype="0" conaffinity="0" '
                 f'rgba="{rgba}"/>']
    body = _body_xml(f"{prefix}foot", pos, (an.foot_mass, foot_com, foot_I), ankle_j, foot_geom, "", quat=quat)
    return body, foot_pts, pr


def _limb(mj, lig, prefix, mirrored, ankle_locked, data) -> Limb:
    def bid(n):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, prefix + n)

    def dof(n):
        return int(mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, prefix + n)])

    seg_len = np.array([p[3] for p in data["pieces"]])
    seg_b = np.zeros((9, 3))
    seg_b[:, 2] = -seg_len
    return Limb(
        prefix=prefix, mirrored=mirrored,
        segment_body=np.array([bid(n) for n in SEGMENT_BODIES]), segment_a=np.zeros((9, 3)), segment_b=seg_b,
        segment_radius=np.array(data["frad"] + data["srad"]),
        bend_dof=np.array([dof(n) for n in SECTIONS]),
        bend_stiffness=np.array(data["k"]), bend_damping=np.array(data["c"]),
        knee_dof=np.array([dof(n) for n in KNEE_JOINTS]),
        ankle_dof=np.array([] if ankle_locked else [dof(n) for n in ANKLE_JOINTS], dtype=int),
        knee_in_femur=data["knee_in_f4"], lig_femur_body=bid("femur_4"), lig_tibia_body=bid("tibia_1"),
        lig_femur_local=data["lig_femur"], lig_tibia_local=data["lig_tibia"],
        lig_tendon=np.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_TENDON, prefix + n) for n in lig.names]),
        condyle_local=data["condyles"], condyle_radius=data["cr"],
        plateau_point=np.array([0.0, 0.0, data["ph"]]), eminence_point=data["em_pt"], eminence_normal=data["em_n"],
        foot_body=bid("foot"), foot_points=data["foot_pts"], foot_point_radius=data["pr"],
    )


def _upper_body_xml(an, hip_sep: float):
    """MJCF of the pelvis (free root), torso (arms lumped) and head, and the build-time data.

    Masses are de Leva's fractions of the body mass; lengths are de Leva's, scaled so that the
    vertex lies at the stature of the anthropometry.  Frames: x medial->lateral of the struck (left)
    leg reversed (x points to the pedestrian's right), y anterior, z up.
    """
    M = an.body_mass
    fr = {k: float(v) for k, v in C.UPPER_BODY_MASS_FRACTION.items()}
    us_above_hip = C.US50M.stature - C.US50M.hip_height
    s = (an.stature - an.hip_height) / us_above_hip           # length scale of the upper body
    Llt = float(C.LOWER_TRUNK_LENGTH) * s
    Ltr = float(C.TRUNK_LENGTH) * s
    # pelvis: lower trunk, CoM above the mid-hip point
    m_pel = fr["pelvis"] * M
    z_pel = (1.0 - float(C.LOWER_TRUNK_COM_FROM_OMPH)) * Llt
    rg = [float(r) for r in C.TRUNK_RG]
    hb = float(C.PELVIS_HALF_BREADTH) * s
    I_pel = (m_pel * (rg[0] * Llt) ** 2 + m_pel * hb**2 / 4, m_pel * (rg[1] * Llt) ** 2 + m_pel * hb**2 / 4,
             m_pel * hb**2 / 2)
    # torso (middle + upper trunk) with the arms lumped in: CoM from de Leva's whole-trunk CoM
    m_tr = fr["torso"] * M
    z_trunk = (1.0 - float(C.TRUNK_COM_FROM_C7)) * Ltr                    # above mid-hip
    z_tr_hip = ((fr["pelvis"] + fr["torso"]) * z_trunk - fr["pelvis"] * z_pel) / fr["torso"]
    m_arm = fr["arms"] * M
    z_arm_hip = Ltr - float(C.SHOULDER_BELOW_C7) * s - float(C.ARM_COM_BELOW_SHOULDER) * s
    xs = float(C.SHOULDER_HALF_WIDTH) * s
    m_t = m_tr + m_arm
    z_t_hip = (m_tr * z_tr_hip + m_arm * z_arm_hip) / m_t
    Lt = Ltr - Llt
    I_t = [m_tr * (rg[i] * Lt) ** 2 for i in range(3)]
    d_tr, d_arm = z_tr_hip - z_t_hip, z_arm_hip - z_t_hip
    I_t[0] += m_tr * d_tr**2 + m_arm * d_arm**2                 # about x: vertical offsets
    I_t[1] += m_tr * d_tr**2 + m_arm * (d_arm**2 + xs**2)       # about y: vertical and lateral
    I_t[2] += m_arm * xs**2                                      # about z: lateral
    # head (and neck) on the neck joint at C7
    m_h = fr["head"] * M
    Lh = float(C.HEAD_LENGTH) * s
    z_h_c7 = (an.stature - an.hip_height) - Ltr - float(C.HEAD_COM_FROM_VERTEX) * Lh
    hrg = [float(r) for r in C.HEAD_RG]
    I_h = tuple(m_h * (r * Lh) ** 2 for r in hrg)
    pr, tr, hr = float(C.PELVIS_RADIUS), float(C.TORSO_RADIUS), float(C.HEAD_RADIUS)
    rgba = "0.55 0.6 0.75 0.6"
    head = _body_xml("head", (0, 0, Lt), (m_h, (0, 0, z_h_c7), I_h),
                     [_hinge("neck_flex", (1, 0, 0)), _hinge("neck_lat", (0, 1, 0)), _hinge("neck_rot", (0, 0, 1))],
                     [f'<geom name="head" type="sphere" pos="0 0 {z_h_c7:.6g}" size="{hr}" contype="0" '
                      f'conaffinity="0" rgba="{rgba}"/>'], "")
    torso = _body_xml("torso", (0, 0, Llt), (m_t, (0, 0, z_t_hip - Llt), tuple(I_t)),
                      [_hinge("lumbar_flex", (1, 0, 0)), _hinge("lumbar_lat", (0, 1, 0)),
                       _hinge("lumbar_rot", (0, 0, 1))],
                      [f'<geom name="torso" type="capsule" fromto="0 0 {tr:.6g} 0 0 {Lt - tr:.6g}" size="{tr}" '
                       f'contype="0" conaffinity="0" rgba="{rgba}"/>',
                       f'<geom name="arms" type="capsule" fromto="{-xs:.6g} 0 {z_arm_hip - Llt:.6g} {xs:.6g} 0 '
                       f'{z_arm_hip - Llt:.6g}" size="0.04" contype="0" conaffinity="0" rgba="{rgba}"/>'], head)
    pel_geom = (f'<geom name="pelvis" type="capsule" fromto="{-hb + pr:.6g} 0 {z_pel:.6g} {hb - pr:.6g} 0 {z_pel:.6g}" '
                f'size="{pr}" contype="0" conaffinity="0" rgba="{rgba}"/>')
    data = dict(m_pel=m_pel, z_pel=z_pel, I_pel=I_pel, hb=hb, torso_len=Lt, z_lumbar=Llt, z_head=z_h_c7,
                upper_mass=m_pel + m_t + m_h)
    return pel_geom, torso, data


@dataclasses.dataclass(frozen=True)
class Limb:
    """Static indices of one leg (all numpy).  Local positions are in the named body's frame."""

    prefix: str
    mirrored: bool
    segment_body: np.ndarray        # (9,) body id of femur_1..4, tibia_1..5
    segment_a: np.ndarray           # (9, 3) proximal end of each segment axis (local)
    segment_b: np.ndarray           # (9, 3) distal end (local)
    segment_radius: np.ndarray      # (9,) flesh radius (m)
    bend_dof: np.ndarray            # (7,) dof address of each bending hinge (SECTIONS order)
    bend_stiffness: np.ndarray      # (7,) N m/rad
    bend_damping: np.ndarray        # (7,) N m s/rad
    knee_dof: np.ndarray            # (6,) KNEE_JOINTS order
    ankle_dof: np.ndarray           # (0 or 2,)
    knee_in_femur: np.ndarray       # (3,) knee centre (tibia_1 origin) in the femur_4 frame
    lig_femur_body: int
    lig_tibia_body: int
    lig_femur_local: np.ndarray     # (nlig, 3)
    lig_tibia_local: np.ndarray     # (nlig, 3)
    lig_tendon: np.ndarray          # (nlig,) tendon ids
    condyle_local: np.ndarray       # (2, 3): medial, lateral (femur_4 frame)
    condyle_radius: float
    plateau_point: np.ndarray       # (3,) tibia_1 frame
    eminence_point: np.ndarray      # (2, 3)
    eminence_normal: np.ndarray     # (2, 3)
    foot_body: int
    foot_points: np.ndarray         # (4, 3) foot-ground contact spheres (foot frame)
    foot_point_radius: float


STRUCK_LEG_FIELDS = tuple(f.name for f in dataclasses.fields(Limb) if f.name not in ("prefix", "mirrored"))


def _struck_leg(name: str) -> property:
    return property(lambda self: getattr(self.limbs[0], name), doc=f"``limbs[0].{name}``: the struck leg's")


for _name in STRUCK_LEG_FIELDS:
    setattr(LegModel, _name, _struck_leg(_name))


@functools.lru_cache(maxsize=16)
def build(anthropometry: str = C.AnthropometryName.US50M, ligament_set: str = LigamentSet.VIVAPLUS,
          ankle_locked: bool = False, frontend: str = C.FrontendName.SHAPE1,
          timestep: float = float(C.DEFAULT_TIMESTEP), setup: str = Setup.ISOLATED,
          impact_side: str = Side.LATERAL, flesh: str = Flesh.WOBBLING) -> LegModel:
    """Build the model of one setup (``Scenario.model`` passes the Scenario's fields).

    Args:
      anthropometry: key of ``constants.ANTHROPOMETRIES`` (``constants.AnthropometryName``).
      ligament_set: a ``vocabulary.LigamentSet``: ``"vivaplus"`` (the default, the human's knee), ``"wittek2000"``
        (seed 002) or ``"lenhart2015"``.
      ankle_locked: build without ankle joints (foot welded to the tibia).
      frontend: key of ``constants.FRONTENDS`` (``constants.FrontendName``); only sets the drawn geometry
        (the force laws take heights from ``Params``).
      timestep: integrator step (s).
      setup: a ``vocabulary.Setup``, each built by its own function of ``BUILDERS``: ``"isolated"``
        (:func:`_build_isolated`), ``"standing"`` (:func:`_build_standing`), ``"full_body"``
        (:func:`_build_full_body`) or ``"kajzer"`` (:func:`_build_kajzer`).
      impact_side: a ``vocabulary.Side``: ``"lateral"`` (the struck left leg, as everywhere) or, for setup
        ``"kajzer"`` only, ``"medial"`` (the mirrored right leg, so the impactor, still moving in +x,
        strikes its medial side).
      flesh: a ``vocabulary.Flesh``: ``"rigid"`` or ``"wobbling"`` (each bone piece's flesh share on a lateral
        spring-damper, :func:`_wobbling_xml`).

    Returns:
      A :class:`LegModel`; its ``setup`` is the setup's string.

    Raises:
      ParamError: a name outside its set, or a side the setup does not allow, naming the field and the
        allowed names.
    """
    an = C.ANTHROPOMETRIES[C.AnthropometryName.check("anthropometry", anthropometry)]
    fe = C.FRONTENDS[C.FrontendName.check("frontend", frontend)]
    setup = Setup.check("setup", setup)
    spec = _Spec(an=an, fe=fe, lig=anatomy.ligament_geometry(an, LigamentSet.check("ligament_set", ligament_set)),
                 ankle_locked=ankle_locked, timestep=timestep, setup=setup,
                 impact_side=check_impact_side(setup, impact_side), flesh=Flesh.check("flesh", flesh))
    return BUILDERS[setup](spec)


@dataclasses.dataclass(frozen=True)
class _Spec:
    """The checked arguments of :func:`build`, as each setup's builder reads them."""

    an: C.Anthropometry
    fe: C.FrontEnd
    lig: anatomy.LigamentGeometry
    ankle_locked: bool
    timestep: float
    setup: str
    impact_side: str
    flesh: str

    def limb(self, **kw):
        """:func:`_limb_xml` of this anthropometry, ligament set, ankle and flesh."""
        return _limb_xml(self.an, self.lig, ankle_locked=self.ankle_locked, flesh=self.flesh, **kw)


def _build_isolated(s: _Spec) -> LegModel:
    """The struck leg, free, with the buttock mass at the hip, launched at the fixed front-end (seed 004)."""
    leg, tendons, data = _free_limb(s)
    mj, xml = _compile(s, "limb", _frontend_geoms(s.fe), leg, tendons)
    return _leg_model(s, mj, xml, [("", False, data)])


def _build_standing(s: _Spec) -> LegModel:
    """The same limb standing: its buttock sphere (the specimen's pelvis part and concentrated mass) is also a
    contact body of the front-end parts and of the hood top behind the BLE (the Bunketorp rig of seed 000)."""
    leg, tendons, data = _free_limb(s)
    mj, xml = _compile(s, s.setup, _frontend_geoms(s.fe) + _bonnet_geom(s.fe), leg, tendons)
    butt = _body_id(mj, "buttock")
    # the buttock sphere: a capsule of zero length, on the front-end and on the hood top
    sphere = (np.array([butt]), np.zeros((1, 3)), np.zeros((1, 3)), np.array([BUTTOCK_RADIUS]))
    return _leg_model(s, mj, xml, [("", False, data)], contacts=[sphere],
                      bonnet=[(butt, (0.0, 0.0, 0.0), BUTTOCK_RADIUS)])


def _build_full_body(s: _Spec) -> LegModel:
    """The pedestrian: pelvis (free root), torso with lumped arms, head, and both legs built from the same limb
    model; the struck left leg straight, the right leg forward in walking stance."""
    an = s.an
    hip_sep = float(C.HIP_JOINT_SEPARATION) * an.stature / C.US50M.stature

    def hipj(pre, S):  # hip flexion, abduction, rotation; mirrored (-S a) on the right
        return [_hinge(f"{pre}hip_flex", (1, 0, 0)), _hinge(f"{pre}hip_abd", (0, S, 0)),
                _hinge(f"{pre}hip_rot", (0, 0, S))]

    left, ten_l, dl = s.limb(prefix="", mirror=False, root_pos=(-hip_sep / 2, 0, 0), root_joints=hipj("", 1))
    th = float(C.WALKING_HIP_FLEXION)
    right, ten_r, dr = s.limb(prefix="r_", mirror=True, root_pos=(hip_sep / 2, 0, 0), root_joints=hipj("r_", -1),
                              root_quat=_quat_x(th), foot_quat=_quat_x(-th))
    pel_geom, torso, u = _upper_body_xml(an, hip_sep)
    body_xml = _body_xml("pelvis", (hip_sep / 2, 0, an.hip_height), (u["m_pel"], (0, 0, u["z_pel"]), u["I_pel"]),
                         ['<freejoint name="root"/>'], [pel_geom], left + right + torso)
    mj, xml = _compile(s, "full", _frontend_geoms(s.fe) + _bonnet_geom(s.fe), body_xml, ten_l + ten_r)

    def bid(n):
        return _body_id(mj, n)

    def dof(n):
        return int(mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n)])

    # the pelvis and torso are front-end contact segments too
    hb, pr, tr = u["hb"], float(C.PELVIS_RADIUS), float(C.TORSO_RADIUS)
    trunk = (np.array([bid("pelvis"), bid("torso")]), np.array([[-hb + pr, 0, u["z_pel"]], [0, 0, tr]]),
             np.array([[hb - pr, 0, u["z_pel"]], [0, 0, u["torso_len"] - tr]]), np.array([pr, tr]))
    # the hips, lumbar and neck hinges with passive stiffness and damping
    springs = [(f"{pre}hip_{a}", C.HIP_STIFFNESS, C.HIP_DAMPING) for pre in ("", "r_") for a in ("flex", "abd", "rot")]
    springs += [(f"lumbar_{a}", C.LUMBAR_STIFFNESS, C.LUMBAR_DAMPING) for a in ("flex", "lat", "rot")]
    springs += [(f"neck_{a}", C.NECK_STIFFNESS, C.NECK_DAMPING) for a in ("flex", "lat", "rot")]
    passive = [(dof(n), float(k), float(c)) for n, k, c in springs]
    bonnet = [(bid("pelvis"), (-hb + pr, 0, u["z_pel"]), pr), (bid("pelvis"), (hb - pr, 0, u["z_pel"]), pr),
              (bid("torso"), (0, 0, tr), tr), (bid("torso"), (0, 0, u["torso_len"] - tr), tr),
              (bid("head"), (0, 0, u["z_head"]), float(C.HEAD_RADIUS))]
    return _leg_model(s, mj, xml, [("", False, dl), ("r_", True, dr)], contacts=[trunk], passive=passive,
                      bonnet=bonnet)


def _build_kajzer(s: _Spec) -> LegModel:
    """The rigs of seed 002 Fig. 1: the leg hangs from a fixed torso by a ball-jointed hip, two support screws
    act on the femur, the foot stands on a plate that can slide in x, and the front-end is one padded
    impactor; markers P1-P3 of seed 002 Fig. 3.  A medial impact strikes the mirrored leg."""
    an = s.an
    med = s.impact_side == Side.MEDIAL
    # a ball joint, not three hinges: MJX's kinematics is ~3x slower with three hinges on the root body;
    # its passive stiffness and damping are MuJoCo's own joint spring (computed by MJX)
    hip_ball = (f'<joint name="hip" type="ball" stiffness="{float(C.HIP_STIFFNESS):.6g}" '
                f'damping="{float(C.HIP_DAMPING):.6g}"/>')
    leg, tendons, data = s.limb(prefix="", mirror=med, root_pos=(0, 0, an.hip_height), root_joints=[hip_ball])
    pm = float(C.KAJZER_PLATE_MASS)
    body_xml = (leg + f'<body name="plate" pos="0 0 0"><joint name="plate_x" type="slide" axis="1 0 0"/>'
                f'<inertial pos="0 0 -0.005" mass="{pm:.6g}" diaginertia="{pm * 0.04:.6g} {pm * 0.04:.6g} '
                f'{pm * 0.08:.6g}"/><geom name="plate" type="box" pos="0 0 -0.006" size="0.3 0.3 0.005" '
                f'contype="0" conaffinity="0" rgba="0.7 0.55 0.35 1"/></body>'
                f'<geom name="torso_fixed" type="box" pos="0 0 {an.hip_height + 0.2:.6g}" size="0.17 0.1 0.18" '
                f'contype="0" conaffinity="0" rgba="0.5 0.5 0.6 0.4"/>')
    # one padded impactor, drawn at the shearing-test height (the force law reads Params)
    radius = _frontend_radius(s.fe)
    radius[0] = float(C.KAJZER_IMPACTOR_RADIUS)
    h = an.knee_height - float(C.KAJZER_SHEAR_IMPACT_BELOW_KNEE)
    impactor = (f'<geom name="impactor" type="capsule" fromto="{-radius[0]:.6g} -0.06 {h:.6g} '
                f'{-radius[0]:.6g} 0.06 {h:.6g}" size="{radius[0]:.6g}" contype="0" conaffinity="0" '
                f'rgba="0.3 0.3 0.35 1"/>')
    mj, xml = _compile(s, s.setup, impactor, body_xml, tendons)
    return _leg_model(s, mj, xml, [("", med, data)], frontend_radius=radius,
                      frontend_active=np.array([1.0, 0.0, 0.0]), rig_data=data)


BUILDERS = MappingProxyType({
    Setup.ISOLATED: _build_isolated,
    Setup.STANDING: _build_standing,
    Setup.FULL_BODY: _build_full_body,
    Setup.KAJZER: _build_kajzer,
})


def _free_limb(s: _Spec):
    """The struck leg on a free root joint at the hip, with the buttock body."""
    return s.limb(prefix="", mirror=False, root_pos=(0, 0, s.an.hip_height),
                  root_joints=['<freejoint name="root"/>'], buttock=True)


def _frontend_radius(fe) -> list:
    return [getattr(fe, f"{part}_radius") for part in FRONTEND_PARTS]


def _frontend_geoms(fe) -> str:
    """The front-end's parts, drawn (their contact is a force law in JAX)."""
    out = ""
    for part in FRONTEND_PARTS:
        h = getattr(fe, f"{part}_height")
        r = getattr(fe, f"{part}_radius")
        sb = 0.0 if part == "bumper" else getattr(fe, f"{part}_setback")
        x = -sb - r
        out += (f'<geom name="{part}" type="capsule" fromto="{x:.6g} -0.4 {h:.6g} {x:.6g} 0.4 {h:.6g}" '
                f'size="{r}" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>')
    return out


def _bonnet_geom(fe) -> str:
    """The bonnet top behind the BLE, drawn (its contact is a force law in JAX)."""
    zb = fe.ble_height + fe.ble_radius
    xb = -fe.ble_setback - fe.ble_radius
    return (f'<geom name="bonnet" type="box" pos="{xb - 0.6:.6g} 0 {zb - 0.01:.6g}" size="0.6 0.6 0.01" '
            f'contype="0" conaffinity="0" rgba="0.3 0.3 0.35 0.5"/>')


def _compile(s: _Spec, name: str, vehicle_geoms: str, body_xml: str, tendons: str):
    """(``mujoco.MjModel``, MJCF text) of the model ``mjxleg_<anthropometry>_<name>``: the vehicle (mocap; its
    motion is integrated in JAX) carrying ``vehicle_geoms``, the ground, the bodies and the tendons."""
    xml = f"""<mujoco model="mjxleg_{s.an.name}_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{s.timestep:.6g}" gravity="0 0 {-float(C.G0):.6g}" integrator="Euler">
    <flag contact="disable" constraint="disable" eulerdamp="disable"/>
  </option>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <worldbody>
    <light pos="0 -2 3" dir="0 0.6 -0.8"/>
    <geom name="ground" type="plane" size="3 3 0.1" contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>
    <body name="vehicle" mocap="true" pos="-0.2 0 0">
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>{vehicle_geoms}
    </body>
    {body_xml}
  </worldbody>
  <tendon>{tendons}</tendon>
</mujoco>"""
    return mujoco.MjModel.from_xml_string(xml), xml


def _body_id(mj, name: str) -> int:
    return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name)


def _leg_model(s: _Spec, mj, xml: str, legs, *, contacts=(), passive=(), bonnet=(), frontend_radius=None,
               frontend_active=None, rig_data=None) -> LegModel:
    """The :class:`LegModel` of a compiled setup.

    Args:
      legs: ``(prefix, mirrored, data of _limb_xml)`` of each leg, the struck leg first.
      contacts: further front-end contact segments, each ``(bodies, a, b, radii)`` arrays, after every leg's.
      passive: ``(dof, stiffness, damping)`` of each joint with passive stiffness.
      bonnet: ``(body, local point, radius)`` of each sphere that can land on the bonnet top.
      frontend_radius: the drawn radius of each front-end part (default: the front-end's).
      frontend_active: 1 for each part that strikes (default: all three).
      rig_data: the leg's data for the Kajzer rig's markers, screws and plate (:func:`_rig_fields`).
    """
    limbs = tuple(_limb(mj, s.lig, pre, mir, s.ankle_locked, dd) for pre, mir, dd in legs)
    segments = [(lb.segment_body, lb.segment_a, lb.segment_b, lb.segment_radius) for lb in limbs] + list(contacts)
    pv = np.array(passive, dtype=float).reshape(-1, 3)
    bn = list(bonnet)
    rig_fields = _rig_fields(mj, s.an, limbs[0], rig_data) if rig_data is not None else {}
    return LegModel(
        mj=mj, xml=xml, anthro=s.an, ligaments=s.lig, ankle_locked=s.ankle_locked,
        buttock_body=_body_id(mj, "buttock"),
        vehicle_mocap=int(mj.body_mocapid[_body_id(mj, "vehicle")]),
        frontend_radius=np.array(_frontend_radius(s.fe) if frontend_radius is None else frontend_radius),
        frontend_active=np.ones(3) if frontend_active is None else frontend_active,
        setup=s.setup, limbs=limbs,
        contact_body=np.concatenate([c[0] for c in segments]), contact_a=np.concatenate([c[1] for c in segments]),
        contact_b=np.concatenate([c[2] for c in segments]), contact_radius=np.concatenate([c[3] for c in segments]),
        passive_dof=pv[:, 0].astype(int), passive_stiffness=pv[:, 1], passive_damping=pv[:, 2],
        bonnet_body=np.array([b[0] for b in bn], dtype=int), bonnet_local=np.array([b[1] for b in bn]).reshape(-1, 3),
        bonnet_radius=np.array([b[2] for b in bn]),
        **rig_fields,
    )


def _on_chain(bodies, lengths, depth: float):
    """(body id, local point) of the axis point ``depth`` m distal to the origin of ``bodies[0]``,
    along a straight chain of pieces of ``lengths`` (each piece's frame at its proximal end, axis -z)."""
    edges = np.concatenate([[0.0], np.cumsum(lengths)])
    if not (0.0 <= depth <= edges[-1]):
        raise ValueError(f"depth {depth:g} m is outside the chain (0 to {edges[-1]:g} m)")
    i = int(min(np.searchsorted(edges, depth, side="right") - 1, len(lengths) - 1))
    return int(bodies[i]), np.array([0.0, 0.0, -(depth - edges[i])])


def _rig_fields(mj, an, L0: "Limb", data) -> dict:
    """Markers, support screws and foot plate of the Kajzer rig (seed 002 Figs. 1 and 3)."""
    lengths = np.array([p[3] for p in data["pieces"]])
    fem_b, tib_b = L0.segment_body[:4], L0.segment_body[4:]
    fem_l, tib_l = lengths[:4], lengths[4:]
    p1 = _on_chain(tib_b, tib_l, an.shank_length - float(C.KAJZER_MARKER_P1_ABOVE_ANKLE))
    p2 = _on_chain(tib_b, tib_l, float(C.KAJZER_MARKER_G))
    p3 = _on_chain(fem_b, fem_l, an.thigh_length - float(C.KAJZER_MARKER_P3_ABOVE_KNEE))
    sup = [_on_chain(fem_b, fem_l, float(d)) for d in C.KAJZER_SUPPORT_DEPTHS]
    d0 = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, d0)
    x0 = [float((d0.xpos[b] + d0.xmat[b].reshape(3, 3) @ loc)[0]) for b, loc in sup]
    plate = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "plate")
    pj = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, "plate_x")
    return dict(marker_body=np.array([p1[0], p2[0], p3[0]]), marker_local=np.array([p1[1], p2[1], p3[1]]),
                support_body=np.array([b for b, _ in sup]), support_local=np.array([loc for _, loc in sup]),
                support_x0=np.array(x0), plate_body=int(plate), plate_dof=int(mj.jnt_dofadr[pj]))
