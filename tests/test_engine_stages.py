"""The fast engine (``mjxleg.physics.dynamics``) against MuJoCo C, stage by stage, on the same model.

Reference: MuJoCo C (``mujoco.mj_forward`` / ``mj_step`` on an ``MjData`` of the very ``MjModel`` the
engine reads, float64) at one seeded, non-trivial state: every joint moved by a small random angle
or displacement, every dof moving, random ``qfrc_applied`` and ``xfrc_applied``.  As MJX's
``smooth_test.py``, each stage is compared with its ``mjData`` field:

- kinematics: ``xpos``, ``xmat`` (and ``xipos``, ``subtree_com``);
- ``com_pos`` / ``com_vel``: ``cinert``, ``cdof``, ``cvel``, ``cdof_dot``;
- composite inertia ``crb`` and the mass matrix (``mj_fullM`` of ``d.M``);
- the factorisation, through what it is for: ``M^-1 b`` for three vectors ``b`` against ``mj_solveM``
  (the engine's dense Cholesky is never formed as MuJoCo's tree ``qLD``);
- the bias forces ``qfrc_bias`` and the passive forces ``qfrc_passive``;
- ``qacc`` with the applied forces (``smooth_force`` solved with the mass matrix, as ``dynamics.acceleration``);
- one ``mj_step`` (Euler, as every model here): ``qpos`` and ``qvel`` after it.

Every set-up (isolated limb, standing limb, full body, Kajzer rig, EEVC legform) runs both paths of
the engine: ``unbatched`` (unfenced, as ``simulate()``) and ``fenced``
(inside ``dynamics.fence`` on a traced predicate, ``vmap``-ed, as the batched rollout: per-body
barriers and one Cholesky solve per lane).  Each (set-up, path) is one jitted function returning every
stage.

The engine runs in float32 (its production dtype); the state is rounded to float32 first and MuJoCo C
gets the rounded values, so the differences are the engine's float32 rounding and nothing else.
Tolerances (named below) are about 10x the largest difference measured over the ten cases (the
measurement is next to each); relative quantities are scaled so that every dof counts alike:

- lengths, direction cosines, motion axes: absolute, ``POS_ATOL`` (m), ``ROT_ATOL``, ``CDOF_ATOL``;
- inertias (``cinert``, ``crb``): relative to each body's largest entry, ``INERTIA_RTOL``;
- velocities (``cvel``, ``cdof_dot``): relative to their largest entry, ``VEL_RTOL``;
- the mass matrix: ``|M - M_C|_ij / sqrt(M_C_ii M_C_jj)`` below ``MASS_RTOL``;
- solves, forces, accelerations: each dof weighted by ``sqrt(M_C_ii)`` (its inverse for forces)
  and compared with the largest weighted reference entry, ``SOLVE_RTOL``, ``FORCE_RTOL``,
  ``ACC_RTOL``;
- one step: ``qvel`` against the velocity change over the step (``ACC_RTOL``), ``qpos`` absolute,
  ``QPOS_ATOL`` (m or rad).
"""

from __future__ import annotations

import contextlib
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from conftest import random_state

import mjxleg
from mjxleg.physics import dynamics
from mjxleg.rigs import legform
from mjxleg.rollout import tracecache

SETUPS = ("isolated", "standing", "full_body", "kajzer", "legform")
PATHS = ("unbatched", "fenced")
SEED = 0

# Largest difference measured over the ten (set-up, path) cases in brackets: float32 rounding (the engine in
# float64 gives the full body's mass matrix to 2e-14 of MuJoCo C's).
POS_ATOL = 2e-6       # m: xpos, xipos, subtree_com [2.1e-7]
ROT_ATOL = 3e-6       # xmat entries, direction cosines [2.8e-7]
CDOF_ATOL = 3e-6      # cdof: unit axes (1) and axis x lever arm (m) [2.8e-7]
INERTIA_RTOL = 2e-6   # cinert, crb: of each body's largest entry [1.7e-7]
VEL_RTOL = 4e-6       # cvel, cdof_dot: of their largest entry [4.1e-7]
# mass matrix, |dM_ij| / sqrt(M_ii M_jj) [1.7e-4 full body, 1.4e-5 limb]: the smallest diagonals (the
# full body's foot hinge, 1.9e-3 kg m^2) come out of composite inertias about the whole body's centre of
# mass ~1 m away, a float32 cancellation (3e-7 kg m^2 there)
MASS_RTOL = 2e-3
SOLVE_RTOL = 1e-3     # M^-1 b, sqrt(M_ii)-weighted: the mass matrix's rounding times its conditioning [1.2e-4]
FORCE_RTOL = 2e-6     # qfrc_bias, qfrc_passive, weighted by 1/sqrt(M_ii) [5.4e-7]
ACC_RTOL = 5e-4       # qacc; qvel after a step, of the velocity change; sqrt(M_ii)-weighted [4.4e-5]
QPOS_ATOL = 1e-6      # m or rad: qpos after one step [8.2e-8]


