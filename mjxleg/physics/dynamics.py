"""MuJoCo's smooth dynamics, unrolled over the static kinematic tree: the fast engine.

The rollout's default engine (``Scenario(engine="tree")``).  It computes, for the tree models of
:mod:`mjxleg.model.build` (free, ball, slide and hinge joints; no contacts or constraints, which our
force laws replace), the same quantities as MJX's ``fwd_position`` + ``fwd_velocity`` +
``fwd_acceleration`` + ``euler`` (``mujoco/mjx/_src/smooth.py``, ``forward.py``, ``passive.py``)
and MuJoCo C's ``mj_step1``/``mj_step2``:

- kinematics (``xpos``, ``xquat``, ``xmat``, ``xipos``, ``ximat``, joint anchors and axes),
- ``com_pos`` (``subtree_com``, ``cinert``, ``cdof``) and ``com_vel`` (``cvel``, ``cdof_dot``),
- the composite-rigid-body mass matrix and its solve (dense Cholesky; MuJoCo's is a tree-sparse
  ``L'DL``, the same to rounding),
- the recursive Newton-Euler bias forces (gravity, Coriolis, centrifugal), joint springs and
  dampers, and ``xfrc_applied`` mapped through the body Jacobians,
- the semi-implicit Euler step (quaternions integrated on the manifold).

Why not MJX itself: MJX's generic code (``scan.body_tree`` over depth levels, small ``sum``
reductions and batched 3x3 products) runs about 10x slower than MuJoCo C on XLA:CPU under ``vmap``
(docs/performance.md).  Here the tree walk is
unrolled in Python over the static structure with each body's frame as per-variant scalars,
per-body and per-dof quantities are small arrays written out component by component (no small
reductions, gathers or scatters), constant zeros of the model (joint offsets, unit axes,
identity frames) are skipped, so under ``vmap`` XLA sees elementwise loops over the batch.  The
result is the same physics to float rounding (tests/test_dynamics.py checks it against MJX,
tests/test_mujoco_c.py the whole rollout against MuJoCo C) and is differentiable with
``jax.grad``/``jax.jacfwd`` like any JAX code.

Only ``body_mass`` and ``body_inertia`` are traced (the buttock mass of a variant); everything
else is read once from the ``mujoco.MjModel``.
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.linalg
import mujoco
import numpy as np

from mjxleg.model.params import float_array

FREE, BALL, SLIDE, HINGE = (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL),
                            int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
MINVAL = float(mujoco.mjMINVAL)       # MuJoCo's guard against division by a zero subtree mass
_QUAT_EPS = 1e-30                      # squared-norm floor: a zero angular velocity has a finite gradient


class State(NamedTuple):
    """The integrated state of one variant (the part of ``mjx.Data`` the rollout carries).

    ``q`` and ``v`` are tuples of per-variant scalars, one per ``qpos``/``qvel`` entry: carried
    this way, every entry is its own contiguous vector over a batch, and XLA:CPU never transposes
    a batched ``qpos`` array between the loops of a step.  ``qpos``/``qvel`` give the arrays.
    """

    q: tuple
    v: tuple
    time: Any

    @property
    def qpos(self):
        return jnp.stack(self.q)

    @property
    def qvel(self):
        return jnp.stack(self.v)

    @classmethod
    def of(cls, qpos, qvel, time) -> "State":
        """From ``qpos`` (nq,) and ``qvel`` (nv,) arrays."""
        return cls(tuple(qpos[i] for i in range(qpos.shape[0])), tuple(qvel[i] for i in range(qvel.shape[0])), time)

    def replace(self, qpos=None, qvel=None) -> "State":
        return State.of(self.qpos if qpos is None else qpos, self.qvel if qvel is None else qvel, self.time)


@dataclasses.dataclass(frozen=True, eq=False)
class Joint:
    type: int
    qadr: int
    dadr: int
    pos: tuple
    axis: tuple
    qpos0: float
    stiffness: float
    qpos_spring: tuple


@dataclasses.dataclass(frozen=True, eq=False)
class Tree:
    """Static structure of a ``mujoco.MjModel`` for the unrolled dynamics."""

    mj: Any
    nbody: int
    nq: int
    nv: int
    parent: tuple
    rootid: tuple
    children: tuple
    joints: tuple            # per body: tuple of Joint
    mocap: tuple             # per body: True for a mocap body (static at body_pos/body_quat)
    body_pos: tuple
    body_quat: tuple
    body_ipos: tuple
    body_iquat: tuple
    dof_body: tuple
    dof_parent: tuple
    dof_armature: tuple
    dof_damping: tuple
    gravity: tuple
    timestep: float


_TREES: dict[int, Tree] = {}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ModelArrays:
    """The traced part of the model for this engine (see the module docstring): ``body_mass`` (nbody,) and
    ``body_inertia`` (nbody, 3), as ``mjx.put_model`` converts them (jax's default float dtype), with
    ``mjx.Model``'s ``replace``.  The default engine carries this instead of an ``mjx.Model``, so it never
    imports ``mujoco.mjx``."""

    body_mass: Any
    body_inertia: Any

    @classmethod
    def of(cls, mj: mujoco.MjModel) -> "ModelArrays":
        return cls(float_array(mj.body_mass), float_array(mj.body_inertia))

    def replace(self, **changes) -> "ModelArrays":
        return dataclasses.replace(self, **changes)


def tree_of(mj: mujoco.MjModel) -> Tree:
    """The :class:`Tree` of ``mj`` (cached per model object).

    Raises:
      NotImplementedError: for model features this engine does not implement (contacts or
        other constraints enabled, actuators, tendon springs, implicit Euler damping, springs
        on free or ball joints, another integrator); use ``Scenario(engine="mjx")`` for those.
    """
    t = _TREES.get(id(mj))
    if t is not None and t.mj is mj:
        return t
    dis = int(mj.opt.disableflags)
    unsupported = []
    if mj.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER:
        unsupported.append(f"integrator {mj.opt.integrator} (only Euler)")
    if not dis & mujoco.mjtDisableBit.mjDSBL_CONSTRAINT and (mj.ngeom and np.any(mj.geom_contype | mj.geom_conaffinity)
                                                             or mj.neq or np.any(mj.jnt_limited)):
        unsupported.append("constraints (contacts, equalities or joint limits)")
    if mj.nu:
        unsupported.append("actuators")
    if mj.ntendon and np.any(mj.tendon_stiffness) or mj.ntendon and np.any(mj.tendon_damping):
        unsupported.append("tendon springs or dampers")
    if np.any(mj.dof_damping) and not dis & mujoco.mjtDisableBit.mjDSBL_EULERDAMP:
        unsupported.append("implicit Euler damping (set mjDSBL_EULERDAMP)")
    if np.any(mj.dof_frictionloss):
        unsupported.append("dof friction loss")
    springs = not dis & mujoco.mjtDisableBit.mjDSBL_SPRING
    if springs and np.any((mj.jnt_stiffness != 0) & (mj.jnt_type == FREE)):
        unsupported.append("springs on free joints")
    if unsupported:
        raise NotImplementedError("mjxleg.physics.dynamics does not implement " + "; ".join(unsupported)
                                  + " (use Scenario(engine='mjx'))")
    joints = []
    for b in range(mj.nbody):
        js = []
        for j in range(mj.body_jntadr[b], mj.body_jntadr[b] + mj.body_jntnum[b]):
            typ, qa = int(mj.jnt_type[j]), int(mj.jnt_qposadr[j])
            width = {FREE: 7, BALL: 4}.get(typ, 1)
            js.append(Joint(typ, qa, int(mj.jnt_dofadr[j]), tuple(float(x) for x in mj.jnt_pos[j]),
                            tuple(float(x) for x in mj.jnt_axis[j]), float(mj.qpos0[qa]),
                            float(mj.jnt_stiffness[j]) if springs else 0.0,
                            tuple(float(x) for x in mj.qpos_spring[qa:qa + width])))
        joints.append(tuple(js))
    children = [[] for _ in range(mj.nbody)]
    for b in range(1, mj.nbody):
        children[int(mj.body_parentid[b])].append(b)
    damper = not dis & mujoco.mjtDisableBit.mjDSBL_DAMPER
    grav = (0.0, 0.0, 0.0) if dis & mujoco.mjtDisableBit.mjDSBL_GRAVITY else tuple(float(g) for g in mj.opt.gravity)
    vec = lambda a: tuple(tuple(float(x) for x in row) for row in a)  # noqa: E731
    t = Tree(mj=mj, nbody=mj.nbody, nq=mj.nq, nv=mj.nv, parent=tuple(int(x) for x in mj.body_parentid),
             rootid=tuple(int(x) for x in mj.body_rootid), children=tuple(tuple(c) for c in children),
             joints=tuple(joints), mocap=tuple(bool(x >= 0) for x in mj.body_mocapid),
             body_pos=vec(mj.body_pos), body_quat=vec(mj.body_quat), body_ipos=vec(mj.body_ipos),
             body_iquat=vec(mj.body_iquat), dof_body=tuple(int(x) for x in mj.dof_bodyid),
             dof_parent=tuple(int(x) for x in mj.dof_parentid),
             dof_armature=tuple(float(x) for x in mj.dof_armature),
             dof_damping=tuple(float(x) if damper else 0.0 for x in mj.dof_damping), gravity=grav,
             timestep=float(mj.opt.timestep))
    _TREES[id(mj)] = t
    return t


# ----------------------------------------------------------------------------------------------
# Small vector algebra on tuples of per-variant scalars; Python floats (model constants) are
# folded, and exact zeros skipped, so no operation is spent on them.
# ----------------------------------------------------------------------------------------------
_FENCE: list = []   # unbatched, always-true traced predicates set by the rollout while it traces a step


@contextlib.contextmanager
def fence(pred):
    """While tracing a step, materialise each body's frame (see :func:`_barrier`) with ``pred``, an
    unbatched traced boolean that is always true (the rollout passes ``step index >= 0``)."""
    _FENCE.append(pred)
    try:
        yield
    finally:
        _FENCE.pop()


def _barrier(tree_of_values):
    """Materialise a body's frame before its children use it.

    XLA:CPU fuses elementwise chains into every consumer, so without a boundary each output of
    the kinematics recomputes the whole chain from the root, per output element
    (docs/performance.md#measurements-behind-the-code).  ``lax.optimization_barrier`` is expanded away before
    fusion on CPU; a ``lax.cond`` on the unbatched predicate of :func:`fence` is a real boundary
    (a conditional is never fused), and costs a few microseconds per step for the whole batch.
    Without a fence (a single unbatched call) this is the identity."""
    if not _FENCE:
        return tree_of_values
    leaves, treedef = jax.tree_util.tree_flatten(tree_of_values)
    idx = [i for i, x in enumerate(leaves) if not isinstance(x, float)]
    if not idx:
        return tree_of_values
    live = [leaves[i] for i in idx]
    done = jax.lax.cond(_FENCE[-1], lambda xs: xs, lambda xs: [jnp.zeros_like(x) for x in xs], live)
    for i, x in zip(idx, done):
        leaves[i] = x
    return jax.tree_util.tree_unflatten(treedef, leaves)


def _is0(x) -> bool:
    return isinstance(x, float) and x == 0.0


def _is1(x) -> bool:
    return isinstance(x, float) and x == 1.0


def _mul(a, b):
    if _is0(a) or _is0(b):
        return 0.0
    if _is1(a):
        return b
    if _is1(b):
        return a
    return a * b


def _sum(*terms):
    out = 0.0
    for t in terms:
        if _is0(t):
            continue
        out = t if _is0(out) else out + t
    return out


def _add(a, b):
    return tuple(_sum(x, y) for x, y in zip(a, b))


def _sub(a, b):
    return tuple(_sum(x, _mul(-1.0, y)) for x, y in zip(a, b))


def _scale(a, s):
    return tuple(_mul(x, s) for x in a)


def _dot(a, b):
    return _sum(*(_mul(x, y) for x, y in zip(a, b)))


def _matvec(R, v):
    return tuple(_dot(row, v) for row in R)


def _quat_mul(u, v):
    return (_sum(_mul(u[0], v[0]), _mul(-1.0, _mul(u[1], v[1])), _mul(-1.0, _mul(u[2], v[2])),
                 _mul(-1.0, _mul(u[3], v[3]))),
            _sum(_mul(u[0], v[1]), _mul(u[1], v[0]), _mul(u[2], v[3]), _mul(-1.0, _mul(u[3], v[2]))),
            _sum(_mul(u[0], v[2]), _mul(-1.0, _mul(u[1], v[3])), _mul(u[2], v[0]), _mul(u[3], v[1])),
            _sum(_mul(u[0], v[3]), _mul(u[1], v[2]), _mul(-1.0, _mul(u[2], v[1])), _mul(u[3], v[0])))


def _quat_mat(q):
    """Rotation matrix (rows) of a unit quaternion (w, x, y, z), as MJX ``math.quat_to_mat``."""
    if all(isinstance(x, float) for x in q):
        m = np.zeros(9)
        mujoco.mju_quat2Mat(m, np.asarray(q, float))
        return tuple(tuple(float(x) for x in m[3 * i:3 * i + 3]) for i in range(3))
    w, x, y, z = q
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    return ((ww + xx - yy - zz, 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), ww - xx + yy - zz, 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), ww - xx - yy + zz))


def _normalize4(q):
    n = jnp.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return tuple(x / n for x in q)


def _axis_angle_quat(axis, angle):
    s, c = jnp.sin(0.5 * angle), jnp.cos(0.5 * angle)
    return (c, _mul(axis[0], s), _mul(axis[1], s), _mul(axis[2], s))


def _quat_integrate(q, w, h):
    """``q * exp(h w / 2)``, normalised (MJX ``math.quat_integrate``; ``w`` in the local frame)."""
    n2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    n = jnp.sqrt(n2 + _QUAT_EPS)
    s = jnp.sin(0.5 * h * n) / n
    dq = (jnp.cos(0.5 * h * n), w[0] * s, w[1] * s, w[2] * s)
    return _normalize4(_quat_mul(q, dq))


def _stack(vals, dtype, shape=None):
    """A tuple tree of scalars/floats -> array (floats become constants broadcast to the batch)."""
    def rec(v):
        if isinstance(v, tuple):
            return jnp.stack([rec(x) for x in v])
        return jnp.asarray(v, dtype)
    out = rec(vals)
    return out if shape is None else out.reshape(shape)


_ZERO3 = (0.0, 0.0, 0.0)
_EYE = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


# ----------------------------------------------------------------------------------------------
# Position and velocity stage
# ----------------------------------------------------------------------------------------------
class Stage1(NamedTuple):
    """What the acceleration stage needs from the position/velocity stage (arrays)."""

    qpos: Any
    qvel: Any
    xipos: Any
    subtree_com: Any
    cinert: Any
    cdof: Any
    cdof_dot: Any
    cvel: Any
    q: tuple = ()     # qpos entries (quaternions normalised), per-variant scalars


def forward(tree: Tree, qpos, qvel, body_mass, body_inertia):
    """Kinematics, ``com_pos`` and ``com_vel`` at ``(qpos, qvel)``.

    Returns:
      (dict of arrays ``qpos`` (normalised quaternions), ``xpos`` (nbody, 3), ``xquat`` (nbody, 4),
      ``xmat`` (nbody, 3, 3), ``xipos``, ``ximat``, ``subtree_com``, ``cvel`` (nbody, 6), and the
      :class:`Stage1` for :func:`acceleration`).
    """
    q = list(qpos) if isinstance(qpos, (tuple, list)) else [qpos[i] for i in range(tree.nq)]
    v = tuple(qvel) if isinstance(qvel, (tuple, list)) else tuple(qvel[i] for i in range(tree.nv))
    dtype = q[0].dtype
    qvel = jnp.stack(v)
    nb = tree.nbody
    xpos, xquat, xmat = [_ZERO3] * nb, [(1.0, 0.0, 0.0, 0.0)] * nb, [_EYE] * nb
    anchors, axes = {}, {}
    for b in range(1, nb):
        if tree.mocap[b]:
            xpos[b], xquat[b] = tree.body_pos[b], tree.body_quat[b]
            xmat[b] = _quat_mat(xquat[b])
            continue
        p = tree.parent[b]
        pos = _add(xpos[p], _matvec(xmat[p], tree.body_pos[b]))
        quat = _quat_mul(xquat[p], tree.body_quat[b])
        for j in tree.joints[b]:
            if j.type == FREE:
                anchors[j] = tuple(q[j.qadr:j.qadr + 3])
                pos = anchors[j]
                quat = _normalize4(tuple(q[j.qadr + 3:j.qadr + 7]))
                q[j.qadr + 3:j.qadr + 7] = quat
                continue
            R = _quat_mat(quat)
            anchor = _add(_matvec(R, j.pos), pos)
            axis = _matvec(R, j.axis)
            anchors[j], axes[j] = anchor, axis
            if j.type == BALL:
                qloc = _normalize4(tuple(q[j.qadr:j.qadr + 4]))
                q[j.qadr:j.qadr + 4] = qloc
                quat = _quat_mul(quat, qloc)
                pos = _sub(anchor, _matvec(_quat_mat(quat), j.pos))
            elif j.type == HINGE:
                quat = _quat_mul(quat, _axis_angle_quat(j.axis, _sum(q[j.qadr], -j.qpos0)))
                pos = _sub(anchor, _matvec(_quat_mat(quat), j.pos))
            else:  # SLIDE
                pos = _add(pos, _scale(axis, _sum(q[j.qadr], -j.qpos0)))
        xpos[b], xquat[b], xmat[b] = _barrier((pos, quat, _quat_mat(quat)))
    xpos_a, xmat_a = _stack(tuple(xpos), dtype), _stack(tuple(xmat), dtype)       # (nb, 3), (nb, 3, 3)
    ipos = np.asarray(tree.body_ipos)
    xipos = xpos_a + sum(xmat_a[:, :, k] * ipos[:, None, k] for k in range(3) if np.any(ipos[:, k]))
    Ri = np.stack([np.asarray(_quat_mat(q)) for q in tree.body_iquat])            # (nb, 3, 3) constant
    ximat = sum(xmat_a[:, :, k, None] * Ri[:, None, k, :] for k in range(3))

    # --- com_pos: subtree centres of mass, inertias about them, motion dofs
    mass = body_mass.astype(dtype)
    mx = xipos * mass[:, None]
    smass, spos = [mass[b] for b in range(nb)], [mx[b] for b in range(nb)]
    for b in range(nb - 1, 0, -1):
        p = tree.parent[b]
        smass[p] = smass[p] + smass[b]
        spos[p] = spos[p] + spos[b]
    smass, spos = jnp.stack(smass), jnp.stack(spos)
    subtree_com = jnp.where((smass < MINVAL)[:, None], xipos, spos / jnp.maximum(smass, MINVAL)[:, None])
    off = xipos - subtree_com[np.asarray(tree.rootid)]
    Ik = body_inertia.astype(dtype)
    oo = off[:, 0] * off[:, 0] + off[:, 1] * off[:, 1] + off[:, 2] * off[:, 2]

    def inert(a, c):
        rot = sum(ximat[:, a, k] * ximat[:, c, k] * Ik[:, k] for k in range(3))
        return rot + mass * ((oo if a == c else 0.0) - off[:, a] * off[:, c])
    cinert = jnp.stack([inert(0, 0), inert(1, 1), inert(2, 2), inert(0, 1), inert(0, 2), inert(1, 2),
                        off[:, 0] * mass, off[:, 1] * mass, off[:, 2] * mass, mass], axis=-1)
    cinert = cinert * (np.arange(nb) > 0)[:, None]                                 # the world body: none

    # motion dofs: rotations [axis, axis x (com - anchor)], translations [0, axis]
    dof_axis, dof_anchor, dof_rot, groups = [None] * tree.nv, [None] * tree.nv, np.zeros(tree.nv), []
    for b in range(1, nb):
        for j in tree.joints[b]:
            if j.type in (FREE, BALL):
                r0 = j.dadr
                if j.type == FREE:
                    for k in range(3):
                        dof_axis[j.dadr + k] = tuple(1.0 if i == k else 0.0 for i in range(3))
                        dof_anchor[j.dadr + k] = anchors[j]
                    groups.append(("translation", [j.dadr + k for k in range(3)]))
                    r0 = j.dadr + 3
                for k in range(3):
                    dof_axis[r0 + k] = tuple(xmat[b][i][k] for i in range(3))
                    dof_anchor[r0 + k] = anchors[j]
                    dof_rot[r0 + k] = 1.0
                groups.append(("dot", [r0 + k for k in range(3)]))
            else:
                dof_axis[j.dadr], dof_anchor[j.dadr] = axes[j], anchors[j]
                dof_rot[j.dadr] = 1.0 if j.type == HINGE else 0.0
                groups.append(("dot", [j.dadr]))
    axis = _stack(tuple(dof_axis), dtype)                                          # (nv, 3)
    offset = subtree_com[np.asarray(tree.rootid)[np.asarray(tree.dof_body)]] - _stack(tuple(dof_anchor), dtype)
    cdof = jnp.concatenate([axis * dof_rot[:, None], _cross_cols(axis, offset) * dof_rot[:, None]
                            + axis * (1.0 - dof_rot)[:, None]], axis=-1)           # (nv, 6)

    # --- com_vel: body velocities, and the dof derivatives cvel x cdof (cvel before the joint)
    vel = cdof * qvel[:, None].astype(dtype)
    zero6 = jnp.zeros(6, dtype)
    cv_body = [zero6] * nb
    cv_before = [zero6] * tree.nv
    dot_on = np.zeros(tree.nv)
    gi = 0
    for b in range(1, nb):
        cv = cv_body[tree.parent[b]]
        while gi < len(groups) and tree.dof_body[groups[gi][1][0]] == b:
            kind, dofs = groups[gi]
            for dd in dofs:
                cv_before[dd] = cv
                dot_on[dd] = kind == "dot"
            for dd in dofs:
                cv = cv + vel[dd]
            gi += 1
        cv_body[b] = cv
    cdof_dot = _motion_cross_cols(jnp.stack(cv_before), cdof) * dot_on[:, None]
    cvel = jnp.stack(cv_body)
    out = dict(qpos=_stack(tuple(q), dtype), xpos=xpos_a, xquat=_stack(tuple(xquat), dtype), xmat=xmat_a,
               xipos=xipos, ximat=ximat, subtree_com=subtree_com, cvel=cvel)
    return out, Stage1(out["qpos"], qvel, xipos, subtree_com, cinert, cdof, cdof_dot, cvel, tuple(q))


def _cross_cols(a, b):
    return jnp.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                      a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _motion_cross_cols(u, v):
    return jnp.concatenate([_cross_cols(u[..., :3], v[..., :3]),
                            _cross_cols(u[..., 3:], v[..., :3]) + _cross_cols(u[..., :3], v[..., 3:])], axis=-1)


def _motion_cross_force_cols(v, f):
    return jnp.concatenate([_cross_cols(v[..., :3], f[..., :3]) + _cross_cols(v[..., 3:], f[..., 3:]),
                            _cross_cols(v[..., :3], f[..., 3:])], axis=-1)


# ----------------------------------------------------------------------------------------------
# Acceleration stage and integration
# ----------------------------------------------------------------------------------------------
def _dof_ancestors(tree: Tree, i: int):
    out = []
    j = tree.dof_parent[i]
    while j >= 0:
        out.append(j)
        j = tree.dof_parent[j]
    return out


def _dof_masks(tree: Tree):
    """Static (nv, nv) mask of the mass matrix's lower triangle: (i, j) with j an ancestor of dof i or i."""
    mask = np.zeros((tree.nv, tree.nv))
    for i in range(tree.nv):
        mask[i, i] = 1.0
        for j in _dof_ancestors(tree, i):
            mask[i, j] = 1.0
    return mask


def _inert_mul_cols(I, v):
    """``_inert_mul`` over rows: ``I`` (n, 10), ``v`` (n, 6) arrays, column by column (no reductions)."""
    c = [I[:, k] for k in range(10)]
    w = [v[:, k] for k in range(3)]
    u = [v[:, k] for k in range(3, 6)]
    xx, yy, zz, xy, xz, yz, cx, cy, cz, m = c
    ang = (xx * w[0] + xy * w[1] + xz * w[2] + cy * u[2] - cz * u[1],
           xy * w[0] + yy * w[1] + yz * w[2] + cz * u[0] - cx * u[2],
           xz * w[0] + yz * w[1] + zz * w[2] + cx * u[1] - cy * u[0])
    lin = (m * u[0] - (cy * w[2] - cz * w[1]), m * u[1] - (cz * w[0] - cx * w[2]), m * u[2] - (cx * w[1] - cy * w[0]))
    return jnp.stack(ang + lin, axis=-1)


def composite_inertia(tree: Tree, s: Stage1) -> list:
    """Composite rigid-body inertias (MuJoCo ``crb``): per body, the ``cinert`` of its subtree below the
    world's children, a list of (10,) arrays (stack it for MuJoCo's (nbody, 10) ``d.crb``)."""
    crb = [s.cinert[b] for b in range(tree.nbody)]
    for b in range(tree.nbody - 1, 0, -1):
        p = tree.parent[b]
        if p > 0:
            crb[p] = crb[p] + crb[b]
    return crb


def dof_inertia(tree: Tree, s: Stage1, crb: list):
    """``f`` (nv, 6): each dof's motion ``cdof`` times the composite inertia of its body, so that
    ``M[i, j] = cdof_j . f_i`` for ``j`` an ancestor of dof ``i`` (or ``i``), armature aside."""
    return _inert_mul_cols(jnp.stack([crb[b] for b in tree.dof_body]), s.cdof)


def mass_matrix(tree: Tree, f, cdof, dtype):
    """The dense joint-space mass matrix (MuJoCo C: ``mj_fullM`` of ``d.M``) from :func:`dof_inertia`."""
    low = sum(f[:, None, a] * cdof[None, :, a] for a in range(6)) * _dof_masks(tree)
    return low + low.T - jnp.diag(jnp.diagonal(low)) + jnp.diag(jnp.asarray(tree.dof_armature, dtype))


def applied_minus_bias(tree: Tree, s: Stage1, qfrc_applied, xfrc_applied):
    """``qfrc_applied`` + the body wrenches ``xfrc_applied`` (nbody, 6: force, torque at ``xipos``)
    mapped through the body Jacobians - the bias forces (RNE without acceleration: gravity, Coriolis,
    centrifugal; MuJoCo ``qfrc_bias``).  With zero applied forces it is ``-qfrc_bias``."""
    nb = tree.nbody
    dtype = qfrc_applied.dtype
    dof_body = np.asarray(tree.dof_body)
    cdof = s.cdof
    # bias (RNE without acceleration) and external wrenches, one backward pass over the bodies
    g = tree.gravity
    acc_dof = s.cdof_dot * s.qvel[:, None]
    cacc = [jnp.asarray((0.0, 0.0, 0.0, -g[0], -g[1], -g[2]), dtype)] * nb
    for b in range(1, nb):
        ca = cacc[tree.parent[b]]
        for dd in np.flatnonzero(dof_body == b):
            ca = ca + acc_dof[dd]
        cacc[b] = ca
    cacc = jnp.stack(cacc)
    loc = _inert_mul_cols(s.cinert, cacc) + _motion_cross_force_cols(s.cvel, _inert_mul_cols(s.cinert, s.cvel))
    fb, tau = xfrc_applied[:, :3], xfrc_applied[:, 3:]
    r = s.xipos - s.subtree_com[np.asarray(tree.rootid)]
    Fb = jnp.concatenate([tau + _cross_cols(r, fb), fb], axis=-1) - loc
    F = [Fb[b] for b in range(nb)]
    for b in range(nb - 1, 0, -1):
        p = tree.parent[b]
        if p > 0:
            F[p] = F[p] + F[b]
    Fd = jnp.stack([F[b] for b in tree.dof_body])                       # (nv, 6)
    return qfrc_applied + sum(cdof[:, a] * Fd[:, a] for a in range(6))


def add_passive(tree: Tree, s: Stage1, rhs, dtype):
    """``rhs`` + the passive forces (MuJoCo ``qfrc_passive``): joint dampers and springs."""
    if any(tree.dof_damping):
        rhs = rhs - jnp.asarray(tree.dof_damping, dtype) * s.qvel
    springs = [(j.dadr, j.qadr, j.stiffness, j.qpos_spring[0]) for js in tree.joints for j in js
               if j.stiffness and j.type in (HINGE, SLIDE)]
    if springs:  # joint springs on hinges and slides: -k (q - q_spring)
        da, qa, k, q0 = (np.array(x) for x in zip(*springs))
        rhs = rhs.at[da].add(-k * (s.qpos[qa] - q0))
    for js in tree.joints:   # ball-joint springs: -k * (rotation vector of q_spring^-1 q), MJX quat_sub
        for j in js:
            if j.stiffness and j.type == BALL:
                qs = j.qpos_spring
                dq = _quat_mul((qs[0], -qs[1], -qs[2], -qs[3]), tuple(s.q[j.qadr:j.qadr + 4]))
                vec = jnp.stack(dq[1:])
                n = jnp.sqrt(jnp.sum(vec * vec) + _QUAT_EPS)
                angle = 2.0 * jnp.arctan2(n, dq[0])
                angle = jnp.where(angle > jnp.pi, angle - 2.0 * jnp.pi, angle)
                rhs = rhs.at[j.dadr:j.dadr + 3].add(-j.stiffness * vec * (angle / n))
    return rhs


def smooth_force(tree: Tree, s: Stage1, qfrc_applied, xfrc_applied):
    """Passive + applied - bias forces (nv,): the right-hand side of ``M qacc`` (MuJoCo ``qfrc_smooth``
    without actuators), from :func:`applied_minus_bias` and :func:`add_passive`."""
    return add_passive(tree, s, applied_minus_bias(tree, s, qfrc_applied, xfrc_applied), qfrc_applied.dtype)


def acceleration(tree: Tree, s: Stage1, qfrc_applied, xfrc_applied):
    """``qacc`` (nv,) from the stage-1 quantities, generalised forces ``qfrc_applied`` (nv,) and
    body wrenches ``xfrc_applied`` (nbody, 6: force, torque at ``xipos``), as MJX
    ``fwd_acceleration`` (:func:`smooth_force` solved with the mass matrix).

    The stages (:func:`composite_inertia`, :func:`dof_inertia`, :func:`mass_matrix`,
    :func:`applied_minus_bias`, :func:`add_passive` (the two in :func:`smooth_force`), :func:`solve`) are separate
    functions so that tests/test_engine_stages.py compares each against MuJoCo C."""
    dtype = qfrc_applied.dtype
    # composite inertias, then the mass matrix M[i, j] = cdof_j . (crb_body(i) cdof_i) on the dof tree
    f = dof_inertia(tree, s, composite_inertia(tree, s))
    rhs = smooth_force(tree, s, qfrc_applied, xfrc_applied)
    return solve(mass_matrix(tree, f, s.cdof, dtype), rhs)


def solve(M, b):
    """``M^-1 b`` for the symmetric positive definite mass matrix (dense Cholesky, LAPACK on CPU).

    MuJoCo factorises ``M = L'DL`` over the dof tree (``mj_factorI``); the solution is the same to
    rounding (tests/test_engine_stages.py, against ``mj_solveM``).  In the batched rollout it runs as fast as
    the tree ``L'DL`` unrolled into per-variant scalars with a third of the program, and faster than a dense
    ``L'DL`` with array row updates (docs/performance.md#measurements-behind-the-code).

    It is a ``lax.custom_linear_solve`` on the factor: a derivative is one more solve with the same
    factor, ``dx = M^-1 (db - dM x)`` (and its transpose, ``M`` being symmetric), never the derivative of
    the factorisation.  The value is the same ``cho_solve``; gradients agree with the differentiated
    factorisation's and come faster (docs/performance.md)."""
    factor = jax.scipy.linalg.cho_factor(M, lower=True)
    return jax.lax.custom_linear_solve(lambda x: M @ x, b, lambda _matvec, r: jax.scipy.linalg.cho_solve(factor, r),
                                       symmetric=True)


def integrate(tree: Tree, s: Stage1, qacc, time, dtype) -> State:
    """Semi-implicit Euler: ``qvel += h qacc``, then ``qpos`` with the new ``qvel`` (MJX ``euler``)."""
    h = tree.timestep
    v = [s.qvel[i] + h * qacc[i] for i in range(tree.nv)]
    q = list(s.q)
    for b in range(1, tree.nbody):
        for j in tree.joints[b]:
            qa, da = j.qadr, j.dadr
            if j.type == FREE:
                for k in range(3):
                    q[qa + k] = q[qa + k] + h * v[da + k]
                q[qa + 3:qa + 7] = _quat_integrate(tuple(q[qa + 3:qa + 7]), tuple(v[da + 3:da + 6]), h)
            elif j.type == BALL:
                q[qa:qa + 4] = _quat_integrate(tuple(q[qa:qa + 4]), tuple(v[da:da + 3]), h)
            else:
                q[qa] = q[qa] + h * v[da]
    return State(tuple(jnp.asarray(x, dtype) for x in q), tuple(v), time + h)


def step(tree: Tree, state: State, s: Stage1, qfrc_applied, xfrc_applied) -> State:
    """One step from the stage-1 quantities of ``state`` and the applied forces."""
    qacc = acceleration(tree, s, qfrc_applied, xfrc_applied)
    return integrate(tree, s, qacc, state.time, state.time.dtype)


def initial_state(tree: Tree, dtype) -> State:
    """``qpos0``, zero velocity, time 0 (as ``mjx.make_data``)."""
    return State.of(jnp.asarray(tree.mj.qpos0, dtype), jnp.zeros(tree.nv, dtype), jnp.zeros((), dtype))
