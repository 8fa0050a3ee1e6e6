"""Build the isolated lower-limb MuJoCo model (MJCF text -> ``mujoco.MjModel``).

The struck left leg, world z up, ground at z = 0; the vehicle travels in +x and
strikes the lateral side of the leg, so the leg's medial direction is +x and
its anterior direction is +y (design.md, Frames).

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
(``mjxleg.forces``), so the MJX step has no constraint solver, is cheap, and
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

from . import anatomy
from . import constants as C

FEMUR_BODIES = ("femur_1", "femur_2", "femur_3", "femur_4")
TIBIA_BODIES = ("tibia_1", "tibia_2", "tibia_3", "tibia_4", "tibia_5")
SEGMENT_BODIES = FEMUR_BODIES + TIBIA_BODIES
SECTIONS = tuple(C.FEMUR_SECTIONS) + tuple(C.TIBIA_SECTIONS)
KNEE_JOINTS = ("knee_tx", "knee_ty", "knee_tz", "knee_valgus", "knee_flex", "knee_rot")
ANKLE_JOINTS = ("ankle_flex", "ankle_inv")
FRONTEND_PARTS = ("bumper", "ble", "lbs")
BUTTOCK_COMPILE_MASS = 1.0  # kg; a placeholder for the compiler, replaced at run time by Params.butt_mass
BUTTOCK_RADIUS = float(C.BUTTOCK_SPHERE_RADIUS)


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

    All arrays are numpy (static under ``jit``).  Local positions are in the named body's frame.
    """

    mj: mujoco.MjModel
    xml: str
    anthro: C.Anthropometry
    ligaments: anatomy.LigamentGeometry
    ankle_locked: bool
    # bodies
    segment_body: np.ndarray        # (9,) body id of femur_1..4, tibia_1..5
    segment_a: np.ndarray           # (9, 3) proximal end of each segment axis (local)
    segment_b: np.ndarray           # (9, 3) distal end (local)
    segment_radius: np.ndarray      # (9,) flesh radius (m)
    buttock_body: int
    foot_body: int
    vehicle_mocap: int
    # joints
    bend_dof: np.ndarray            # (7,) dof address of each bending hinge (SECTIONS order)
    bend_stiffness: np.ndarray      # (7,) N m/rad
    bend_damping: np.ndarray        # (7,) N m s/rad
    knee_dof: np.ndarray            # (6,) KNEE_JOINTS order
    ankle_dof: np.ndarray           # (0 or 2,)
    # ligaments
    knee_in_femur: np.ndarray       # (3,) knee centre (tibia_1 origin) in the femur_4 frame
    lig_femur_body: int
    lig_tibia_body: int
    lig_femur_local: np.ndarray     # (nlig, 3)
    lig_tibia_local: np.ndarray     # (nlig, 3)
    lig_tendon: np.ndarray          # (nlig,) tendon ids
    # condyles (centres in femur_4 frame), planes in tibia_1 frame
    condyle_local: np.ndarray       # (2, 3): medial, lateral
    condyle_radius: float
    plateau_point: np.ndarray       # (3,)
    eminence_point: np.ndarray      # (2, 3): plane facing the medial / lateral condyle
    eminence_normal: np.ndarray     # (2, 3)
    # foot-ground contact spheres (foot frame)
    foot_points: np.ndarray         # (4, 3)
    foot_point_radius: float
    frontend_radius: np.ndarray     # (3,) bumper, BLE, LBS cylinder radii (m)

    @property
    def nlig(self) -> int:
        return len(self.ligaments.names)

    @property
    def hip_height(self) -> float:
        return self.anthro.hip_height


def _fmt(v) -> str:
    return " ".join(f"{x:.6g}" for x in np.atleast_1d(v))


def _body_xml(name, pos, inertial, joints, geoms, children, extra=""):
    mi, ipos, inert = inertial
    j = "".join(joints)
    g = "".join(geoms)
    return (f'<body name="{name}" pos="{_fmt(pos)}">{j}'
            f'<inertial pos="{_fmt(ipos)}" mass="{mi:.6g}" diaginertia="{_fmt(inert)}"/>'
            f'{g}{extra}{children}</body>')


def _hinge(name, axis, damping=0.0):
    return f'<joint name="{name}" type="hinge" axis="{_fmt(axis)}" damping="{damping}"/>'


def _slide(name, axis):
    return f'<joint name="{name}" type="slide" axis="{_fmt(axis)}"/>'


def _capsule(name, length, radius, rgba):
    return (f'<geom name="{name}" type="capsule" fromto="0 0 0 0 0 {-length:.6g}" size="{radius:.6g}" '
            f'contype="0" conaffinity="0" rgba="{rgba}"/>')