def _model(setup: str) -> mujoco.MjModel:
    if setup == "legform":
        return legform.build().mj
    return mjxleg.Scenario(setup=setup).model().mj


def _state(mj: mujoco.MjModel, seed: int):
    """Small random joint angles and displacements, random velocities and applied forces (float32)."""
    rng = np.random.default_rng(seed)
    qpos, qvel, qfrc, xfrc = random_state(mj, rng, joint_sd=0.05)
    b = rng.normal(0.0, 1.0, (3, mj.nv))                               # solve right-hand sides (scaled below)
    return tuple(np.asarray(x, np.float32) for x in (qpos, qvel, qfrc, xfrc, b))


def _reference(mj: mujoco.MjModel, qpos, qvel, qfrc, xfrc, b):
    """MuJoCo C's stages at the state (float64)."""
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(mj, d)
    M = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, M)
    w = np.sqrt(np.diagonal(M))
    rhs = b * w                                                         # each dof's rhs scaled by sqrt(M_ii)
    x = np.zeros_like(rhs)
    mujoco.mj_solveM(mj, d, x, rhs)
    ref = dict(xpos=d.xpos.copy(), xmat=d.xmat.reshape(-1, 3, 3).copy(), xipos=d.xipos.copy(),
               subtree_com=d.subtree_com.copy(), cinert=d.cinert.copy(), cdof=d.cdof.copy(),
               cvel=d.cvel.copy(), cdof_dot=d.cdof_dot.copy(), crb=d.crb.copy(), M=M, rhs=rhs, solve=x.T,
               qfrc_bias=d.qfrc_bias.copy(), qfrc_passive=d.qfrc_passive.copy())
    d.qfrc_applied[:], d.xfrc_applied[:] = qfrc, xfrc
    mujoco.mj_forward(mj, d)
    ref["qacc"] = d.qacc.copy()
    mujoco.mj_step(mj, d)
    ref["qpos1"], ref["qvel1"] = d.qpos.copy(), d.qvel.copy()
    return ref


LANES = 4   # the fenced path runs batched, as the rollout: the three b and the applied forces, one lane each


