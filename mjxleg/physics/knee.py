"""Knee statics: the knee pose from its six DOFs, its elastic energy, the soft-tissue restraint and the
settled initial pose (Newton root of the energy gradient through ``lax.custom_root``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.model.build import LegModel
from mjxleg.model.params import Params
from mjxleg.physics import forces as F


def _qadr(lm: LegModel, dofs) -> np.ndarray:
    """qpos addresses of single-DOF joints given by their dof addresses."""
    return np.array([lm.mj.jnt_qposadr[lm.mj.dof_jntid[i]] for i in dofs], dtype=int)


def _knee_qadr(lm):
    return _qadr(lm, lm.knee_dof)


def _condyle_pairs(lm):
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
