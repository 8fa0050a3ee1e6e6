"""The native MuJoCo C baseline: the closest native model of the default impact, its timing and its accuracy.

The native side is timed at the largest timestep of ``NATIVE_TIMESTEPS`` that stays finite and keeps every
peak metric within ``ACCURACY_TOL`` of its own run at ``FINE_TIMESTEP`` (:func:`native_accuracy`), as ours
is.  Its peak metrics are the default study's ten, read from sensors: the seven bone moments as the
bending hinges' spring moments (stiffness x angle) and the MCL (our AMCL), ACL and PCL elongations as the
tendon lengths past their rest lengths.
"""

from __future__ import annotations

import copy

import numpy as np

from mjxleg.bench.common import (
    ACCURACY_TOL,
    FINE_TIMESTEP,
    MASSES,
    NATIVE_TIMESTEPS,
    REFERENCE_CHECK_TIMESTEP,
    cores,
    max_relerr,
    pick_timestep,
    reference_check,
    timed_calls,
)

# native contact stiffness: the secant stiffness of a characteristic at this penetration, divided by
# an effective mass (MuJoCo's soft contacts take stiffness as acceleration per metre): ASSUMPTION values
NATIVE_SECANT_PEN = 0.04     # m
NATIVE_EFFECTIVE_MASS = 5.0  # kg, of the struck limb segments
NATIVE_CONDYLE_EFFECTIVE_MASS = 3.0  # kg, tibia and foot below the knee
# the default study's ligament columns and the tendons they read (sweeps.results.LIGAMENT_COLUMNS: our MCL
# is the AMCL bundle)
NATIVE_LIGAMENTS = {"mcl_elongation_mm": "AMCL", "acl_elongation_mm": "ACL", "pcl_elongation_mm": "PCL"}
# below these a peak is too small for a relative error to mean anything (the relative error's floor):
# ASSUMPTION values, 1 % of the smallest peaks of the default study (~100 N m, ~10 mm)
NATIVE_FLOOR_MOMENT_NM = 1.0
NATIVE_FLOOR_ELONGATION_MM = 0.1


