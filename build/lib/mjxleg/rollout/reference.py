"""MuJoCo C reference rollout of the same model with the same custom forces.

Used by the tests (MJX against MuJoCo C) and for quick single-variant debugging.  Each step
is ``mj_step1`` -> ``custom_forces`` (the very function the MJX rollout uses, jitted, fed
from ``MjData``) -> ``mj_step2``, which is the order of ``rollout.physics_step``.
"""

from __future__ import annotations

import copy

import jax
import mujoco
import numpy as np
from mujoco import mjx

from mjxleg import rollout
from mjxleg.model.build import buttock_inertia
from mjxleg.model.params import Params
from mjxleg.model.scenario import Scenario
from mjxleg.physics import loads


def simulate_c(sc: Scenario, p: Params, nstep: int | None = None):
    """Run one variant in MuJoCo C.

    Args:
      sc: scenario.  p: unbatched params.  nstep: steps to run (default ``sc.nstep``).

    Returns:
      dict of histories at the start of each step: ``time`` (n,), ``qpos`` (n, nq),
      ``qvel`` (n, nv), ``part_force`` (n, 3), ``lig_force`` (n, nlig),
      ``ten_length`` (n, nlig) (MuJoCo's own tendon lengths) and ``lig_length`` (n, nlig).
    """
    lm = sc.model()
    mj = copy.copy(lm.mj)
    if lm.buttock_body >= 0:
        mj.body_mass[lm.buttock_body] = float(p.butt_mass)
        ib = buttock_inertia(float(p.butt_mass))
        mj.body_inertia[lm.buttock_body] = [ib, ib, ib]
    d = mujoco.MjData(mj)
    mujoco.mj_setConst(mj, d)

    m0 = mjx.put_model(lm.mj, impl="jax")
    c0 = jax.jit(lambda pp: rollout.initial_carry(lm, sc, rollout.variant_model(lm, m0, pp), pp))(p)
    d.qpos[:] = np.asarray(c0.d.qpos)
    d.qvel[:] = np.asarray(c0.d.qvel)
    fs = c0.fs
    forces = jax.jit(lambda k, fs_: loads.custom_forces(lm, sc, p, k, fs_))
    advance = jax.jit(lambda fs_, aux_, t0: rollout.next_force_state(sc, p, fs_, aux_, t0))
    n = sc.nstep if nstep is None else nstep
    out = {k: [] for k in ("time", "qpos", "qvel", "part_force", "lig_force", "ten_length", "lig_length")}
    for _ in range(n):
        t0 = d.time
        mujoco.mj_step1(mj, d)
        k = loads.kin_from_mujoco(d)
        qfrc, xfrc, aux = forces(k, fs)
        out["time"].append(d.time)
        out["qpos"].append(d.qpos.copy())
        out["qvel"].append(d.qvel.copy())
        out["part_force"].append(np.asarray(aux["part_force"]))
        out["lig_force"].append(np.asarray(aux["lig_force"]))
        out["lig_length"].append(np.asarray(aux["lig_length"]))
        out["ten_length"].append(d.ten_length[lm.lig_tendon].copy())
        d.qfrc_applied[:] = np.asarray(qfrc)
        d.xfrc_applied[:] = np.asarray(xfrc)
        mujoco.mj_step2(mj, d)
        fs = advance(fs, aux, t0)
    return {k: np.asarray(v) for k, v in out.items()}

