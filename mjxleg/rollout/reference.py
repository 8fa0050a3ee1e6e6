"""MuJoCo C reference rollouts, with the custom forces of our rollout.

Used by the tests (our rollout, either engine, against MuJoCo C) and for quick single-variant debugging.
:func:`run_c` is the loop every rig shares: each step is ``mj_step1`` -> the rig's force laws (the very JAX
functions its rollout uses, jitted, fed from ``MjData``) -> ``mj_step2``, which is the order of the rollout's
step (``rollout.step.mjx_step`` and the default engine's ``physics.dynamics``).  :func:`simulate_c` is the human limb's.
"""

from __future__ import annotations

import copy

import jax
import mujoco
import numpy as np

from mjxleg.model.build import buttock_inertia
from mjxleg.model.params import Params
from mjxleg.model.scenario import Scenario
from mjxleg.physics import loads
from mjxleg.rollout import loop, step


def run_c(rig: loop.Rig, x, mj: mujoco.MjModel, d: mujoco.MjData, start, forces, advance, record,
          nstep: int) -> dict:
    """One variant of ``rig`` stepped ``nstep`` times in MuJoCo C with the rig's custom forces.

    Args:
      rig: the rig (``loop.Rig``); its ``init(prepare(x))`` (jitted) gives the state at t = 0.
      x: the variant's inputs (unbatched).  mj, d: the MuJoCo model and data of the variant.
      start: ``carry -> (qpos, qvel, state)``: from the rig's carry at t = 0, the MuJoCo state and the
        rig's carried force-law state (a pytree).
      forces: ``(kin, state) -> (qfrc_applied, xfrc_applied, aux)``, the rig's force laws (jitted here).
      advance: ``(state, aux, t0) -> state``, the state after a step that started at ``t0`` (jitted here).
      record: ``(d, aux) -> dict`` of numpy arrays, the channels of a step, read after ``mj_step1``.
      nstep: steps to run.

    Returns:
      dict of the ``record`` channels stacked over the steps, (nstep, ...).
    """
    c0 = jax.jit(lambda x_: rig.init(rig.prepare(x_)))(x)
    qpos, qvel, state = start(c0)
    d.qpos[:] = np.asarray(qpos)
    d.qvel[:] = np.asarray(qvel)
    forces, advance = jax.jit(forces), jax.jit(advance)
    rows = []
    for _ in range(nstep):
        t0 = d.time
        mujoco.mj_step1(mj, d)
        qfrc, xfrc, aux = forces(loads.kin_from_mujoco(d), state)
        rows.append(record(d, aux))
        d.qfrc_applied[:] = np.asarray(qfrc)
        d.xfrc_applied[:] = np.asarray(xfrc)
        mujoco.mj_step2(mj, d)
        state = advance(state, aux, t0)
    return {k: np.asarray([r[k] for r in rows]) for k in rows[0]} if rows else {}


def simulate_c(sc: Scenario, p: Params, nstep: int | None = None):
    """Run one variant of the human limb in MuJoCo C.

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

    def record(d_, aux):
        return dict(time=d_.time, qpos=d_.qpos.copy(), qvel=d_.qvel.copy(), part_force=np.asarray(aux["part_force"]),
                    lig_force=np.asarray(aux["lig_force"]), ten_length=d_.ten_length[lm.lig_tendon].copy(),
                    lig_length=np.asarray(aux["lig_length"]))

    return run_c(step.rig(lm, sc), p, mj, d, lambda c: (c.d.qpos, c.d.qvel, c.fs),
                 lambda k, fs: loads.custom_forces(lm, sc, p, k, fs),
                 lambda fs, aux, t0: step.next_force_state(sc, p, fs, aux, t0), record,
                 sc.nstep if nstep is None else nstep)
