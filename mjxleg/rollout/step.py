"""The human limb's rollout: its carry, one physics step, the metrics at the end, as a ``loop.Rig``.

The time loop, the batching and the compile are ``mjxleg.rollout.loop``'s (shared with the other rigs).
Each step (default ``engine="tree"``: steps 1 and 3 by ``mjxleg.physics.dynamics``, unrolled):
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
from typing import TYPE_CHECKING, Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.injury import metrics as M
from mjxleg.model.build import SECTIONS, LegModel, buttock_inertia
from mjxleg.model.params import Params
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Engine, Fracture, Setup
from mjxleg.physics import dynamics
from mjxleg.physics import forces as F
from mjxleg.physics import fracture as fracture_lib
from mjxleg.physics.knee import qpos_addresses, settle_knee
from mjxleg.physics.loads import ForceState, Kin, attached_points, custom_forces, frontend_penetration, kin_from_mjx
from mjxleg.rollout import loop
from mjxleg.rollout.engine import import_mjx

if TYPE_CHECKING:
    from mujoco import mjx

SOFT_PEAK_TEMPERATURE = {k: float(v) for k, v in C.SOFT_PEAK_TEMPERATURE.items()}



# ----------------------------------------------------------------------------------------------
# Model per variant, initial state
# ----------------------------------------------------------------------------------------------
def base_model(lm: LegModel, sc: Scenario):
    """The model arrays the steps of ``sc.engine`` read: ``dynamics.ModelArrays`` of ``lm.mj`` for the default
    ``"tree"`` (no ``mujoco.mjx`` import), ``mjx.put_model(lm.mj)`` for ``"mjx"``."""
    if sc.engine == Engine.TREE:
        return dynamics.ModelArrays.of(lm.mj)
    return import_mjx().put_model(lm.mj, impl="jax")


def variant_model(lm: LegModel, m, p: Params):
    """The model arrays ``m`` (:func:`base_model`) with the buttock mass of ``p`` (0 kg is fine at run time)."""
    b = lm.buttock_body
    if b < 0:  # the full body has no buttock mass
        return m
    mass = m.body_mass.at[b].set(p.butt_mass)
    ib = buttock_inertia(p.butt_mass)
    inertia = m.body_inertia.at[b].set(jnp.stack([ib, ib, ib]))
    return m.replace(body_mass=mass, body_inertia=inertia)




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


def initial_carry(lm: LegModel, sc: Scenario, m, p: Params) -> Carry:
    """State at t = 0: knee settled, leg (isolated) or vehicle (standing) at ``p.speed``."""
    tree = dynamics.tree_of(lm.mj) if sc.engine == Engine.TREE else None
    mjx = None if tree is not None else import_mjx()
    d = dynamics.initial_state(tree, m.body_mass.dtype) if tree is not None else mjx.make_data(m)
    q_knee = settle_knee(lm, p).astype(d.qpos.dtype)
    # every leg has the same knee equilibrium (the right leg's joint axes are mirrored, model._limb_xml)
    for limb in lm.limbs:
        d = d.replace(qpos=d.qpos.at[qpos_addresses(lm, limb.knee_dof)].set(q_knee))
    dtype = d.qpos.dtype
    if sc.setup == Setup.ISOLATED:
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
        pf, _ = attached_points(lm, k, np.full(lm.nlig, limb.lig_femur_body), limb.lig_femur_local)
        pt, _ = attached_points(lm, k, np.full(lm.nlig, limb.lig_tibia_body), limb.lig_tibia_local)
        l_init_all.append(F.safe_norm(pt - pf))
    strain_all = jnp.stack(l_init_all) / jnp.asarray(lm.ligaments.rest_length, dtype) - 1.0
    l_init, strain0 = l_init_all[0], strain_all[0]
    frac = None if sc.fracture == Fracture.NONE else fracture_lib.initial_state((len(lm.limbs), len(SECTIONS)), dtype)
    fs = ForceState(jnp.asarray(veh_x0, dtype), veh_v, jnp.zeros((3, len(lm.contact_body)), dtype), strain_all, frac)
    z = functools.partial(jnp.zeros, dtype=dtype)
    peaks = dict(part_force=z(3), section_moment=z(7), lig_elongation=z(lm.nlig), lig_elongation_max=z(lm.nlig),
                 lig_strain=strain0,
                 condyle_force=z(2), tibia_accel=z(()), knee_shear=z(()), knee_bending=z(()),
                 max_speed=z(()), condyle_pen=z(()), fe_pen=z(()))
    ninf = -jnp.inf
    soft = dict(section_moment=jnp.full(7, ninf, dtype), lig_elongation=jnp.full(lm.nlig, ninf, dtype),
                part_force=jnp.full(3, ninf, dtype), rupture_time=jnp.zeros(lm.nlig, dtype))
    marker0 = jnp.zeros((3, 3), dtype)
    if lm.setup == Setup.KAJZER:
        marker0, _ = attached_points(lm, k, lm.marker_body, lm.marker_local)
        peaks.update(rig_shear=jnp.full((), -jnp.inf, dtype), rig_bending=jnp.full((), -jnp.inf, dtype),
                     rig_bending_min=jnp.full((), jnp.inf, dtype), support_force=jnp.full(2, -jnp.inf, dtype))
        soft["support_force"] = jnp.full((), ninf, dtype)
    body, local = _impact_point(lm, p)
    _, v0 = attached_points(lm, k, body, local)
    return Carry(d, fs, peaks, soft, v0, jnp.full(lm.nlig, jnp.inf, dtype), l_init, jnp.zeros((), jnp.int32),
                 jnp.zeros(sc.nstep, dtype), marker0)


def next_force_state(sc: Scenario, p: Params, fs: ForceState, aux: dict, t0) -> ForceState:
    """The carried state after a step that started at ``t0`` with the forces ``aux`` (``custom_forces``):
    the vehicle (explicit in its velocity), the front-end and ligament peaks, and the fracture state
    (the loads of this step advance the damage used from the next step on).  Shared by the MJX
    rollout and the MuJoCo C reference (``mjxleg.rollout.reference``)."""
    inv_mass = 0.0 if sc.setup == Setup.ISOLATED else 1.0 / p.vehicle_mass
    veh_v = fs.veh_v + aux["veh_force_x"] * inv_mass * sc.timestep
    veh_x = fs.veh_x + veh_v * sc.timestep
    frac = fs.fracture
    if frac is not None:
        frac = fracture_lib.step(frac, aux["hinge_force_all"], aux["section_moment_all"], p, t0, sc.timestep,
                                 sc.fracture)
    return ForceState(veh_x, veh_v, aux["fe_pen_max"], aux["lig_peak_strain"], frac)


def kinematics(lm: LegModel, tree: dynamics.Tree, m: dynamics.ModelArrays, d: dynamics.State):
    """``Kin`` at the state ``d`` with the fast engine, and its stage-1 quantities for the step."""
    out, s1 = dynamics.forward(tree, d.q, d.v, m.body_mass, m.body_inertia)
    return Kin(out["qpos"], s1.qvel, out["xpos"], out["xmat"], out["xipos"], out["cvel"], out["subtree_com"]), s1


def mjx_step(m: mjx.Model, d: mjx.Data, forces):
    """One MJX step with custom forces, in the order of MuJoCo C's ``mj_step1`` / ``mj_step2``.

    ``fwd_position`` + ``fwd_velocity`` at ``d``, then ``forces(kin) -> (qfrc_applied, xfrc_applied, aux)``
    (the rig's force laws, in JAX), then ``fwd_actuation`` + ``fwd_acceleration`` and a semi-implicit Euler
    step (no constraints, so no solver).  Shared by every rig on the MJX engine.

    Returns:
      (d at t + dt, aux, ``Kin`` at t).
    """
    mjx = import_mjx()
    d = mjx.fwd_position(m, d)
    d = mjx.fwd_velocity(m, d)
    k = kin_from_mjx(d)
    qfrc, xfrc, aux = forces(k)
    d = d.replace(qfrc_applied=qfrc, xfrc_applied=xfrc)
    d = mjx.fwd_actuation(m, d)
    d = mjx.fwd_acceleration(m, d)
    d = d.replace(qacc=d.qacc_smooth)
    return mjx.euler(m, d), aux, k


def physics_step(lm: LegModel, sc: Scenario, m, p: Params, d, fs: ForceState):
    """Advance ``d`` by one step with the custom forces; returns (d_new, fs_new, aux, kin_at_t).

    ``d`` is a ``dynamics.State`` (engine ``"tree"``) or an ``mjx.Data`` (engine ``"mjx"``).
    """
    t0 = d.time
    if sc.engine == Engine.TREE:
        tree = dynamics.tree_of(lm.mj)
        k, s1 = kinematics(lm, tree, m, d)
        qfrc, xfrc, aux = custom_forces(lm, sc, p, k, fs)
        d = dynamics.step(tree, d, s1, qfrc, xfrc)
        return d, next_force_state(sc, p, fs, aux, t0), aux, k
    d, aux, k = mjx_step(m, d, lambda k_: custom_forces(lm, sc, p, k_, fs))
    return d, next_force_state(sc, p, fs, aux, t0), aux, k


def make_step(lm: LegModel, sc: Scenario, m, p: Params):
    """One integration step ``carry -> (carry, channels)``; channels are those at time t."""
    dt = sc.timestep
    body_imp, local_imp = _impact_point(lm, p)
    T = SOFT_PEAK_TEMPERATURE

    def step(c: Carry, _):
        t = c.d.time
        d, fs, aux, k = physics_step(lm, sc, m, p, c.d, c.fs)
        _, v_imp = attached_points(lm, k, body_imp, local_imp)
        acc_x = M.acceleration(v_imp[0], c.prev_v[0], dt)
        elong = aux["lig_length"] - c.lig_l_init
        damage_prev = F.rupture_damage(c.fs.lig_peak_strain[0], p.lig_rupture_strain, p.damage_width)
        pk = c.peaks
        # the rise of the running maximum, gated by the mean damage before and after this step
        lig_el, lig_el_max = M.update_peak_until_rupture(pk["lig_elongation"], pk["lig_elongation_max"], elong,
                                                         damage_prev, aux["lig_damage"])
        peaks = dict(
            part_force=M.update_peak(pk["part_force"], aux["part_force"]),
            section_moment=M.update_peak(pk["section_moment"], aux["section_moment"]),
            lig_elongation=lig_el, lig_elongation_max=lig_el_max,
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
            section_moment=M.update_soft_peak(c.soft["section_moment"], jnp.abs(aux["section_moment"]),
                                              T["section_moment"]),
            lig_elongation=M.update_soft_peak(c.soft["lig_elongation"], peaks["lig_elongation"], T["lig_elongation"]),
            part_force=M.update_soft_peak(c.soft["part_force"], aux["part_force"], T["force"]),
            rupture_time=M.update_soft_rupture_time(c.soft["rupture_time"], aux["lig_damage"], dt),
        )
        rig_ch = {}
        if lm.setup == Setup.KAJZER:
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
        out[f"soft_{s}_moment"] = T["section_moment"] * c.soft["section_moment"][i]
    # strain reported as seed 004 reads elongation: at rupture, or the maximum if intact
    strain_rep = M.strain_at_rupture_or_max(c.lig_l_init, pk["lig_elongation"], jnp.asarray(lm.ligaments.rest_length))
    for i, n in enumerate(lm.ligaments.names):
        key = n.lower()
        out[f"{key}_elongation"] = pk["lig_elongation"][i]
        out[f"soft_{key}_elongation"] = T["lig_elongation"] * c.soft["lig_elongation"][i]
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


def rig(lm: LegModel, sc: Scenario, m0=None) -> loop.Rig:
    """The human limb's rollout as a ``loop.Rig`` of its ``Params`` (one variant: ``variant_model``,
    ``initial_carry``, ``make_step``, ``finalize``), named ``"rollout"``; ``m0`` the model arrays, by default
    :func:`base_model`."""
    m0 = base_model(lm, sc) if m0 is None else m0
    return loop.Rig(name="rollout",
                    prepare=lambda p: (variant_model(lm, m0, p), p),
                    init=lambda ctx: initial_carry(lm, sc, *ctx),
                    make_step=lambda ctx: make_step(lm, sc, *ctx),
                    finalize=lambda c: finalize(lm, c, sc.timestep),
                    nrec=sc.nrec, record_every=sc.record_interval, tail=sc.tail_steps, key=f"{sc!r}\n{lm.xml}")


def run_one(lm: LegModel, sc: Scenario, m0, p: Params, checkpoint: bool = False):
    """Full rollout of one variant: (metrics dict, records dict) (``loop.run_one`` of ``rig``).

    ``checkpoint=True`` rematerialises each step under reverse-mode differentiation, which
    cuts the memory of ``jax.grad`` through the scan; forward runs and ``jacfwd``
    do not need it.
    """
    return loop.run_one(rig(lm, sc, m0), p, checkpoint)