def native_models(sc, sensors: bool = False):
    """The closest native MuJoCo model of ``sc``, one per buttock mass, and its initial state.

    Same MJCF; contacts and constraints on; the 3 front-end parts against the 9 bone segments and
    the two condyles against a plateau box as explicit contact pairs; the ligaments' spatial
    tendons as springs with the dead band [0, rest length]; bending hinges (with the parameter set's
    ``bone_stiffness_scale``, its damping scaled by the square root, as ``physics.loads`` does), knee
    and ankle as joint springs and dampers.  ``sensors=True`` adds the sensors :func:`native_metrics`
    reads (the timed model has none).  Returns (list of MjModel, initial full-physics state)."""
    import jax
    import mujoco

    from mjxleg import constants as C
    from mjxleg import rollout
    from mjxleg.model import params as P
    from mjxleg.model.build import buttock_inertia
    from mjxleg.physics import forces as F
    from mjxleg.physics import knee

    lm = sc.model()
    base = P.default_params(sc.frontend, sc.param_set)
    spec = mujoco.MjSpec.from_string(lm.xml)
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    limb = lm.limbs[0]
    tib = spec.body("tibia_1")
    pz = float(limb.plateau_point[2])
    tib.add_geom(name="plateau_native", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, pz - 0.005],
                 size=[0.045, 0.035, 0.005], contype=0, conaffinity=0)
    seg_names = ["femur_1", "femur_2", "femur_3", "femur_4", "tibia_1", "tibia_2", "tibia_3", "tibia_4", "tibia_5"]
    curves = [(base.bumper_curve, base.bumper_stiffness_scale), (base.ble_curve, base.ble_stiffness_scale),
              (base.lbs_curve, base.lbs_stiffness_scale)]
    mu = float(base.car_friction)
    for part, (curve, scale) in zip(("bumper", "ble", "lbs"), curves):
        c = np.asarray(curve, float)
        f = float(F.piecewise_linear(np.float64(NATIVE_SECANT_PEN), c[0], c[1])) * float(scale)
        k = f / NATIVE_SECANT_PEN / NATIVE_EFFECTIVE_MASS
        for g in seg_names:
            spec.add_pair(geomname1=part, geomname2=g, condim=3, friction=[mu, mu, 0.005, 1e-4, 1e-4],
                          solref=[-k, -2.0 * np.sqrt(k) * 0.2])
    kc = float(base.condyle_stiffness) / NATIVE_CONDYLE_EFFECTIVE_MASS
    for g in ("condyle_medial", "condyle_lateral"):
        spec.add_pair(geomname1=g, geomname2="plateau_native", condim=1, solref=[-kc, -2.0 * np.sqrt(kc) * 0.2])
    bend_joints = [lm.mj.joint(int(lm.mj.dof_jntid[d])).name for d in limb.bend_dof]
    if sensors:
        for name in bend_joints:
            spec.add_sensor(name=f"q_{name}", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                            objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name)
        for tendon in NATIVE_LIGAMENTS.values():
            spec.add_sensor(name=f"len_{tendon}", type=mujoco.mjtSensor.mjSENS_TENDONPOS,
                            objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=tendon)
    m = spec.compile()
    rest = np.asarray(lm.ligaments.rest_length, float)
    m.tendon_stiffness[:] = np.asarray(lm.ligaments.stiffness, float) * float(base.lig_stiffness_scale) / rest
    m.tendon_lengthspring[:, 0] = 0.0
    m.tendon_lengthspring[:, 1] = rest
    m.tendon_damping[:] = float(base.lig_damping)
    bone = float(base.bone_stiffness_scale)
    for dof, k, b in zip(limb.bend_dof, limb.bend_stiffness, limb.bend_damping):
        m.jnt_stiffness[m.dof_jntid[dof]] = k * bone
        m.dof_damping[dof] = b * np.sqrt(bone)
    kd = [float(C.KNEE_TRANS_DAMPING)] * 3 + [float(C.KNEE_ROT_DAMPING)] * 3
    tone = float(base.knee_muscle_tone)
    for dof, k, b in zip(limb.knee_dof, knee.KNEE_SOFT_TISSUE_K, kd):
        m.jnt_stiffness[m.dof_jntid[dof]] = k * tone
        m.dof_damping[dof] = b
    for dof in limb.ankle_dof:
        m.jnt_stiffness[m.dof_jntid[dof]] = float(C.ANKLE_STIFFNESS)
        m.dof_damping[dof] = float(C.ANKLE_DAMPING)
    # the initial state of our rollout: settled knee, limb at the impact speed, front-end at the gap
    m0 = rollout.base_model(lm, sc)
    c0 = jax.jit(lambda p: rollout.initial_carry(lm, sc, rollout.variant_model(lm, m0, p), p))(base)
    m.body_pos[lm.mj.body("vehicle").id, 0] = float(c0.fs.veh_x)
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(c0.d.qpos)
    d.qvel[:] = np.asarray(c0.d.qvel)
    state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    models = []
    b = lm.buttock_body
    for mass in MASSES:
        mc = copy.copy(m)
        mc.body_mass[b] = mass
        mc.body_inertia[b] = buttock_inertia(mass)
        models.append(mc)
    return models, state


def _at_timestep(models, dt: float | None):
    if dt is None:
        return models
    out = []
    for m in models:
        mc = copy.copy(m)
        mc.opt.timestep = dt
        out.append(mc)
    return out


def native_run(sc, n: int, nthread: int | None = None, repeats: int = 1, built=None,
               timestep: float | None = None) -> dict:
    """``n`` variants with ``mujoco.rollout`` on ``nthread`` threads (default: all cores); ``sims_per_s``
    from the median of ``repeats`` runs, as for ours; ``built``: ``native_models(sc)``, made once;
    ``timestep``: s, default ``sc.timestep`` (``sc.duration`` simulated either way)."""
    import mujoco
    from mujoco import rollout as mjr

    models, state = built or native_models(sc)
    dt = float(timestep or sc.timestep)
    models = _at_timestep(models, dt)
    nstep = int(round(sc.duration / dt))
    nthread = nthread or cores()
    model_list = [models[i % len(models)] for i in range(n)]
    init = np.tile(state, (n, 1))
    datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
    with mjr.Rollout(nthread=nthread) as r:
        r.rollout(model_list[:min(n, 8)], datas, init[:min(n, 8)], nstep=10)  # warm the thread pool
        runs, (st, _) = timed_calls(lambda: r.rollout(model_list, datas, init, nstep=nstep), repeats)
    run_s = float(np.median(runs))
    # the impact happened: the limb's speed along x at the end, against -speed at the start
    nq = models[0].nq
    vx_end = st[:, -1, 1 + nq]
    return dict(n=n, nthread=nthread, run_s=run_s, runs_s=runs, sims_per_s=n / run_s, nstep=nstep, timestep_s=dt,
                root_vx_start=float(state[1 + nq]), root_vx_end_mean=float(np.mean(vx_end)),
                ncon_model_pairs=int(models[0].npair))


