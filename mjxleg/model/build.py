"""Build the MuJoCo model of each setup (MJCF text -> ``mujoco.MjModel``): the isolated or standing limb,
the full-body pedestrian and the Kajzer rig.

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

import mujoco
import numpy as np

from mjxleg import constants as C
from mjxleg.model import anatomy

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
    body: str = "limb"              # "limb" (isolated leg) or "full" (pedestrian)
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
    # the Kajzer rig (seed 002 Fig. 1; body "kajzer")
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


def _slide(name, axis):
    return f'<joint name="{name}" type="slide" axis="{_fmt(axis)}"/>'


def _capsule(name, length, radius, rgba):
    return (f'<geom name="{name}" type="capsule" fromto="0 0 0 0 0 {-length:.6g}" size="{radius:.6g}" '
            f'contype="0" conaffinity="0" rgba="{rgba}"/>')


def _quat_x(angle: float) -> tuple:
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


MIRROR = np.array([-1.0, 1.0, 1.0])  # the right leg is the left one reflected in the sagittal plane x = 0


def _limb_xml(an, lig, *, prefix: str, mirror: bool, ankle_locked: bool, root_pos, root_joints,
              root_quat=None, foot_quat=None, buttock: bool = False):
    """MJCF of one leg (femur_1 ... foot) and its build-time data.

    The right leg (``mirror=True``) is the left one reflected in x: points have x negated, slide axes
    are reflected (S a) and hinge axes are reflected and reversed (-S a), so that the same joint
    values give the mirrored pose; the knee equilibrium, the sign conventions (valgus positive) and
    all force laws are therefore the same for both legs.
    """
    S = MIRROR if mirror else np.ones(3)

    def pt(v):
        return np.asarray(v, float) * S

    def hax(a):
        return -S * np.asarray(a, float) if mirror else np.asarray(a, float)

    def sax(a):
        return S * np.asarray(a, float)

    Lt, Ls, Lf = an.thigh_length, an.shank_length, an.foot_length
    fb = [0.0, *C.FEMUR_SECTIONS.values(), 1.0]
    tb = [0.0, *C.TIBIA_SECTIONS.values(), 1.0]
    fem = _piece_props(Lt, an.thigh_mass, an.thigh_com, an.thigh_rg, fb)
    tib = _piece_props(Ls, an.shank_mass, an.shank_com, an.shank_rg, tb)
    frad = [float(r) for r in C.THIGH_RADIUS]
    srad = [float(r) for r in C.SHANK_RADIUS]
    bone_rgba = "0.85 0.75 0.6 1"
    flesh_rgba = "0.9 0.7 0.6 0.5" if not mirror else "0.75 0.7 0.65 0.5"

    # bending hinge stiffness: EI over the beam length each hinge represents
    def hinge_k(pieces, ei):
        return [ei / (0.5 * (pieces[i][3] + pieces[i + 1][3])) for i in range(len(pieces) - 1)]

    k_f = hinge_k(fem, float(C.FEMUR_EI))
    k_t = hinge_k(tib, float(C.TIBIA_EI))

    def hinge_c(pieces, ks):
        zeta = float(C.BONE_DAMPING_RATIO)
        out = []
        for i, k in enumerate(ks):
            m, c, inert, _ = pieces[i + 1]
            i_eff = inert[1] + m * c * c
            out.append(2 * zeta * math.sqrt(k * i_eff))
        return out

    c_f = hinge_c(fem, k_f)
    c_t = hinge_c(tib, k_t)

    # --- foot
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
                 f'rgba="{bone_rgba}"/>']
    body = _body_xml(f"{prefix}foot", (0, 0, -tib[-1][3]), (an.foot_mass, foot_com, foot_I), ankle_j, foot_geom, "",
                     quat=foot_quat)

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
        body = _body_xml(f"{prefix}tibia_{i + 1}", pos, (mi, (0, 0, -ci), inert), joints, geoms, body, sites)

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
                for k, side in enumerate(("medial", "lateral")))
        if i == 0 and buttock:
            bm = BUTTOCK_COMPILE_MASS
            bi = buttock_inertia(bm)
            extra += (f'<body name="buttock" pos="0 0 0"><inertial pos="0 0 0" mass="{bm}" '
                      f'diaginertia="{bi} {bi} {bi}"/><geom name="buttock" type="sphere" size="{BUTTOCK_RADIUS}" '
                      f'contype="0" conaffinity="0" rgba="0.6 0.6 0.8 0.4"/></body>')
        body = _body_xml(f"{prefix}femur_{i + 1}", pos, (mi, (0, 0, -ci), inert), joints, geoms, body, extra, quat)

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


BODIES = ("limb", "full", "kajzer", "standing")
IMPACT_SIDES = ("lateral", "medial")


@functools.lru_cache(maxsize=16)
def build(anthropometry: str = "us50m", ligament_set: str = "wittek2000", ankle_locked: bool = False,
          frontend: str = "shape1", timestep: float = float(C.DEFAULT_TIMESTEP), body: str = "limb",
          impact_side: str = "lateral") -> LegModel:
    """Build the isolated-limb model, or the full-body pedestrian.

    Args:
      anthropometry: key of ``constants.ANTHROPOMETRIES`` (``"us50m"`` or ``"cn50m"``).
      ligament_set: ``"wittek2000"`` (seed 002) or ``"lenhart2015"``.
      ankle_locked: build without ankle joints (foot welded to the tibia).
      frontend: key of ``constants.FRONTENDS``; only sets the drawn geometry (the force laws
        take heights from ``Params``).
      timestep: integrator step (s).
      body: ``"limb"`` (the struck leg, free, with the buttock mass at the hip), ``"standing"`` (the same
        limb, its buttock sphere, the specimen's pelvis part and concentrated mass, also a contact body of the
        front-end parts and of the hood top behind the BLE: the Bunketorp rig of seed 000), ``"full"``
        (pelvis, torso with lumped arms, head, and both legs built from the same limb model; the
        struck left leg straight, the right leg forward in walking stance) or ``"kajzer"`` (the
        rigs of seed 002 Fig. 1: the leg hangs from a fixed torso by a ball-jointed hip, two
        support screws act on the femur, the foot stands on a plate that can slide in x, and
        the front-end is one padded impactor; markers P1-P3 of seed 002 Fig. 3).
      impact_side: the Kajzer rig only: ``"lateral"`` (the struck left leg, as everywhere) or
        ``"medial"`` (the mirrored right leg, so the impactor, still moving in +x, strikes its
        medial side).

    Returns:
      A :class:`LegModel`.
    """
    if anthropometry not in C.ANTHROPOMETRIES:
        raise ValueError(f"anthropometry must be one of {sorted(C.ANTHROPOMETRIES)}, got {anthropometry!r}")
    if frontend not in C.FRONTENDS:
        raise ValueError(f"frontend must be one of {sorted(C.FRONTENDS)}, got {frontend!r}")
    if body not in BODIES:
        raise ValueError(f"body must be one of {BODIES}, got {body!r}")
    if impact_side not in IMPACT_SIDES or (impact_side != "lateral" and body != "kajzer"):
        raise ValueError(f"impact_side must be one of {IMPACT_SIDES} (other than 'lateral' only for body 'kajzer'), "
                         f"got {impact_side!r} for body {body!r}")
    an = C.ANTHROPOMETRIES[anthropometry]
    fe = C.FRONTENDS[frontend]
    lig = anatomy.ligament_geometry(an, ligament_set)
    full = body == "full"
    rig = body == "kajzer"
    standing = body == "standing"

    hip_sep = float(C.HIP_JOINT_SEPARATION) * an.stature / C.US50M.stature
    if rig:
        med = impact_side == "medial"
        # a ball joint, not three hinges: MJX's kinematics is ~3x slower with three hinges on the root body;
        # its passive stiffness and damping are MuJoCo's own joint spring (computed by MJX)
        hip_ball = (f'<joint name="hip" type="ball" stiffness="{float(C.HIP_STIFFNESS):.6g}" '
                    f'damping="{float(C.HIP_DAMPING):.6g}"/>')
        leg, tendons, ldata = _limb_xml(an, lig, prefix="", mirror=med, ankle_locked=ankle_locked,
                                        root_pos=(0, 0, an.hip_height), root_joints=[hip_ball])
        pm = float(C.KAJZER_PLATE_MASS)
        body_xml = (leg + f'<body name="plate" pos="0 0 0"><joint name="plate_x" type="slide" axis="1 0 0"/>'
                    f'<inertial pos="0 0 -0.005" mass="{pm:.6g}" diaginertia="{pm * 0.04:.6g} {pm * 0.04:.6g} '
                    f'{pm * 0.08:.6g}"/><geom name="plate" type="box" pos="0 0 -0.006" size="0.3 0.3 0.005" '
                    f'contype="0" conaffinity="0" rgba="0.7 0.55 0.35 1"/></body>'
                    f'<geom name="torso_fixed" type="box" pos="0 0 {an.hip_height + 0.2:.6g}" size="0.17 0.1 0.18" '
                    f'contype="0" conaffinity="0" rgba="0.5 0.5 0.6 0.4"/>')
        datas = [("", med, ldata)]
    elif not full:
        leg, tendons, ldata = _limb_xml(an, lig, prefix="", mirror=False, ankle_locked=ankle_locked,
                                        root_pos=(0, 0, an.hip_height), root_joints=['<freejoint name="root"/>'],
                                        buttock=True)
        body_xml = leg
        datas = [("", False, ldata)]
    else:
        def hipj(pre, S):  # hip flexion, abduction, rotation; mirrored (-S a) on the right
            return [_hinge(f"{pre}hip_flex", (1, 0, 0)), _hinge(f"{pre}hip_abd", (0, S, 0)),
                    _hinge(f"{pre}hip_rot", (0, 0, S))]

        left, ten_l, dl = _limb_xml(an, lig, prefix="", mirror=False, ankle_locked=ankle_locked,
                                    root_pos=(-hip_sep / 2, 0, 0), root_joints=hipj("", 1))
        th = float(C.WALKING_HIP_FLEXION)
        right, ten_r, dr = _limb_xml(an, lig, prefix="r_", mirror=True, ankle_locked=ankle_locked,
                                     root_pos=(hip_sep / 2, 0, 0), root_joints=hipj("r_", -1),
                                     root_quat=_quat_x(th), foot_quat=_quat_x(-th))
        pel_geom, torso, udata = _upper_body_xml(an, hip_sep)
        body_xml = _body_xml("pelvis", (hip_sep / 2, 0, an.hip_height),
                             (udata["m_pel"], (0, 0, udata["z_pel"]), udata["I_pel"]),
                             ['<freejoint name="root"/>'], [pel_geom], left + right + torso)
        tendons = ten_l + ten_r
        datas = [("", False, dl), ("r_", True, dr)]

    # --- vehicle (mocap; its motion is integrated in JAX) and ground
    veh_geoms = ""
    fe_radius = [getattr(fe, f"{part}_radius") for part in FRONTEND_PARTS]
    if rig:  # one padded impactor, drawn at the shearing-test height (the force law reads Params)
        fe_radius[0] = float(C.KAJZER_IMPACTOR_RADIUS)
        h = an.knee_height - float(C.KAJZER_SHEAR_IMPACT_BELOW_KNEE)
        veh_geoms += (f'<geom name="impactor" type="capsule" fromto="{-fe_radius[0]:.6g} -0.06 {h:.6g} '
                      f'{-fe_radius[0]:.6g} 0.06 {h:.6g}" size="{fe_radius[0]:.6g}" contype="0" conaffinity="0" '
                      f'rgba="0.3 0.3 0.35 1"/>')
    for part in FRONTEND_PARTS if not rig else ():
        h = getattr(fe, f"{part}_height")
        r = getattr(fe, f"{part}_radius")
        sb = 0.0 if part == "bumper" else getattr(fe, f"{part}_setback")
        x = -sb - r
        veh_geoms += (f'<geom name="{part}" type="capsule" fromto="{x:.6g} -0.4 {h:.6g} {x:.6g} 0.4 {h:.6g}" '
                      f'size="{r}" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>')
    if full or standing:  # the bonnet top behind the BLE, drawn (its contact is a force law in JAX)
        zb = fe.ble_height + fe.ble_radius
        xb = -fe.ble_setback - fe.ble_radius
        veh_geoms += (f'<geom name="bonnet" type="box" pos="{xb - 0.6:.6g} 0 {zb - 0.01:.6g}" size="0.6 0.6 0.01" '
                      f'contype="0" conaffinity="0" rgba="0.3 0.3 0.35 0.5"/>')
    xml = f"""<mujoco model="mjxleg_{anthropometry}_{body}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep:.6g}" gravity="0 0 {-float(C.G0):.6g}" integrator="Euler">
    <flag contact="disable" constraint="disable" eulerdamp="disable"/>
  </option>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <worldbody>
    <light pos="0 -2 3" dir="0 0.6 -0.8"/>
    <geom name="ground" type="plane" size="3 3 0.1" contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>
    <body name="vehicle" mocap="true" pos="-0.2 0 0">
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>{veh_geoms}
    </body>
    {body_xml}
  </worldbody>
  <tendon>{tendons}</tendon>
