"""The custom force laws of the limb, in JAX: ligaments, condyle contact, bone bending hinges,
front-end characteristics, foot-ground and bonnet contact, written to ``qfrc_applied``/``xfrc_applied``.

The same ``custom_forces`` runs inside the JAX rollout and beside MuJoCo C in the reference
(``mjxleg.rollout.reference``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjxleg import constants as C
from mjxleg.injury import metrics as M
from mjxleg.model.build import LegModel
from mjxleg.model.params import Params
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup
from mjxleg.physics import forces as F
from mjxleg.physics import fracture as fracture_lib
from mjxleg.physics.knee import condyle_pairs, knee_soft_tissue, qpos_addresses

if TYPE_CHECKING:
    from mujoco import mjx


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


def attached_points(lm: LegModel, k: Kin, body, local):
    """World position and velocity of points rigidly attached to ``body`` (static or traced ids)."""
    body = jnp.asarray(body)
    R = k.xmat[body]
    local = jnp.asarray(local)
    p = k.xpos[body] + sum(R[..., :, j] * local[..., None, j] for j in range(3))  # R @ local, written out
    root = jnp.asarray(lm.mj.body_rootid)[body]
    cv = k.cvel[body]
    v = cv[..., 3:] + jnp.cross(cv[..., :3], p - k.subtree_com[root])
    return p, v


def accumulate_wrenches(nbody, k: Kin, bodies, points, forces):
    """``xfrc_applied`` (nbody, 6): the forces at ``points`` on ``bodies`` (static ids) as wrenches at
    each body's ``xipos``.  The sum per body is written out over the static rows (a scatter-add is
    a separate, slow loop on XLA:CPU)."""
    bodies = np.asarray(bodies)
    torque = jnp.cross(points - k.xipos[bodies], forces)
    w = jnp.concatenate([forces, torque], axis=-1)
    zero = jnp.zeros(6, w.dtype)
    rows = [[int(r) for r in np.flatnonzero(bodies == b)] for b in range(nbody)]
    return jnp.stack([sum((w[r] for r in rr[1:]), w[rr[0]]) if rr else zero for rr in rows])


def frontend_geometry(lm: LegModel, p: Params, veh_x):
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
    a, va = attached_points(lm, k, lm.contact_body, lm.contact_a)
    b, _ = attached_points(lm, k, lm.contact_body, lm.contact_b)
    centre, fe_r, curves, scale = frontend_geometry(lm, p, veh_x)
    t, q, sep = jax.vmap(lambda c: jax.vmap(F.closest_point_xz, in_axes=(0, 0, None))(a, b, c))(centre)
    pen, n2 = F.part_penetration(sep, jnp.asarray(lm.contact_radius)[None, :] + fe_r[:, None])
    return pen, q, n2, curves, scale


def _ground_contact(lm: LegModel, k: Kin, p: Params, body, local, radius, surface_vx=0.0):
    """Penalty contact and regularised friction of spheres on the ground z = 0, or on a plate at
    z = 0 moving in x at ``surface_vx``: (points, forces on the spheres)."""
    fp, fv = attached_points(lm, k, body, local)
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
    pf, vf = attached_points(lm, k, np.full(nlig, limb.lig_femur_body), limb.lig_femur_local)
    pt, vt = attached_points(lm, k, np.full(nlig, limb.lig_tibia_body), limb.lig_tibia_local)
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
    cf, _ = attached_points(lm, k, np.full(2, limb.lig_femur_body), limb.condyle_local)
    Rt = k.xmat[limb.lig_tibia_body]
    plane_local, normal_local, which = condyle_pairs(limb)
    ppt = k.xpos[limb.lig_tibia_body] + plane_local @ Rt.T
    nrm = normal_local @ Rt.T
    centre = cf[which]
    pen = limb.condyle_radius - F.dot_last(centre - ppt, nrm)
    cpt = centre - limb.condyle_radius * nrm
    _, vc_f = attached_points(lm, k, np.full(4, limb.lig_femur_body), _to_local(k, limb.lig_femur_body, cpt))
    _, vc_t = attached_points(lm, k, np.full(4, limb.lig_tibia_body), _to_local(k, limb.lig_tibia_body, cpt))
    pen_rate = -F.dot_last(vc_f - vc_t, nrm)
    fn = F.penalty_contact(pen, pen_rate, p.condyle_stiffness, p.condyle_damping)
    bodies += [np.full(4, limb.lig_femur_body), np.full(4, limb.lig_tibia_body)]
    pts += [cpt, cpt]
    frc += [fn[:, None] * nrm, -fn[:, None] * nrm]

    # --- bone bending hinges: seed 000's fracturable joints (alpha = 1 while intact)
    dofs, gen = [], []
    ang, rate = k.qpos[qpos_addresses(lm, limb.bend_dof)], k.qvel[limb.bend_dof]
    moment = F.bending_moment(ang, rate, jnp.asarray(limb.bend_stiffness) * p.bone_stiffness_scale,
                              jnp.asarray(limb.bend_damping) * jnp.sqrt(p.bone_stiffness_scale), alpha)
    dofs.append(limb.bend_dof)
    gen.append(-moment)
    # --- passive knee and ankle
    kq = qpos_addresses(lm, limb.knee_dof)
    dofs.append(limb.knee_dof)
    gen.append(knee_soft_tissue(k.qpos[kq], k.qvel[limb.knee_dof], p.knee_muscle_tone))
    if len(limb.ankle_dof):
        aq = qpos_addresses(lm, limb.ankle_dof)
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
    _, vq = attached_points(lm, k, seg_body, _to_local(k, seg_body, q))
    n3 = jnp.stack([n2[..., 0], jnp.zeros_like(n2[..., 0]), n2[..., 1]], -1)
    vrel = vq - jnp.stack([fs.veh_v, 0.0 * fs.veh_v, 0.0 * fs.veh_v])
    pen_rate_fe = -F.dot_last(vrel, n3)
    pen_max = jnp.maximum(fs.fe_pen_max, pen_fe)
    f_el = jax.vmap(lambda pe, pm, cv, s: F.hysteresis_force(pe, pm, cv[0], cv[1] * s, p.frontend_elastic_fraction))(
        pen_fe, pen_max, curves, scale)
    fn_fe = F.frontend_normal_force(f_el, pen_fe, pen_rate_fe, p.frontend_damping, float(C.FRONTEND_DAMPING_RAMP))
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
    if sc.setup in (Setup.STANDING, Setup.FULL_BODY):
        for limb in lm.limbs:
            gp, gf = _ground_contact(lm, k, p, np.full(4, limb.foot_body), limb.foot_points, limb.foot_point_radius)
            bodies.append(np.full(4, limb.foot_body))
            pts.append(gp)
            frc.append(gf)

    # --- the Kajzer rig: foot on the plate (fixed, or free in x), femur support screws, markers
    rig = {}
    if lm.setup == Setup.KAJZER:
        vx_plate = k.qvel[lm.plate_dof]
        gp, gf = _ground_contact(lm, k, p, np.full(4, lm.foot_body), lm.foot_points, lm.foot_point_radius, vx_plate)
        # the plate takes the reaction only when it is free (plate_free = 1); fixed, it stays at rest
        bodies += [np.full(4, lm.foot_body), np.full(4, lm.plate_body)]
        pts += [gp, gp]
        frc += [gf, -p.plate_free * gf]
        sp, _ = attached_points(lm, k, lm.support_body, lm.support_local)
        comp = p.support_stiffness * (sp[:, 0] - jnp.asarray(lm.support_x0, dtype))  # compressive force, N
        bodies.append(lm.support_body)
        pts.append(sp)
        frc.append(jnp.stack([-comp, 0.0 * comp, 0.0 * comp], -1))
        mp, _ = attached_points(lm, k, lm.marker_body, lm.marker_local)
        rig = dict(support_force=comp, marker_pos=mp, plate_x=k.qpos[qpos_addresses(lm, [lm.plate_dof])[0]])

    # --- full body: passive hips, lumbar spine and neck; pelvis, torso and head on the bonnet top
    if len(lm.passive_dof):
        pq = qpos_addresses(lm, lm.passive_dof)
        qfrc = qfrc.at[lm.passive_dof].add(-jnp.asarray(lm.passive_stiffness) * k.qpos[pq]
                                           - jnp.asarray(lm.passive_damping) * k.qvel[lm.passive_dof])
    if len(lm.bonnet_body):
        bp, bf = bonnet_contact(lm, k, p, fs)
        bodies.append(lm.bonnet_body)
        pts.append(bp)
        frc.append(bf)
        veh_force_x = veh_force_x - jnp.sum(bf[:, 0])

    xfrc = accumulate_wrenches(nbody, k, np.concatenate(bodies), jnp.concatenate(pts), jnp.concatenate(frc))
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
    bp, bv = attached_points(lm, k, lm.bonnet_body, lm.bonnet_local)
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