def _engine(mj: mujoco.MjModel, path: str):
    """One jitted function of the state returning every stage, on the ``unbatched`` or ``fenced`` path.

    The ``fenced`` path runs as the batched rollout does: ``vmap``-ed over ``LANES`` copies of the state (given
    as (LANES, ...) arrays, so that XLA cannot fold them into one), inside ``dynamics.fence``, each lane one
    Cholesky solve (``dynamics.solve``) of one right-hand side: the three ``b``, then
    ``dynamics.smooth_force``, whose solve is ``qacc`` (``dynamics.acceleration``).  The ``unbatched`` path runs as
    ``simulate()``: one Cholesky solve of the four columns."""
    tree = dynamics.tree_of(mj)
    mass, inertia = jnp.asarray(mj.body_mass, jnp.float32), jnp.asarray(mj.body_inertia, jnp.float32)

    def lane(pred, qpos, qvel, qfrc, xfrc, b, w):
        """Every stage at the state, and the path's solve of ``b + w * smooth_force``."""
        # the rollout's fence: a traced, always-true predicate (a constant one could be folded away)
        with dynamics.fence(pred) if path == "fenced" else contextlib.nullcontext():
            out, s = dynamics.forward(tree, qpos, qvel, mass, inertia)
            crb = dynamics.composite_inertia(tree, s)
            f = dynamics.dof_inertia(tree, s, crb)
            M = dynamics.mass_matrix(tree, f, s.cdof, jnp.float32)
            zero_q, zero_x = jnp.zeros_like(qfrc), jnp.zeros_like(xfrc)
            bias = -dynamics.applied_minus_bias(tree, s, zero_q, zero_x)
            passive = dynamics.add_passive(tree, s, zero_q, jnp.float32)
            rhs = b + w * dynamics.smooth_force(tree, s, qfrc, xfrc)       # (nv,) a lane, (LANES, nv) dense
            x = dynamics.solve(M, rhs) if path == "fenced" else dynamics.solve(M, rhs.T).T
        return dict(xpos=out["xpos"], xmat=out["xmat"], xipos=out["xipos"], subtree_com=out["subtree_com"],
                    cinert=s.cinert, cdof=s.cdof, cvel=s.cvel, cdof_dot=s.cdof_dot, crb=jnp.stack(crb), M=M,
                    qfrc_bias=bias, qfrc_passive=passive, x=x), s

    @tracecache.jit   # compiled with the rollout's compile options
    def stages(pred, qpos, qvel, qfrc, xfrc, rhs):
        b = jnp.concatenate([rhs, jnp.zeros((1, rhs.shape[1]), rhs.dtype)])     # (LANES, nv); the last: 0
        w = jnp.zeros(LANES, rhs.dtype).at[-1].set(1.0)                         # + smooth_force in the last
        if path == "fenced":
            out, s = jax.vmap(lane, in_axes=(None, 0, 0, 0, 0, 0, 0))(pred, qpos, qvel, qfrc, xfrc, b, w)
            out = {k: v if k == "x" else v[0] for k, v in out.items()}
            s = jax.tree_util.tree_map(lambda a: a[-1], s)
        else:
            out, s = lane(pred, qpos, qvel, qfrc, xfrc, b, w[:, None])
        x = out.pop("x")                                                        # (LANES, nv)
        solve, qacc = x[:-1].T, x[-1]
        # dynamics.step is acceleration + integrate
        new = dynamics.integrate(tree, s, qacc, jnp.zeros((), jnp.float32), jnp.float32)
        return dict(**out, solve=solve, qacc=qacc, qpos1=new.qpos, qvel1=new.qvel)

    return stages


@functools.lru_cache(maxsize=None)
def _case(setup: str, path: str):
    """(engine stages, MuJoCo C stages, the float32 state) of one (set-up, path), computed once."""
    mj = _model(setup)
    qpos, qvel, qfrc, xfrc, b = _state(mj, SEED)
    ref = _reference(mj, qpos, qvel, qfrc, xfrc, b)
    state = (qpos, qvel, qfrc, xfrc)
    if path == "fenced":   # LANES copies, real inputs
        state = tuple(np.repeat(x[None], LANES, axis=0) for x in state)
    out = _engine(mj, path)(jnp.asarray(True), *state, ref["rhs"].astype(np.float32))
    out = {k: np.asarray(v, float) for k, v in jax.device_get(out).items()}
    return out, ref, dict(qpos=qpos.astype(float), qvel=qvel.astype(float), timestep=float(mj.opt.timestep))


# Every case runs in the fast tier: with the dense solve the fenced (batched) programs compile in 1-8 s each
# (the full body's 7.6 s; 31 s for the whole file with an empty cache, measured 2026-12-17).  The unrolled
# tree L'DL they carried before took up to ~1 min each and ran in the slow tier.
CASES = pytest.mark.parametrize("setup,path", [(s, p) for s in SETUPS for p in PATHS])


def _check(name, err, tol, setup, path, scale=None):
    print(f"{setup:9s} {path:9s} {name:12s} {err:.3g} (tol {tol:.0e})")
    what = f" relative to the reference's scale {scale:.3g}" if scale is not None else ""
    assert err < tol, f"{setup}/{path}: {name} differs from MuJoCo C by {err:.3g}{what} (tolerance {tol:.0e})"