@functools.lru_cache(maxsize=16)
def build(anthropometry: str = "us50m", ligament_set: str = "wittek2000", ankle_locked: bool = False,
          frontend: str = "shape1", timestep: float = float(C.DEFAULT_TIMESTEP)) -> LegModel:
    """Build the isolated-limb model.

    Args:
      anthropometry: key of ``constants.ANTHROPOMETRIES`` (``"us50m"`` or ``"cn50m"``).
      ligament_set: ``"wittek2000"`` (seed 002) or ``"lenhart2015"``.
      ankle_locked: build without ankle joints (foot welded to the tibia).
      frontend: key of ``constants.FRONTENDS``; only sets the drawn geometry (the force laws
        take heights from ``Params``).
      timestep: integrator step (s).

    Returns:
      A :class:`LegModel`.
    """
    if anthropometry not in C.ANTHROPOMETRIES:
        raise ValueError(f"anthropometry must be one of {sorted(C.ANTHROPOMETRIES)}, got {anthropometry!r}")
    if frontend not in C.FRONTENDS:
        raise ValueError(f"frontend must be one of {sorted(C.FRONTENDS)}, got {frontend!r}")
    an = C.ANTHROPOMETRIES[anthropometry]
    fe = C.FRONTENDS[frontend]
    lig = anatomy.ligament_geometry(an, ligament_set)

    Lt, Ls, Lf = an.thigh_length, an.shank_length, an.foot_length
    fb = [0.0, *C.FEMUR_SECTIONS.values(), 1.0]
    tb = [0.0, *C.TIBIA_SECTIONS.values(), 1.0]
    fem = _piece_props(Lt, an.thigh_mass, an.thigh_com, an.thigh_rg, fb)
    tib = _piece_props(Ls, an.shank_mass, an.shank_com, an.shank_rg, tb)
    frad = [float(r) for r in C.THIGH_RADIUS]
    srad = [float(r) for r in C.SHANK_RADIUS]
    bone_rgba = "0.85 0.75 0.6 1"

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
    foot_pts = np.array([[sx, y, -ah + pr] for y in (heel_y + pr, toe_y - pr) for sx in (hw, -hw)])
    ankle_j = [] if ankle_locked else [_hinge("ankle_flex", (1, 0, 0)), _hinge("ankle_inv", (0, 1, 0))]
    foot_geom = [f'<geom name="foot" type="box" pos="0 {0.5 * (heel_y + toe_y):.6g} {-ah / 2:.6g}" '
                 f'size="0.04 {0.5 * (toe_y - heel_y):.6g} {ah / 2:.6g}" contype="0" conaffinity="0" '
                 f'rgba="{bone_rgba}"/>']
    body = _body_xml("foot", (0, 0, -tib[-1][3]), (an.foot_mass, foot_com, foot_I), ankle_j, foot_geom, "")

    # --- tibia pieces, distal to proximal
    for i in reversed(range(5)):
        mi, ci, inert, li = tib[i]
        if i == 0:
            joints = [_slide("knee_tx", (1, 0, 0)), _slide("knee_ty", (0, 1, 0)), _slide("knee_tz", (0, 0, 1)),
                      _hinge("knee_valgus", (0, 1, 0)), _hinge("knee_flex", (1, 0, 0)),
                      _hinge("knee_rot", (0, 0, 1))]
            pos = (0, 0, -fem[-1][3])
            sites = "".join(f'<site name="{n}_tib" pos="{_fmt(lig.tibia[j])}" size="0.002"/>'
                            for j, n in enumerate(lig.names))
            sites += f'<site name="plateau" pos="0 0 {anatomy.plateau_height(an):.6g}" size="0.003"/>'
        else:
            joints = [_hinge(list(C.TIBIA_SECTIONS)[i - 1], (0, 1, 0))]
            pos = (0, 0, -tib[i - 1][3])
            sites = ""
        geoms = [_capsule(f"tibia_{i + 1}", li, srad[i], "0.9 0.7 0.6 0.5")]
        body = _body_xml(f"tibia_{i + 1}", pos, (mi, (0, 0, -ci), inert), joints, geoms, body, sites)

    # --- femur pieces
    cr = float(C.CONDYLE_RADIUS)
    half = 0.5 * float(C.CONDYLE_SPACING)
    z_cond = anatomy.plateau_height(an) + cr  # knee frame
    knee_in_f4 = np.array([0.0, 0.0, -fem[-1][3]])
    condyles_knee = np.array([[half, 0.0, z_cond], [-half, 0.0, z_cond]])  # medial (+x), lateral
    for i in reversed(range(4)):
        mi, ci, inert, li = fem[i]
        if i == 0:
            joints = ['<freejoint name="root"/>']
            pos = (0, 0, an.hip_height)
        else:
            joints = [_hinge(list(C.FEMUR_SECTIONS)[i - 1], (0, 1, 0))]
            pos = (0, 0, -fem[i - 1][3])
        geoms = [_capsule(f"femur_{i + 1}", li, frad[i], "0.9 0.7 0.6 0.5")]
        extra = ""
        if i == 3:
            extra = "".join(f'<site name="{n}_fem" pos="{_fmt(knee_in_f4 + lig.femur[j])}" size="0.002"/>'
                            for j, n in enumerate(lig.names))
            extra += "".join(
                f'<geom name="condyle_{side}" type="sphere" pos="{_fmt(knee_in_f4 + condyles_knee[k])}" '
                f'size="{cr}" contype="0" conaffinity="0" rgba="0.95 0.95 0.9 1"/>'
                for k, side in enumerate(("medial", "lateral")))
        if i == 0:
            bm = BUTTOCK_COMPILE_MASS
            bi = 0.4 * bm * BUTTOCK_RADIUS**2
            extra += (f'<body name="buttock" pos="0 0 0"><inertial pos="0 0 0" mass="{bm}" '
                      f'diaginertia="{bi} {bi} {bi}"/><geom name="buttock" type="sphere" size="{BUTTOCK_RADIUS}" '
                      f'contype="0" conaffinity="0" rgba="0.6 0.6 0.8 0.4"/></body>')
        body = _body_xml(f"femur_{i + 1}", pos, (mi, (0, 0, -ci), inert), joints, geoms, body, extra)

    # --- vehicle (mocap; its motion is integrated in JAX) and ground
    veh_geoms = ""
    for part in FRONTEND_PARTS:
        h = getattr(fe, f"{part}_height")
        r = getattr(fe, f"{part}_radius")
        sb = 0.0 if part == "bumper" else getattr(fe, f"{part}_setback")
        x = -sb - r
        veh_geoms += (f'<geom name="{part}" type="capsule" fromto="{x:.6g} -0.4 {h:.6g} {x:.6g} 0.4 {h:.6g}" '
                      f'size="{r}" contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>')
    tendons = "".join(
        f'<spatial name="{n}" width="0.0015" rgba="0.8 0.2 0.2 1">'
        f'<site site="{n}_fem"/><site site="{n}_tib"/></spatial>' for n in lig.names)
    xml = f"""<mujoco model="mjxleg_{anthropometry}">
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
    {body}
  </worldbody>
  <tendon>{tendons}</tendon>
</mujoco>"""
    mj = mujoco.MjModel.from_xml_string(xml)

    def bid(n):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, n)

    def dof(n):
        return int(mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n)])

    pieces = fem + tib
    seg_len = np.array([p[3] for p in pieces])
    seg_a = np.zeros((9, 3))
    seg_b = np.zeros((9, 3))
    seg_b[:, 2] = -seg_len
    # the femoral condyle piece and the tibial plateau piece end / start at the knee centre
    em_h = float(C.EMINENCE_HEIGHT)
    em_w = float(C.EMINENCE_HALF_WIDTH)
    ph = anatomy.plateau_height(an)
    slope = math.atan2(em_h, em_w)
    # plane facing the medial condyle (x > 0): through the apex, normal tilted towards +x
    em_pt = np.array([[0.0, 0.0, ph + em_h], [0.0, 0.0, ph + em_h]])
    em_n = np.array([[math.sin(slope), 0.0, math.cos(slope)], [-math.sin(slope), 0.0, math.cos(slope)]])
    veh = bid("vehicle")
    return LegModel(
        mj=mj, xml=xml, anthro=an, ligaments=lig, ankle_locked=ankle_locked,
        segment_body=np.array([bid(n) for n in SEGMENT_BODIES]),
        segment_a=seg_a, segment_b=seg_b, segment_radius=np.array(frad + srad),
        buttock_body=bid("buttock"), foot_body=bid("foot"), vehicle_mocap=int(mj.body_mocapid[veh]),
        bend_dof=np.array([dof(n) for n in SECTIONS]),
        bend_stiffness=np.array(k_f + k_t), bend_damping=np.array(c_f + c_t),
        knee_dof=np.array([dof(n) for n in KNEE_JOINTS]),
        ankle_dof=np.array([] if ankle_locked else [dof(n) for n in ANKLE_JOINTS], dtype=int),
        knee_in_femur=knee_in_f4, lig_femur_body=bid("femur_4"), lig_tibia_body=bid("tibia_1"),
        lig_femur_local=knee_in_f4 + lig.femur, lig_tibia_local=lig.tibia.copy(),
        lig_tendon=np.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_TENDON, n) for n in lig.names]),
        condyle_local=knee_in_f4 + condyles_knee, condyle_radius=cr,
        plateau_point=np.array([0.0, 0.0, ph]), eminence_point=em_pt, eminence_normal=em_n,
        foot_points=foot_pts, foot_point_radius=pr,
        frontend_radius=np.array([getattr(fe, f"{part}_radius") for part in FRONTEND_PARTS]),
    )
