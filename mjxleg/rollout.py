"""The batched rollout: one ``jit`` of ``scan`` over time of the ``vmap``-ed step, over MJX.

Each step (design.md; default ``engine="tree"``: steps 1 and 3 by ``mjxleg.dynamics``, unrolled):
  1. ``mjx.fwd_position`` + ``mjx.fwd_velocity`` at the current state (as MuJoCo C's
     ``mj_step1``),
  2. the custom force laws in JAX (ligaments, condyle contact, bone bending hinges,
     front-end characteristics, foot-ground contact) written to ``qfrc_applied`` and
     ``xfrc_applied``,
  3. ``fwd_actuation`` + ``fwd_acceleration`` + semi-implicit Euler (as ``mj_step2``; the
     model has no constraints, so there is no solver),
  4. update of the carried damage state and the running peaks.

The same ``custom_forces`` function is used by the MuJoCo C reference in the tests.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from . import constants as C
from . import dynamics, tracecache
from . import forces as F
from . import fracture as fracture_lib
from . import metrics as M
from .model import BUTTOCK_RADIUS, SECTIONS, LegModel
from .params import Params
from .scenario import Scenario

TRACE_COUNT = {"rollout": 0}  # incremented each time a rollout is traced (recompile guard in tests)

SOFT_PEAK_TEMPERATURE = {k: float(v) for k, v in C.SOFT_PEAK_TEMPERATURE.items()}


class Kin(NamedTuple):
    """The kinematic quantities the force laws read (from mjx.Data or mujoco.MjData)."""

    qpos: Any
    qvel: Any
    xpos: Any
    xmat: Any     # (nbody, 3, 3)
    xipos: Any
    cvel: Any     # (nbody, 6): angular, linear at subtree_com[rootid]
    subtree_com: Any


def kin_from_mjx(d: mjx.Data) -> Kin:
    return Kin(d.qpos, d.qvel, d.xpos, d.xmat, d.xipos, d.cvel, d.subtree_com)


def kin_from_mujoco(d: mujoco.MjData) -> Kin:
    return Kin(*(np.array(x) for x in (d.qpos, d.qvel, d.xpos, d.xmat.reshape(-1, 3, 3), d.xipos, d.cvel,
                                      d.subtree_com)))


class ForceState(NamedTuple):
    """Carried state the force laws need (all jax arrays)."""

    veh_x: Any          # bumper face position (m)
    veh_v: Any          # vehicle velocity (m/s)
    fe_pen_max: Any     # (3, nc) max penetration per front-end part and contact segment
    lig_peak_strain: Any  # (nlimb, nlig)
    fracture: Any = None  # fracture.FractureState of every bone section (nlimb, 7); None: intact bones


def _points(lm: LegModel, k: Kin, body, local):
    """World position and velocity of points rigidly attached to ``body`` (static or traced ids)."""
    body = jnp.asarray(body)
    R = k.xmat[body]
    local = jnp.asarray(local)
    p = k.xpos[body] + sum(R[..., :, j] * local[..., None, j] for j in range(3))  # R @ local, written out
    root = jnp.asarray(lm.mj.body_rootid)[body]
    cv = k.cvel[body]
    v = cv[..., 3:] + jnp.cross(cv[..., :3], p - k.subtree_com[root])
    return p, v


def _accumulate(nbody, k: Kin, bodies, points, forces):
    """``xfrc_applied`` (nbody, 6): the forces at ``points`` on ``bodies`` (static ids) as wrenches at
    each body's ``xipos``.  The sum per body is written out over the static rows (a scatter-add is
    a separate, slow loop on XLA:CPU)."""
    bodies = np.asarray(bodies)
    torque = jnp.cross(points - k.xipos[bodies], forces)
    w = jnp.concatenate([forces, torque], axis=-1)
    zero = jnp.zeros(6, w.dtype)
    rows = [[int(r) for r in np.flatnonzero(bodies == b)] for b in range(nbody)]
    return jnp.stack([sum((w[r] for r in rr[1:]), w[rr[0]]) if rr else zero for rr in rows])


def _frontend_geometry(lm: LegModel, p: Params, veh_x):
    """Centres (x, z) and radii of the three front-end parts, and their curves (scaled)."""
    fe_r = jnp.asarray(lm.frontend_radius)
    setback = jnp.stack([jnp.zeros_like(p.ble_setback), p.ble_setback, p.lbs_setback])
    x = veh_x - setback - fe_r
    z = jnp.stack([p.bumper_height, p.ble_height, p.lbs_height])
    scale = jnp.stack([p.bumper_stiffness_scale, p.ble_stiffness_scale, p.lbs_stiffness_scale])
    curves = jnp.stack([p.bumper_curve, p.ble_curve, p.lbs_curve])  # (3, 2, n)
    return jnp.stack([x, z], -1), fe_r, curves, scale


def frontend_penetration(lm: LegModel, k: Kin, p: Params, veh_x):
    """Penetration (3, nc) of each front-end part into each contact segment, with contact data.

    The part is its cylinder in front of its axis and a slab behind it (``forces.part_penetration``), so a
    segment driven past the axis keeps being pushed instead of passing through the car.

    Returns:
      (pen (3, nc), closest points (3, nc, 3), push normals (3, nc, 2) in x-z, curves, force scales).
    """
    a, va = _points(lm, k, lm.contact_body, lm.contact_a)
    b, _ = _points(lm, k, lm.contact_body, lm.contact_b)
    centre, fe_r, curves, scale = _frontend_geometry(lm, p, veh_x)
    t, q, sep = jax.vmap(lambda c: jax.vmap(F.closest_point_xz, in_axes=(0, 0, None))(a, b, c))(centre)
    pen, n2 = F.part_penetration(sep, jnp.asarray(lm.contact_radius)[None, :] + fe_r[:, None])
    return pen, q, n2, curves, scale


def _condyle_pairs(lm):
    """The 4 condyle contact pairs of a leg: plane points and normals (tibia_1 frame) and condyle index.

    Order: medial-plateau, lateral-plateau, medial-eminence, lateral-eminence
    (``metrics.condyle_forces`` sums them per condyle).  ``lm`` is a ``LegModel`` or a ``Limb``.
    """
    plane_local = np.stack([lm.plateau_point, lm.plateau_point, lm.eminence_point[0], lm.eminence_point[1]])
    normal_local = np.stack([[0, 0, 1.0], [0, 0, 1.0], lm.eminence_normal[0], lm.eminence_normal[1]])
    return plane_local, normal_local, np.array([0, 1, 0, 1])


def _ground_contact(lm: LegModel, k: Kin, p: Params, body, local, radius, surface_vx=0.0):
    """Penalty contact and regularised friction of spheres on the ground z = 0, or on a plate at
    z = 0 moving in x at ``surface_vx``: (points, forces on the spheres)."""
    fp, fv = _points(lm, k, body, local)
    gpen = radius - fp[:, 2]
    gn = F.penalty_contact(gpen, -fv[:, 2], float(C.GROUND_STIFFNESS), float(C.GROUND_DAMPING))
    vt_g = (fv - jnp.stack([surface_vx, 0.0 * surface_vx, 0.0 * surface_vx])) * jnp.array([1.0, 1.0, 0.0])
    ft_g = F.regularized_friction(vt_g, gn, p.ground_friction, float(C.FRICTION_VEL_EPS))
    return fp - jnp.array([0.0, 0.0, 1.0]) * radius, ft_g + gn[:, None] * jnp.array([0.0, 0.0, 1.0])


def limb_forces(lm: LegModel, limb, p: Params, k: Kin, peak_prev, dtype, alpha=1.0):
    """Ligament, condyle, bending-hinge and passive knee/ankle forces of one leg.

    ``alpha`` (scalar or (7,)) is the fracturable-joint coefficient of each bending hinge.

    Returns (bodies, points, forces) for the Cartesian forces, (dofs, generalised forces) and an aux dict.
    """
    bodies, pts, frc = [], [], []
    nlig = len(limb.lig_tendon)
    # --- ligaments
    lg = lm.ligaments
    pf, vf = _points(lm, k, np.full(nlig, limb.lig_femur_body), limb.lig_femur_local)
    pt, vt = _points(lm, k, np.full(nlig, limb.lig_tibia_body), limb.lig_tibia_local)
    dvec = pt - pf
    length = F.safe_norm(dvec)
    u = dvec / jnp.maximum(length, 1e-9)[:, None]
    lvel = F.dot_last(vt - vf, u)
    rest = jnp.asarray(lg.rest_length, dtype)
    strain_now = length / rest - 1.0
    peak = jnp.maximum(peak_prev, strain_now)
    damage = F.rupture_damage(peak, p.lig_rupture_strain, p.damage_width)
    tension, strain = F.ligament_force(length, lvel, rest, jnp.asarray(lg.stiffness, dtype) * p.lig_stiffness_scale,
                                       p.lig_damping, p.lig_toe_strain, damage)
    bodies += [np.full(nlig, limb.lig_femur_body), np.full(nlig, limb.lig_tibia_body)]
    pts += [pf, pt]
    frc += [tension[:, None] * u, -tension[:, None] * u]

    # --- condyles on the tibial plateau and the eminence planes
    cf, _ = _points(lm, k, np.full(2, limb.lig_femur_body), limb.condyle_local)
    Rt = k.xmat[limb.lig_tibia_body]
    plane_local, normal_local, which = _condyle_pairs(limb)
    ppt = k.xpos[limb.lig_tibia_body] + plane_local @ Rt.T
    nrm = normal_local @ Rt.T
    centre = cf[which]
    pen = limb.condyle_radius - F.dot_last(centre - ppt, nrm)
    cpt = centre - limb.condyle_radius * nrm
    _, vc_f = _points(lm, k, np.full(4, limb.lig_femur_body), _to_local(k, limb.lig_femur_body, cpt))
    _, vc_t = _points(lm, k, np.full(4, limb.lig_tibia_body), _to_local(k, limb.lig_tibia_body, cpt))
    pen_rate = -F.dot_last(vc_f - vc_t, nrm)
    fn = F.penalty_contact(pen, pen_rate, p.condyle_stiffness, p.condyle_damping)
    bodies += [np.full(4, limb.lig_femur_body), np.full(4, limb.lig_tibia_body)]
    pts += [cpt, cpt]
    frc += [fn[:, None] * nrm, -fn[:, None] * nrm]

    # --- bone bending hinges: seed 000's fracturable joints (alpha = 1 while intact)
    dofs, gen = [], []
    ang, rate = k.qpos[_qadr(lm, limb.bend_dof)], k.qvel[limb.bend_dof]
    moment = F.bending_moment(ang, rate, jnp.asarray(limb.bend_stiffness) * p.bone_stiffness_scale,
                              jnp.asarray(limb.bend_damping) * jnp.sqrt(p.bone_stiffness_scale), alpha)
    dofs.append(limb.bend_dof)
    gen.append(-moment)
    # --- passive knee and ankle
    kq = _qadr(lm, limb.knee_dof)
    dofs.append(limb.knee_dof)
    gen.append(knee_soft_tissue(k.qpos[kq], k.qvel[limb.knee_dof]))
    if len(limb.ankle_dof):
        aq = _qadr(lm, limb.ankle_dof)
        dofs.append(limb.ankle_dof)
        gen.append(-float(C.ANKLE_STIFFNESS) * k.qpos[aq] - float(C.ANKLE_DAMPING) * k.qvel[limb.ankle_dof])
    aux = dict(lig_length=length, lig_strain=strain, lig_peak_strain=peak, lig_damage=damage, lig_force=tension,
               condyle_force=M.condyle_forces(fn), condyle_pen=jnp.max(pen), section_moment=moment,
               **dict(zip(("knee_shear", "knee_bending"), M.knee_shear_and_bending(k.qpos[kq]))))
    return (bodies, pts, frc), (dofs, gen), aux


def custom_forces(lm: LegModel, sc: Scenario, p: Params, k: Kin, fs: ForceState):
    """All custom forces at one instant.

    Returns:
      (qfrc_applied (nv,), xfrc_applied (nbody, 6), aux dict of channels and quantities; the leg
      channels are those of the struck leg, ``limbs[0]``).
    """
    nbody, nv = lm.mj.nbody, lm.mj.nv
    dtype = jnp.asarray(k.qpos).dtype  # float32 unless x64 is enabled, also for MuJoCo C inputs
    qfrc = jnp.zeros(nv, dtype)
    bodies, pts, frc = [], [], []

    # --- each leg: ligaments, condyles, bending hinges, passive knee and ankle
    limb_aux = []
    alphas = (1.0,) * len(lm.limbs) if fs.fracture is None else fracture_lib.alpha(fs.fracture)
    for i, limb in enumerate(lm.limbs):
        (b, pp, ff), (dofs, gen), la = limb_forces(lm, limb, p, k, fs.lig_peak_strain[i], dtype, alphas[i])
        bodies += b
        pts += pp
        frc += ff
        for dd, gg in zip(dofs, gen):
            qfrc = qfrc.at[dd].add(gg)
        limb_aux.append(la)

    # --- front-end parts against every contact segment
    pen_fe, q, n2, curves, scale = frontend_penetration(lm, k, p, fs.veh_x)
    nc = len(lm.contact_body)
    seg_body = np.broadcast_to(lm.contact_body, (3, nc))
    _, vq = _points(lm, k, seg_body, _to_local(k, seg_body, q))
    n3 = jnp.stack([n2[..., 0], jnp.zeros_like(n2[..., 0]), n2[..., 1]], -1)
    vrel = vq - jnp.stack([fs.veh_v, 0.0 * fs.veh_v, 0.0 * fs.veh_v])
    pen_rate_fe = -F.dot_last(vrel, n3)
    pen_max = jnp.maximum(fs.fe_pen_max, pen_fe)
    f_el = jax.vmap(lambda pe, pm, cv, s: F.hysteresis_force(pe, pm, cv[0], cv[1] * s, p.frontend_elastic_fraction))(
        pen_fe, pen_max, curves, scale)
    fn_fe = jnp.where(pen_fe > 0, jnp.maximum(f_el + p.frontend_damping * pen_rate_fe, 0.0), 0.0)
    if not np.all(lm.frontend_active):  # the Kajzer rig: only the impactor strikes
        fn_fe = fn_fe * jnp.asarray(lm.frontend_active, dtype)[:, None]
    vt_fe = vrel + pen_rate_fe[..., None] * n3
    ft_fe = F.regularized_friction(vt_fe, fn_fe, p.car_friction, float(C.FRICTION_VEL_EPS))
    f_leg = fn_fe[..., None] * n3 + ft_fe
    bodies.append(seg_body.reshape(-1))
    pts.append(q.reshape(-1, 3))
    frc.append(f_leg.reshape(-1, 3))
    part_force_vec = jnp.sum(f_leg, axis=1)  # (3, 3)
    part_force = F.safe_norm(part_force_vec)
    # contact force on each bone segment of each leg (the fracture criterion's load), (nlimb, 9): the
    # contact segments are the legs' 9 segments each, in limb order, then (full body) pelvis and torso
    nseg = len(lm.limbs[0].segment_body)
    segment_force = F.safe_norm(jnp.sum(f_leg, axis=0))[: len(lm.limbs) * nseg].reshape(len(lm.limbs), nseg)
    veh_force_x = -jnp.sum(f_leg[..., 0])

    # --- feet on the ground
    if sc.setup in ("standing", "full_body"):
        for limb in lm.limbs:
            gp, gf = _ground_contact(lm, k, p, np.full(4, limb.foot_body), limb.foot_points, limb.foot_point_radius)
            bodies.append(np.full(4, limb.foot_body))
            pts.append(gp)
            frc.append(gf)

    # --- the Kajzer rig: foot on the plate (fixed, or free in x), femur support screws, markers
    rig = {}
    if lm.body == "kajzer":
        vx_plate = k.qvel[lm.plate_dof]
        gp, gf = _ground_contact(lm, k, p, np.full(4, lm.foot_body), lm.foot_points, lm.foot_point_radius, vx_plate)
        # the plate takes the reaction only when it is free (plate_free = 1); fixed, it stays at rest
        bodies += [np.full(4, lm.foot_body), np.full(4, lm.plate_body)]
        pts += [gp, gp]
        frc += [gf, -p.plate_free * gf]
        sp, _ = _points(lm, k, lm.support_body, lm.support_local)
        comp = p.support_stiffness * (sp[:, 0] - jnp.asarray(lm.support_x0, dtype))  # compressive force, N
        bodies.append(lm.support_body)
        pts.append(sp)
        frc.append(jnp.stack([-comp, 0.0 * comp, 0.0 * comp], -1))
        mp, _ = _points(lm, k, lm.marker_body, lm.marker_local)
        rig = dict(support_force=comp, marker_pos=mp, plate_x=k.qpos[_qadr(lm, [lm.plate_dof])[0]])

    # --- full body: passive hips, lumbar spine and neck; pelvis, torso and head on the bonnet top
    if len(lm.passive_dof):
        pq = _qadr(lm, lm.passive_dof)
        qfrc = qfrc.at[lm.passive_dof].add(-jnp.asarray(lm.passive_stiffness) * k.qpos[pq]
                                           - jnp.asarray(lm.passive_damping) * k.qvel[lm.passive_dof])
    if len(lm.bonnet_body):
        bp, bf = bonnet_contact(lm, k, p, fs)
        bodies.append(lm.bonnet_body)
        pts.append(bp)
        frc.append(bf)
        veh_force_x = veh_force_x - jnp.sum(bf[:, 0])

    xfrc = _accumulate(nbody, k, np.concatenate(bodies), jnp.concatenate(pts), jnp.concatenate(frc))
    la = limb_aux[0]
    aux = dict(la, part_force=part_force, fe_pen=pen_fe, fe_pen_max=pen_max, veh_force_x=veh_force_x,
               lig_peak_strain=jnp.stack([a["lig_peak_strain"] for a in limb_aux]),
               hinge_force_all=fracture_lib.hinge_force(segment_force),
               section_moment_all=jnp.stack([a["section_moment"] for a in limb_aux]),
               struck_lig_peak_strain=la["lig_peak_strain"], **rig)
    return qfrc, xfrc, aux


def bonnet_contact(lm: LegModel, k: Kin, p: Params, fs: ForceState):
    """The bonnet top: a horizontal surface at the top of the BLE, behind its leading edge.

    A sphere of the pelvis, torso or head that is behind the BLE axis and less than
    ``BONNET_DEPTH`` below the surface is pushed up by a linear penalty with damping, with
    car-front friction (constants: ASSUMPTION values).  Returns (contact points, forces).
    """
    bp, bv = _points(lm, k, lm.bonnet_body, lm.bonnet_local)
    r_ble = jnp.asarray(lm.frontend_radius)[1]
    x_edge = fs.veh_x - p.ble_setback - r_ble
    z_top = p.ble_height + r_ble
    pen = z_top + jnp.asarray(lm.bonnet_radius) - bp[:, 2]
    on = (bp[:, 0] < x_edge) & (pen < float(C.BONNET_DEPTH))
    vrel = bv - jnp.stack([fs.veh_v, 0.0 * fs.veh_v, 0.0 * fs.veh_v])
    fn = F.penalty_contact(jnp.where(on, pen, -1.0), -vrel[:, 2], float(C.BONNET_STIFFNESS),
                           float(C.BONNET_DAMPING))
    ft = F.regularized_friction(vrel * jnp.array([1.0, 1.0, 0.0]), fn, p.car_friction, float(C.FRICTION_VEL_EPS))
    cp = bp - jnp.array([0.0, 0.0, 1.0]) * jnp.asarray(lm.bonnet_radius)[:, None]
    return cp, ft + fn[:, None] * jnp.array([0.0, 0.0, 1.0])


def _to_local(k: Kin, body, p):
    """World point -> local coordinates of ``body``."""
    body = jnp.asarray(body)
    R = k.xmat[body]
    d = p - k.xpos[body]
    return sum(R[..., j, :] * d[..., j, None] for j in range(3))  # R.T @ d, written out


# ----------------------------------------------------------------------------------------------
# Model per variant, initial state
# ----------------------------------------------------------------------------------------------
def variant_model(lm: LegModel, m: mjx.Model, p: Params) -> mjx.Model:
    """The MJX model with the buttock mass of ``p`` (0 kg is fine at run time)."""
    b = lm.buttock_body
    if b < 0:  # the full body has no buttock mass
        return m
    mass = m.body_mass.at[b].set(p.butt_mass)
    ib = 0.4 * p.butt_mass * BUTTOCK_RADIUS**2
    inertia = m.body_inertia.at[b].set(jnp.stack([ib, ib, ib]))
    return m.replace(body_mass=mass, body_inertia=inertia)


def _qadr(lm: LegModel, dofs) -> np.ndarray:
    """qpos addresses of single-DOF joints given by their dof addresses."""
    return np.array([lm.mj.jnt_qposadr[lm.mj.dof_jntid[i]] for i in dofs], dtype=int)


def _knee_qadr(lm):
    return _qadr(lm, lm.knee_dof)


def _rot(axis: int, a):
    c, s = jnp.cos(a), jnp.sin(a)
    o, z = jnp.ones_like(a), jnp.zeros_like(a)
    if axis == 0:
        return jnp.array([[o, z, z], [z, c, -s], [z, s, c]])
    if axis == 1:
        return jnp.array([[c, z, s], [z, o, z], [-s, z, c]])
    return jnp.array([[c, -s, z], [s, c, z], [z, z, o]])


def knee_pose(q):
    """Tibia_1 pose in its parent frame from the 6 knee DOFs, composed as MuJoCo does.

    Slides x, y, z first (parent axes), then hinges y (valgus), x (flexion), z (axial), each about
    the already rotated axes.  Valgus comes first so that the Euler-angle singularity sits at
    90 deg of flexion, far from what a lateral impact does in 50 ms.
    Returns (translation (3,), rotation (3, 3)).
    """
    R = _rot(1, q[3]) @ _rot(0, q[4]) @ _rot(2, q[5])
    return q[:3], R


def knee_energy(lm: LegModel, p: Params, q):
    """Elastic energy (J) of the ligaments, condyle contacts and knee soft tissue at knee DOFs ``q``.

    Uses the same geometry and laws as ``custom_forces`` (without damping and rupture), so its
    minimum is the static equilibrium of the knee.  The Blankevoort energy per ligament is
    ``l0 k e^3 / (6 e_t)`` in the toe region and continues with the linear law beyond it.
    """
    t, R = knee_pose(q)
    knee = jnp.asarray(lm.knee_in_femur)
    to_f4 = lambda x: knee + t + x @ R.T  # noqa: E731  tibia_1 local -> femur_4 frame
    lg = lm.ligaments
    pt = to_f4(jnp.asarray(lm.lig_tibia_local))
    length = F.safe_norm(pt - jnp.asarray(lm.lig_femur_local))
    l0 = jnp.asarray(lg.rest_length)
    k = jnp.asarray(lg.stiffness) * p.lig_stiffness_scale
    et = p.lig_toe_strain
    e = jnp.maximum(length / l0 - 1.0, 0.0)
    toe = k * e**3 / (6 * et)
    lin = k * (et**2 / 6 + (e**2 - et**2) / 2 - et * (e - et) / 2)
    u_lig = jnp.sum(l0 * jnp.where(e <= et, toe, lin))
    plane_local, normal_local, which = _condyle_pairs(lm)
    plane_pt = to_f4(jnp.asarray(plane_local))
    nrm = jnp.asarray(normal_local) @ R.T
    centre = jnp.asarray(lm.condyle_local)[which]
    pen = jnp.maximum(lm.condyle_radius - jnp.sum((centre - plane_pt) * nrm, -1), 0.0)
    u_con = 0.5 * p.condyle_stiffness * jnp.sum(pen**2)
    ks = jnp.asarray(KNEE_SOFT_TISSUE_K)
    k3 = jnp.asarray(KNEE_SOFT_TISSUE_K3)
    return u_lig + u_con + jnp.sum(0.5 * ks * q**2 + 0.25 * k3 * q**4)


KNEE_SOFT_TISSUE_K = np.array([float(C.KNEE_SOFT_TISSUE_TRANS)] * 3 + [float(C.KNEE_SOFT_TISSUE_ROT)] * 3)
KNEE_SOFT_TISSUE_K3 = np.array([0.0] * 3 + [float(C.KNEE_SOFT_TISSUE_ROT3)] * 3)


def knee_soft_tissue(q, qd):
    """Generalised force of the soft tissue crossing the knee: ``-(k q + k3 q^3) - c qd`` per DOF."""
    kd = np.array([float(C.KNEE_TRANS_DAMPING)] * 3 + [float(C.KNEE_ROT_DAMPING)] * 3)
    return -(KNEE_SOFT_TISSUE_K * q + KNEE_SOFT_TISSUE_K3 * q**3) - kd * qd


SETTLE_DOFS = np.array([0, 1, 2, 3, 5])  # knee DOFs solved for; flexion stays at the straight pose


def settle_knee(lm: LegModel, p: Params, iters: int = 30):
    """Knee DOFs at static equilibrium under ligament pre-tension and condyle contact.

    Newton iterations on ``knee_energy`` over the three translations, valgus and axial rotation;
    derivatives with respect to ``p`` come from the implicit function theorem
    (``jax.lax.custom_root``), not from unrolling the iterations.  Flexion is a mechanism of the knee (only muscles
    set it), so it stays at the straight standing pose of the seeds.
    Returns the 6 knee DOF values.
    """
    def energy(x):
        return knee_energy(lm, p, jnp.zeros(6, x.dtype).at[SETTLE_DOFS].set(x))

    g = jax.grad(energy)
    h = jax.hessian(energy)

    def newton_solve(grad_fn, x0):
        def newton(x, _):
            H = h(x)
            dx = -jnp.linalg.solve(H + 1e-9 * jnp.eye(len(x)) * jnp.trace(H), grad_fn(x))
            return x + jnp.clip(dx, -2e-3, 2e-3), None

        x, _ = jax.lax.scan(newton, x0, None, length=iters)
        return x

    def tangent_solve(lin, y):  # implicit-function derivative: one solve with the Hessian
        return jnp.linalg.solve(jax.jacfwd(lin)(y), y)

    x0 = jnp.zeros(len(SETTLE_DOFS)).at[2].set(-1e-3)
    x = jax.lax.custom_root(g, x0, newton_solve, tangent_solve)
    return jnp.zeros(6, x.dtype).at[SETTLE_DOFS].set(x)


class Carry(NamedTuple):
    d: Any
    fs: ForceState
    peaks: dict
    soft: dict
    prev_v: Any        # impact-point velocity at the previous step (m/s)
    t_rupture: Any     # (nlig,) first time peak strain >= rupture strain (s), inf if none
    lig_l_init: Any    # (nlig,) initial ligament lengths (m)
    step_i: Any        # step counter
    accel_hist: Any    # (nstep,) impact-level tibia acceleration, for the CFC-filtered peak
    marker0: Any       # (3, 3) Kajzer markers P1-P3 at t = 0 (zeros without the rig)


def _impact_point(lm: LegModel, p: Params):
    """Tibia piece and local point at bumper height (for the tibia acceleration)."""
    an = lm.anthro
    piece_len = an.shank_length * 0.2
    depth = an.knee_height - p.bumper_height
    idx = jnp.clip(jnp.floor(depth / piece_len), 0, 4).astype(jnp.int32)
    local_z = jnp.clip(-(depth - idx * piece_len), -piece_len, 0.0)
    body = jnp.asarray(lm.segment_body[4:])[idx]
    return body, jnp.stack([0.0 * local_z, 0.0 * local_z, local_z])


def initial_carry(lm: LegModel, sc: Scenario, m: mjx.Model, p: Params) -> Carry:
    """State at t = 0: knee settled, leg (isolated) or vehicle (standing) at ``p.speed``."""
    tree = dynamics.tree_of(lm.mj) if sc.engine == "tree" else None
    d = dynamics.initial_state(tree, m.body_mass.dtype) if tree is not None else mjx.make_data(m)
    q_knee = settle_knee(lm, p).astype(d.qpos.dtype)
    # every leg has the same knee equilibrium (the right leg's joint axes are mirrored, model._limb_xml)
    for limb in lm.limbs:
        d = d.replace(qpos=d.qpos.at[_qadr(lm, limb.knee_dof)].set(q_knee))
    dtype = d.qpos.dtype
    if sc.setup == "isolated":
        d = d.replace(qvel=d.qvel.at[0].set(-p.speed))
        veh_v = jnp.zeros((), dtype)
    else:
        veh_v = jnp.asarray(p.speed, dtype)
    if tree is not None:
        k, _ = kinematics(lm, tree, m, d)
    else:
        d = mjx.fwd_position(m, d)
        d = mjx.fwd_velocity(m, d)
        k = kin_from_mjx(d)
    pen0, *_ = frontend_penetration(lm, k, p, jnp.asarray(0.0, dtype))
    pen0 = jnp.where(jnp.asarray(lm.frontend_active)[:, None] > 0, pen0, -jnp.inf)  # parts that strike
    veh_x0 = -(jnp.max(pen0) + float(C.INITIAL_GAP))
    l_init_all = []
    for limb in lm.limbs:
        pf, _ = _points(lm, k, np.full(lm.nlig, limb.lig_femur_body), limb.lig_femur_local)
        pt, _ = _points(lm, k, np.full(lm.nlig, limb.lig_tibia_body), limb.lig_tibia_local)
        l_init_all.append(F.safe_norm(pt - pf))
    strain_all = jnp.stack(l_init_all) / jnp.asarray(lm.ligaments.rest_length, dtype) - 1.0
    l_init, strain0 = l_init_all[0], strain_all[0]
    frac = None if sc.fracture == "none" else fracture_lib.initial_state((len(lm.limbs), len(SECTIONS)), dtype)
    fs = ForceState(jnp.asarray(veh_x0, dtype), veh_v, jnp.zeros((3, len(lm.contact_body)), dtype), strain_all, frac)
    z = functools.partial(jnp.zeros, dtype=dtype)
    peaks = dict(part_force=z(3), section_moment=z(7), lig_elongation=z(lm.nlig), lig_strain=strain0,
                 condyle_force=z(2), tibia_accel=z(()), knee_shear=z(()), knee_bending=z(()),
                 max_speed=z(()), condyle_pen=z(()), fe_pen=z(()))
    ninf = -jnp.inf
    soft = dict(section_moment=jnp.full(7, ninf, dtype), lig_elongation=jnp.full(lm.nlig, ninf, dtype),
                part_force=jnp.full(3, ninf, dtype), rupture_time=jnp.zeros(lm.nlig, dtype))
    marker0 = jnp.zeros((3, 3), dtype)
    if lm.body == "kajzer":
        marker0, _ = _points(lm, k, lm.marker_body, lm.marker_local)
        peaks.update(rig_shear=jnp.full((), -jnp.inf, dtype), rig_bending=jnp.full((), -jnp.inf, dtype),
                     rig_bending_min=jnp.full((), jnp.inf, dtype), support_force=jnp.full(2, -jnp.inf, dtype))
        soft["support_force"] = jnp.full((), ninf, dtype)
    body, local = _impact_point(lm, p)
    _, v0 = _points(lm, k, body, local)
    return Carry(d, fs, peaks, soft, v0, jnp.full(lm.nlig, jnp.inf, dtype), l_init, jnp.zeros((), jnp.int32),
                 jnp.zeros(sc.nstep, dtype), marker0)


def next_force_state(sc: Scenario, p: Params, fs: ForceState, aux: dict, t0) -> ForceState:
    """The carried state after a step that started at ``t0`` with the forces ``aux`` (``custom_forces``):
    the vehicle (explicit in its velocity), the front-end and ligament peaks, and the fracture state
    (the loads of this step advance the damage used from the next step on).  Shared by the MJX
    rollout and the MuJoCo C reference (``mjxleg.reference``)."""
    inv_mass = 0.0 if sc.setup == "isolated" else 1.0 / p.vehicle_mass
    veh_v = fs.veh_v + aux["veh_force_x"] * inv_mass * sc.timestep
    veh_x = fs.veh_x + veh_v * sc.timestep
    frac = fs.fracture
    if frac is not None:
        frac = fracture_lib.step(frac, aux["hinge_force_all"], aux["section_moment_all"], p, t0, sc.timestep,
                                 sc.fracture)
    return ForceState(veh_x, veh_v, aux["fe_pen_max"], aux["lig_peak_strain"], frac)


def kinematics(lm: LegModel, tree: dynamics.Tree, m: mjx.Model, d: dynamics.State):
    """``Kin`` at the state ``d`` with the fast engine, and its stage-1 quantities for the step."""
    out, s1 = dynamics.forward(tree, d.q, d.v, m.body_mass, m.body_inertia)
    return Kin(out["qpos"], s1.qvel, out["xpos"], out["xmat"], out["xipos"], out["cvel"], out["subtree_com"]), s1


def physics_step(lm: LegModel, sc: Scenario, m: mjx.Model, p: Params, d, fs: ForceState):
    """Advance ``d`` by one step with the custom forces; returns (d_new, fs_new, aux, kin_at_t).

    ``d`` is a ``dynamics.State`` (engine ``"tree"``) or an ``mjx.Data`` (engine ``"mjx"``).
    """
    t0 = d.time
    if sc.engine == "tree":
        tree = dynamics.tree_of(lm.mj)
        k, s1 = kinematics(lm, tree, m, d)
        qfrc, xfrc, aux = custom_forces(lm, sc, p, k, fs)
        d = dynamics.step(tree, d, s1, qfrc, xfrc)
        return d, next_force_state(sc, p, fs, aux, t0), aux, k
    d = mjx.fwd_position(m, d)
    d = mjx.fwd_velocity(m, d)
    k = kin_from_mjx(d)
    qfrc, xfrc, aux = custom_forces(lm, sc, p, k, fs)
    d = d.replace(qfrc_applied=qfrc, xfrc_applied=xfrc)
    d = mjx.fwd_actuation(m, d)
    d = mjx.fwd_acceleration(m, d)
    d = d.replace(qacc=d.qacc_smooth)
    d = mjx.euler(m, d)
    return d, next_force_state(sc, p, fs, aux, t0), aux, k


def make_step(lm: LegModel, sc: Scenario, m: mjx.Model, p: Params):
    """One integration step ``carry -> (carry, channels)``; channels are those at time t."""
    dt = sc.timestep
    body_imp, local_imp = _impact_point(lm, p)
    T = SOFT_PEAK_TEMPERATURE

    def step(c: Carry, _):
        t = c.d.time
        d, fs, aux, k = physics_step(lm, sc, m, p, c.d, c.fs)
        _, v_imp = _points(lm, k, body_imp, local_imp)
        acc_x = M.acceleration(v_imp[0], c.prev_v[0], dt)
        elong = aux["lig_length"] - c.lig_l_init
        damage_prev = F.rupture_damage(c.fs.lig_peak_strain[0], p.lig_rupture_strain, p.damage_width)
        pk = c.peaks
        peaks = dict(
            part_force=M.update_peak(pk["part_force"], aux["part_force"]),
            section_moment=M.update_peak(pk["section_moment"], aux["section_moment"]),
            # gated by the damage *before* this step, so the step at which rupture happens counts
            lig_elongation=M.update_peak_until_rupture(pk["lig_elongation"], elong, damage_prev),
            lig_strain=aux["struck_lig_peak_strain"],
            condyle_force=M.update_peak(pk["condyle_force"], aux["condyle_force"]),
            tibia_accel=M.update_peak(pk["tibia_accel"], acc_x),
            knee_shear=M.update_peak(pk["knee_shear"], aux["knee_shear"]),
            knee_bending=M.update_peak(pk["knee_bending"], aux["knee_bending"]),
            max_speed=M.update_peak(pk["max_speed"], jnp.max(jnp.abs(d.qvel))),
            condyle_pen=jnp.maximum(pk["condyle_pen"], aux["condyle_pen"]),
            fe_pen=jnp.maximum(pk["fe_pen"], jnp.max(aux["fe_pen"])),
        )
        soft = dict(
            section_moment=M.update_soft_peak(c.soft["section_moment"], jnp.abs(aux["section_moment"]), T["moment"]),
            lig_elongation=M.update_soft_peak(c.soft["lig_elongation"], peaks["lig_elongation"], T["elongation"]),
            part_force=M.update_soft_peak(c.soft["part_force"], aux["part_force"], T["force"]),
            rupture_time=M.update_soft_rupture_time(c.soft["rupture_time"], aux["lig_damage"], dt),
        )
        rig_ch = {}
        if lm.body == "kajzer":
            shear, bend = M.kajzer_shear_and_bending(aux["marker_pos"], c.marker0, float(C.KAJZER_MARKER_G))
            peaks.update(rig_shear=jnp.maximum(pk["rig_shear"], shear),
                         rig_bending=jnp.maximum(pk["rig_bending"], bend),
                         rig_bending_min=jnp.minimum(pk["rig_bending_min"], bend),
                         support_force=jnp.maximum(pk["support_force"], aux["support_force"]))
            soft["support_force"] = M.update_soft_peak(c.soft["support_force"], aux["support_force"][0], T["force"])
            rig_ch = dict(rig_shear=shear, rig_bending=bend, support_force=aux["support_force"],
                          plate_x=aux["plate_x"], impactor_force=aux["part_force"][0])
        t_rup = M.update_rupture_time(c.t_rupture, aux["struck_lig_peak_strain"], p.lig_rupture_strain, t)
        ch = dict(**rig_ch, part_force=aux["part_force"], section_moment=aux["section_moment"],
                  lig_strain=aux["lig_strain"], lig_elongation=elong, lig_force=aux["lig_force"],
                  lig_damage=aux["lig_damage"], condyle_force=aux["condyle_force"],
                  knee_shear=aux["knee_shear"], knee_bending=aux["knee_bending"], tibia_accel=acc_x,
                  vehicle_x=c.fs.veh_x, qpos=k.qpos, xpos=k.xpos, hinge_force=aux["hinge_force_all"][0],
                  bone_alpha=(jnp.ones(len(SECTIONS), k.qpos.dtype) if c.fs.fracture is None
                              else fracture_lib.alpha(c.fs.fracture)[0]))
        rec = {name: ch[name] for name in sc.record}
        rec["time"] = t
        hist = jax.lax.dynamic_update_index_in_dim(c.accel_hist, acc_x, c.step_i, 0)
        return Carry(d, fs, peaks, soft, v_imp, t_rup, c.lig_l_init, c.step_i + 1, hist, c.marker0), rec

    return step


def finalize(lm: LegModel, c: Carry, dt: float) -> dict:
    """Scalar metrics (SI) of one variant from the final carry."""
    T = SOFT_PEAK_TEMPERATURE
    pk = c.peaks
    out = {}
    for i, part in enumerate(("bumper", "ble", "lbs")):
        out[f"{part}_force"] = pk["part_force"][i]
        out[f"soft_{part}_force"] = T["force"] * c.soft["part_force"][i]
    for i, s in enumerate(SECTIONS):
        out[f"{s}_moment"] = pk["section_moment"][i]
        out[f"soft_{s}_moment"] = T["moment"] * c.soft["section_moment"][i]
    # strain reported as seed 004 reads elongation: at rupture, or the maximum if intact
    strain_rep = M.strain_at_rupture_or_max(c.lig_l_init, pk["lig_elongation"], jnp.asarray(lm.ligaments.rest_length))
    for i, n in enumerate(lm.ligaments.names):
        key = n.lower()
        out[f"{key}_elongation"] = pk["lig_elongation"][i]
        out[f"soft_{key}_elongation"] = T["elongation"] * c.soft["lig_elongation"][i]
        out[f"{key}_strain"] = strain_rep[i]
        out[f"{key}_peak_strain"] = pk["lig_strain"][i]
        out[f"{key}_rupture_time"] = c.t_rupture[i]
        out[f"soft_{key}_rupture_time"] = c.soft["rupture_time"][i]
    out["condyle_medial_force"] = pk["condyle_force"][0]
    out["condyle_lateral_force"] = pk["condyle_force"][1]
    out["tibia_accel"] = pk["tibia_accel"]
    out["tibia_accel_cfc180"] = jnp.max(jnp.abs(M.cfc_filter(c.accel_hist, C.ACCEL_CFC, dt)))
    out["knee_shear"] = pk["knee_shear"]
    out["knee_bending"] = pk["knee_bending"]
    out["max_speed"] = pk["max_speed"]
    out["max_condyle_penetration"] = pk["condyle_pen"]
    out["max_frontend_penetration"] = pk["fe_pen"]
    if c.fs.fracture is not None:  # seed 000 fracturable joints of the struck leg
        out.update(fracture_lib.summary(c.fs.fracture, 0))
    if "rig_shear" in pk:  # the Kajzer rig (seed 002 Eqs. 1-2)
        out["rig_peak_shear"] = pk["rig_shear"]
        out["rig_peak_bending"] = pk["rig_bending"]
        out["rig_min_bending"] = pk["rig_bending_min"]
        out["support_force"] = pk["support_force"][0]
        out["soft_support_force"] = T["force"] * c.soft["support_force"]
        out["support_force_2"] = pk["support_force"][1]
    return out


def run_one(lm: LegModel, sc: Scenario, m0: mjx.Model, p: Params, checkpoint: bool = False):
    """Full rollout of one variant: (metrics dict, records dict).

    ``checkpoint=True`` rematerialises each step under reverse-mode differentiation, which
    cuts the memory of ``jax.grad`` through the scan (design.md); forward runs and ``jacfwd``
    do not need it.
    """
    m = variant_model(lm, m0, p)
    c0 = initial_carry(lm, sc, m, p)
    step = make_step(lm, sc, m, p)
    if checkpoint:
        step = jax.checkpoint(step)

    def chunk(c, _):
        c, recs = jax.lax.scan(step, c, None, length=sc.record_every)
        return c, jax.tree_util.tree_map(lambda x: x[0], recs)

    cN, recs = jax.lax.scan(chunk, c0, None, length=sc.nrec)
    return finalize(lm, cN, sc.timestep), recs


def run_batch(lm: LegModel, sc: Scenario, m0: mjx.Model, pb: Params, checkpoint: bool = False):
    """Rollout of a batch (leading axis of every ``pb`` leaf): ``scan`` over time of the ``vmap``-ed step.

    Equivalent to ``vmap(run_one)``; putting the ``vmap`` inside the ``scan`` keeps XLA's CPU
    loop well-behaved when channels are recorded.

    Returns:
      (metrics dict of (nbatch,) arrays, records dict of (nbatch, nrec, ...) arrays).
    """
    def init(pp):
        return initial_carry(lm, sc, variant_model(lm, m0, pp), pp)

    def one(c, pp):
        return make_step(lm, sc, variant_model(lm, m0, pp), pp)(c, None)

    # The carry holds the batch on its last axis (``in_axes=-1``).  Measured: no faster than the
    # leading axis (XLA:CPU picks its own layouts); kept as it is what the tests ran (follow-up:
    # drop it).
    last = functools.partial(jax.tree_util.tree_map, lambda x: jnp.moveaxis(x, 0, -1))
    first = functools.partial(jax.tree_util.tree_map, lambda x: jnp.moveaxis(x, -1, 0))
    pb_last = last(pb)
    vstep = jax.vmap(one, in_axes=-1, out_axes=-1)
    if checkpoint:
        vstep = jax.checkpoint(vstep)

    def inner(c, i):
        with dynamics.fence(i >= 0):
            return vstep(c, pb_last)

    def chunk(c, _):
        c, recs = jax.lax.scan(inner, c, jnp.arange(sc.record_every))
        return c, jax.tree_util.tree_map(lambda x: x[0], recs)

    c0 = last(jax.vmap(init)(pb))
    cN, recs = jax.lax.scan(chunk, c0, None, length=sc.nrec)
    metrics = jax.vmap(lambda c: finalize(lm, c, sc.timestep))(first(cN))
    return metrics, jax.tree_util.tree_map(lambda x: jnp.moveaxis(x, -1, 0), recs)


@functools.lru_cache(maxsize=32)
def compiled_rollout(sc: Scenario):
    """``jit`` of the batched rollout for a scenario; cached, so chunks of one scenario never recompile.

    The result is a :class:`mjxleg.tracecache.CachedJit`: called, or ``.lower(p).compile()``-d, as
    a ``jax.jit``; a second process loads the traced program instead of tracing it again."""
    lm = sc.model()
    m0 = mjx.put_model(lm.mj, impl="jax")

    def batched(p: Params):
        TRACE_COUNT["rollout"] += 1
        if jnp.shape(p.butt_mass)[0] == 1:
            # A batch of one runs unbatched: XLA:CPU (jaxlib 0.10.2) stalls on this scan
            # when every batched dimension has size 1.
            one = jax.tree_util.tree_map(lambda x: x[0], p)
            return jax.tree_util.tree_map(lambda x: x[None], run_one(lm, sc, m0, one))
        return run_batch(lm, sc, m0, p)

    # the traced program persists across processes (warm start without tracing: mjxleg.tracecache)
    return tracecache.CachedJit(batched, key=f"{sc!r}\n{lm.xml}", name="rollout")
