"""The human limb's batched rollout and its compile: ``loop.run_batch`` and ``loop.compiled`` of ``step.rig``,
one cached program per Scenario."""

from __future__ import annotations

import functools

from mjxleg.model.build import LegModel
from mjxleg.model.params import Params
from mjxleg.model.scenario import Scenario
from mjxleg.rollout import loop
from mjxleg.rollout.step import rig


def run_batch(lm: LegModel, sc: Scenario, m0, pb: Params, checkpoint: bool = False):
    """Rollout of a batch (leading axis of every ``pb`` leaf): ``scan`` over time of the ``vmap``-ed step
    (``loop.run_batch``).

    Returns:
      (metrics dict of (nbatch,) arrays, records dict of (nbatch, nrec, ...) arrays).
    """
    return loop.run_batch(rig(lm, sc, m0), pb, checkpoint)


@functools.lru_cache(maxsize=32)
def compiled_rollout(sc: Scenario):
    """``jit`` of the batched rollout for a scenario; cached, so chunks of one scenario never recompile.

    The result is a :class:`mjxleg.rollout.tracecache.CachedJit` (``loop.compiled``): called, or
    ``.lower(p).compile()``-d, as a ``jax.jit``; a second process loads the traced program instead of tracing
    it again."""
    lm = sc.model()
    return loop.compiled(rig(lm, sc))


__all__ = ["compiled_rollout", "run_batch"]
