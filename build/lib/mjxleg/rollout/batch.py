"""Batching and compile: ``scan`` over time of the ``vmap``-ed step, one cached program per Scenario."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
from mujoco import mjx

from mjxleg.model.build import LegModel
from mjxleg.model.params import Params
from mjxleg.model.scenario import Scenario
from mjxleg.physics import dynamics
from mjxleg.rollout import tracecache
from mjxleg.rollout.step import finalize, initial_carry, make_step, run_one, variant_model

TRACE_COUNT = {"rollout": 0}  # incremented each time a rollout is traced (recompile guard in tests)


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

    The result is a :class:`mjxleg.rollout.tracecache.CachedJit`: called, or ``.lower(p).compile()``-d, as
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

    # the traced program persists across processes (warm start without tracing: mjxleg.rollout.tracecache)
    return tracecache.CachedJit(batched, key=f"{sc!r}\n{lm.xml}", name="rollout")