def _rel(a, b, w=None):
    """Largest |a - b| over the largest |b|, with optional per-row weights ``w``."""
    if w is not None:
        a, b = a * w.reshape(-1, *([1] * (a.ndim - 1))), b * w.reshape(-1, *([1] * (b.ndim - 1)))
    scale = float(np.max(np.abs(b)))
    assert scale > 0.0, "the reference quantity is zero: the comparison would be vacuous"
    return float(np.max(np.abs(a - b))) / scale, scale


@CASES
def test_kinematics(setup, path):
    out, ref, _ = _case(setup, path)
    for key in ("xpos", "xipos", "subtree_com"):
        _check(key, float(np.max(np.abs(out[key] - ref[key]))), POS_ATOL, setup, path)
    _check("xmat", float(np.max(np.abs(out["xmat"] - ref["xmat"]))), ROT_ATOL, setup, path)
    # the state is not the reference pose: some body is rotated away from its qpos0 orientation
    assert np.max(np.abs(ref["xmat"] - np.eye(3))) > 1e-2


@CASES
def test_com_quantities(setup, path):
    out, ref, _ = _case(setup, path)
    _check("cdof", float(np.max(np.abs(out["cdof"] - ref["cdof"]))), CDOF_ATOL, setup, path)
    for key in ("cvel", "cdof_dot"):
        err, scale = _rel(out[key], ref[key])
        _check(key, err, VEL_RTOL, setup, path, scale)


@CASES
def test_inertias(setup, path):
    """``cinert`` (each body's inertia about the subtree centre of mass) and the composite ``crb``."""
    out, ref, _ = _case(setup, path)
    for key in ("cinert", "crb"):
        per_body = np.max(np.abs(ref[key][1:]), axis=1)                 # the world body has none
        err = float(np.max(np.max(np.abs(out[key][1:] - ref[key][1:]), axis=1) / per_body))
        _check(key, err, INERTIA_RTOL, setup, path)


@CASES
def test_mass_matrix(setup, path):
    out, ref, _ = _case(setup, path)
    d = np.sqrt(np.diagonal(ref["M"]))
    err = float(np.max(np.abs(out["M"] - ref["M"]) / np.outer(d, d)))
    _check("M", err, MASS_RTOL, setup, path)
    assert np.count_nonzero(np.abs(ref["M"] - np.diag(np.diagonal(ref["M"]))) > 1e-6) > 0  # coupled dofs


@CASES
def test_factorisation_solve(setup, path):
    """``M^-1 b`` (Cholesky, batched over lanes on the fenced path) against ``mj_solveM``."""
    out, ref, _ = _case(setup, path)
    err, scale = _rel(out["solve"], ref["solve"], np.sqrt(np.diagonal(ref["M"])))
    _check("M^-1 b", err, SOLVE_RTOL, setup, path, scale)


@CASES
def test_bias_and_passive_forces(setup, path):
    out, ref, _ = _case(setup, path)
    w = 1.0 / np.sqrt(np.diagonal(ref["M"]))
    err, scale = _rel(out["qfrc_bias"], ref["qfrc_bias"], w)
    _check("qfrc_bias", err, FORCE_RTOL, setup, path, scale)
    # passive forces (zero but on the Kajzer rig's joint springs and dampers), on the bias forces' scale
    err = float(np.max(np.abs(out["qfrc_passive"] - ref["qfrc_passive"]) * w)) / scale
    _check("qfrc_passive", err, FORCE_RTOL, setup, path, scale)


@CASES
def test_qacc(setup, path):
    out, ref, _ = _case(setup, path)
    err, scale = _rel(out["qacc"], ref["qacc"], np.sqrt(np.diagonal(ref["M"])))
    _check("qacc", err, ACC_RTOL, setup, path, scale)


@CASES
def test_one_step(setup, path):
    out, ref, st = _case(setup, path)
    dv, dv_ref = out["qvel1"] - st["qvel"], ref["qvel1"] - st["qvel"]
    err, scale = _rel(dv, dv_ref, np.sqrt(np.diagonal(ref["M"])))
    _check("qvel after", err, ACC_RTOL, setup, path, scale)
    _check("qpos after", float(np.max(np.abs(out["qpos1"] - ref["qpos1"]))), QPOS_ATOL, setup, path)
    assert np.max(np.abs(ref["qpos1"] - st["qpos"])) > 10 * QPOS_ATOL   # the step moved the model