</mujoco>"""
    mj = mujoco.MjModel.from_xml_string(xml)

    def bid(n):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, n)

    def dof(n):
        return int(mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n)])

    limbs = tuple(_limb(mj, lig, pre, mir, ankle_locked, dd) for pre, mir, dd in datas)
    L0 = limbs[0]
    # front-end contact segments: every leg segment, and for the full body the pelvis and torso
    c_body = [lb.segment_body for lb in limbs]
    c_a = [lb.segment_a for lb in limbs]
    c_b = [lb.segment_b for lb in limbs]
    c_r = [lb.segment_radius for lb in limbs]
    passive, bonnet = [], []
    if full:
        hb, pr = udata["hb"], float(C.PELVIS_RADIUS)
        tr = float(C.TORSO_RADIUS)
        c_body += [np.array([bid("pelvis"), bid("torso")])]
        c_a += [np.array([[-hb + pr, 0, udata["z_pel"]], [0, 0, tr]])]
        c_b += [np.array([[hb - pr, 0, udata["z_pel"]], [0, 0, udata["torso_len"] - tr]])]
        c_r += [np.array([pr, tr])]
        for pre in ("", "r_"):
            passive += [(dof(f"{pre}hip_{a}"), float(C.HIP_STIFFNESS), float(C.HIP_DAMPING))
                        for a in ("flex", "abd", "rot")]
        passive += [(dof(f"lumbar_{a}"), float(C.LUMBAR_STIFFNESS), float(C.LUMBAR_DAMPING))
                    for a in ("flex", "lat", "rot")]
        passive += [(dof(f"neck_{a}"), float(C.NECK_STIFFNESS), float(C.NECK_DAMPING)) for a in ("flex", "lat", "rot")]
        bonnet = [(bid("pelvis"), (-hb + pr, 0, udata["z_pel"]), pr), (bid("pelvis"), (hb - pr, 0, udata["z_pel"]), pr),
                  (bid("torso"), (0, 0, tr), tr), (bid("torso"), (0, 0, udata["torso_len"] - tr), tr),
                  (bid("head"), (0, 0, udata["z_head"]), float(C.HEAD_RADIUS))]
    if standing:   # the buttock sphere (a capsule of zero length) on the front-end and on the hood top
        c_body += [np.array([bid("buttock")])]
        c_a += [np.zeros((1, 3))]
        c_b += [np.zeros((1, 3))]
        c_r += [np.array([BUTTOCK_RADIUS])]
        bonnet = [(bid("buttock"), (0.0, 0.0, 0.0), BUTTOCK_RADIUS)]
    rig_fields = {}
    if rig:
        rig_fields = _rig_fields(mj, an, L0, ldata)
    veh = bid("vehicle")
    pv = np.array(passive, dtype=float).reshape(-1, 3)
    bn = bonnet or []
    return LegModel(
        mj=mj, xml=xml, anthro=an, ligaments=lig, ankle_locked=ankle_locked,
        buttock_body=bid("buttock") if not full else -1,
        vehicle_mocap=int(mj.body_mocapid[veh]),
        frontend_radius=np.array(fe_radius),
        frontend_active=np.array([1.0, 0.0, 0.0]) if rig else np.ones(3),
        body=body, limbs=limbs,
        contact_body=np.concatenate(c_body), contact_a=np.concatenate(c_a), contact_b=np.concatenate(c_b),
        contact_radius=np.concatenate(c_r),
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