def native_metrics(sc, timestep: float, built=None) -> dict:
    """The default study's ten peak metrics of the native model (edge units, one value per buttock mass of
    ``MASSES``) over ``sc.duration`` at ``timestep``; ``built``: ``native_models(sc, sensors=True)``.
    A run that went non-finite gives NaN."""
    import mujoco
    from mujoco import rollout as mjr

    from mjxleg.model import params as P

    models, state = built or native_models(sc, sensors=True)
    models = _at_timestep(models, timestep)
    nstep = int(round(sc.duration / timestep))
    n = len(models)
    with mjr.Rollout(nthread=cores()) as r:
        st, sens = r.rollout(models, [mujoco.MjData(models[0]) for _ in range(cores())], np.tile(state, (n, 1)),
                             nstep=nstep)
    lm = sc.model()
    limb = lm.limbs[0]
    bone = float(P.default_params(sc.frontend, sc.param_set).bone_stiffness_scale)
    finite = np.all(np.isfinite(st), axis=(1, 2)) & np.all(np.isfinite(sens), axis=(1, 2))
    out = {}
    nb = len(limb.bend_dof)
    for j, dof in enumerate(limb.bend_dof):
        name = lm.mj.joint(int(lm.mj.dof_jntid[dof])).name
        k = float(limb.bend_stiffness[j]) * bone
        out[f"{name}_moment_Nm"] = np.where(finite, np.max(np.abs(k * sens[:, :, j]), axis=1), np.nan)
    rest = {lm.mj.tendon(i).name: float(lm.ligaments.rest_length[i]) for i in range(lm.mj.ntendon)}
    for j, (col, tendon) in enumerate(NATIVE_LIGAMENTS.items()):
        el = 1e3 * np.max(sens[:, :, nb + j] - rest[tendon], axis=1).clip(min=0.0)
        out[col] = np.where(finite, el, np.nan)
    return {k: v.tolist() for k, v in out.items()}


def native_accuracy(sc, candidates=NATIVE_TIMESTEPS, fine: float = FINE_TIMESTEP, tol: float = ACCURACY_TOL,
                    finer: float = REFERENCE_CHECK_TIMESTEP) -> dict:
    """Each candidate timestep's largest relative change of the native peak metrics against the native
    run at ``fine``, and the largest candidate within ``tol`` (``native_timestep_s``; the smallest
    candidate, with ``native_within_tol`` False, when none is); the reference checked against a native run at
    ``finer`` (``common.reference_check``, keys prefixed ``native_``)."""
    built = native_models(sc, sensors=True)
    ref = native_metrics(sc, fine, built)
    floor = {k: NATIVE_FLOOR_MOMENT_NM if k.endswith("_Nm") else NATIVE_FLOOR_ELONGATION_MM for k in ref}
    errors, worst, runs = {}, {}, {}
    for dt in candidates:
        runs[dt] = native_metrics(sc, dt, built)
        errors[dt], worst[dt] = max_relerr(runs[dt], ref, floor)
    dt, ok = pick_timestep(errors, tol)
    check = reference_check(runs, ref, native_metrics(sc, finer, built), floor, prefix="native_")
    return dict(native_timestep_s=dt, native_max_relerr_vs_fine=errors[dt], native_worst_metric=worst[dt],
                native_within_tol=ok, native_relerr_by_timestep={str(k): v for k, v in errors.items()},
                native_fine_metrics=ref, **check)
