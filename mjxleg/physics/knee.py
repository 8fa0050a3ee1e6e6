"""Knee statics: the knee pose from its six DOFs, the generalised elastic force on them (the force laws
of ``physics.forces`` mapped by virtual work), the soft-tissue restraint and the settled initial pose
(Newton root of that force through ``lax.custom_root``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.model.build import LegModel
from mjxleg.model.params import Params
from mjxleg.physics import forces as F


def qpos_addresses(lm: LegModel, dofs) -> np.ndarray:
    """qpos addresses of single-DOF joints given by their dof addresses."""
    return np.array([lm.mj.jnt_qposadr[lm.mj.dof_jntid[i]] for i in dofs], dtype=int)


def _knee_qadr(lm):
    return qpos_addresses(lm, lm.knee_dof)


def condyle_pairs(lm):
    """The 4 condyle contact pairs of a leg: plane points and normals (tibia_1 frame) and condyle index.

    Order: medial-plateau, lateral-plateau, medial-eminence, lateral-eminence
    (``metrics.condyle_forces`` sums them per condyle).  ``lm`` is a ``LegModel`` or a ``Limb``.
    """
    plane_local = np.stack([lm.plateau_point, lm.plateau_point, lm.eminence_point[0], lm.eminence_point[1]])
    normal_local = np.stack([[0, 0, 1.0], [0, 0, 1.0], lm.eminence_normal[0], lm.eminence_normal[1]])
    return plane_local, normal_local, np.array([0, 1, 0, 1])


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


def knee_lengths_and_penetrations(lm: LegModel, q):
    """Ligament lengths between their attachment sites (nlig,) and the 4 condyle penetrations
    (:func:`condyle_pairs` order), both in m, at the knee DOFs ``q`` (6,)."""
    knee = jnp.asarray(lm.knee_in_femur)
    plane_local, normal_local, which = condyle_pairs(lm)
    centre = jnp.asarray(lm.condyle_local)[which]
    t, R = knee_pose(q)
    to_f4 = lambda x: knee + t + x @ R.T  # noqa: E731  tibia_1 local -> femur_4 frame
    length = F.safe_norm(to_f4(jnp.asarray(lm.lig_tibia_local)) - jnp.asarray(lm.lig_femur_local))
    nrm = jnp.asarray(normal_local) @ R.T
    pen = lm.condyle_radius - F.dot_last(centre - to_f4(jnp.asarray(plane_local)), nrm)
    return length, pen


def knee_force(lm: LegModel, p: Params, q):
    """Generalised elastic force of the ligaments, condyle contacts and knee soft tissue on the 6 knee DOFs.

    The laws are those of ``physics.loads.limb_forces``, called here, not rewritten:
    ``forces.ligament_force`` and ``forces.penalty_contact`` at zero rate and without damage, and
    :func:`knee_soft_tissue` at zero velocity.  They are mapped onto the DOFs by virtual work, the
    vector-Jacobian product of the ligament lengths and contact penetrations with their forces, so the
    result is ``-dU/dq`` of the elastic energy those forces derive from (N on the translations, N m
    on the rotations) without a second copy of any law.

    Args:
      lm: the leg.  p: the parameters (ligament and condyle stiffness, toe strain).
      q: (6,) knee DOFs: translations x, y, z (m), valgus, flexion, axial rotation (rad).
    """
    lg = lm.ligaments
    rest = jnp.asarray(lg.rest_length)
    stiffness = jnp.asarray(lg.stiffness) * p.lig_stiffness_scale
    (length, pen), pullback = jax.vjp(lambda q: knee_lengths_and_penetrations(lm, q), q)
    tension, _ = F.ligament_force(length, jnp.zeros_like(length), rest, stiffness, 0.0, p.lig_toe_strain, 0.0)
    normal = F.penalty_contact(pen, jnp.zeros_like(pen), p.condyle_stiffness, 0.0)
    (elastic,) = pullback((-tension, -normal))
    return elastic + knee_soft_tissue(q, jnp.zeros_like(q), p.knee_muscle_tone)


KNEE_SOFT_TISSUE_K = np.array([float(C.KNEE_SOFT_TISSUE_TRANS)] * 3 + [float(C.KNEE_SOFT_TISSUE_ROT)] * 3)
KNEE_SOFT_TISSUE_K3 = np.array([0.0] * 3 + [float(C.KNEE_SOFT_TISSUE_ROT3)] * 3)


def knee_soft_tissue(q, qd, tone=1.0):
    """Generalised force of the soft tissue crossing the knee: ``-tone (k q + k3 q^3) - c qd`` per DOF.

    ``tone`` (``Params.knee_muscle_tone``) scales the restraint (muscle tone: 0 for a PMHS specimen); the small
    damping ``c`` (numerical regularity) stays."""
    kd = np.array([float(C.KNEE_TRANS_DAMPING)] * 3 + [float(C.KNEE_ROT_DAMPING)] * 3)
    return -tone * (KNEE_SOFT_TISSUE_K * q + KNEE_SOFT_TISSUE_K3 * q**3) - kd * qd


SETTLE_DOFS = np.array([0, 1, 2, 3, 5])  # knee DOFs solved for; flexion stays at the straight pose


SETTLE_ITERATIONS = 30     # Newton iterations of settle_knee (fixed: one static shape in the batched rollout)
SETTLE_STEP_LIMIT = 2e-3   # m or rad: the largest Newton step per DOF
SETTLE_REGULARISATION = 1e-9  # x trace of the Jacobian, added to its diagonal
SETTLE_START_Z = -1e-3     # m: the tibia starts 1 mm below the condyles


def newton_steps(residual, x0, iters: int = SETTLE_ITERATIONS):
    """``iters`` damped Newton steps on ``residual(x) = 0`` from ``x0`` (Jacobian by ``jax.jacfwd``, each step
    clipped to ``SETTLE_STEP_LIMIT`` per DOF, the diagonal regularised by ``SETTLE_REGULARISATION``)."""
    jac = jax.jacfwd(residual)

    def newton(x, _):
        J = jac(x)
        dx = -jnp.linalg.solve(J + SETTLE_REGULARISATION * jnp.eye(len(x)) * jnp.trace(J), residual(x))
        return x + jnp.clip(dx, -SETTLE_STEP_LIMIT, SETTLE_STEP_LIMIT), None

    x, _ = jax.lax.scan(newton, x0, None, length=iters)
    return x


def settle_knee(lm: LegModel, p: Params, iters: int = SETTLE_ITERATIONS):
    """Knee DOFs at static equilibrium under ligament pre-tension and condyle contact.

    Newton iterations on the root of :func:`knee_force` over the three translations, valgus and axial
    rotation (its Jacobian by ``jax.jacfwd``: the stiffness matrix); derivatives with respect to ``p``
    come from the implicit function theorem (``jax.lax.custom_root``), not from unrolling the iterations.
    Flexion is a mechanism of the knee (only muscles set it), so it stays at the straight standing pose
    of the seeds.  Returns the 6 knee DOF values.

    Hand-written rather than ``optimistix.root_find(..., optimistix.Newton(...))``: measured to give the same
    pose and implicit derivative, faster, with a fixed step count that keeps one static loop in the batched
    rollout (docs/architecture.md#hand-written-numerics-and-the-libraries).
    """
    def residual(x):
        return knee_force(lm, p, jnp.zeros(6, x.dtype).at[SETTLE_DOFS].set(x))[SETTLE_DOFS]

    def newton_solve(f, x0):
        return newton_steps(f, x0, iters)

    def tangent_solve(lin, y):  # implicit-function derivative: one solve with the Jacobian
        return jnp.linalg.solve(jax.jacfwd(lin)(y), y)

    x0 = jnp.zeros(len(SETTLE_DOFS)).at[2].set(SETTLE_START_Z)
    x = jax.lax.custom_root(residual, x0, newton_solve, tangent_solve)
    return jnp.zeros(6, x.dtype).at[SETTLE_DOFS].set(x)
