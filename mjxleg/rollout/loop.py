"""The rig-independent rollout: the time loop, the batching over variants and the cached compile.

A rig (the human limb of ``mjxleg.rollout.step``, the EEVC legform of ``mjxleg.rigs.legform``) describes
its rollout with a :class:`Rig` of small functions of one variant; everything else is here, once:

* :func:`run_one`: one variant, ``lax.scan`` over the steps, a record kept every ``record_every`` steps;
* :func:`run_batch`: a batch, ``scan`` over time of the ``vmap``-ed step (the batch on the carry's last
  axis, each step traced inside ``dynamics.fence``);
* :func:`run`: a batch of one runs unbatched (:func:`run_one`), larger ones :func:`run_batch`;
* :func:`compiled`: :func:`run` as a ``tracecache.CachedJit`` (its traces and loads counted in
  ``tracecache.STATS``).

This module knows no rig: the rigs pass their functions in (``tests/test_layering.py``).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable

import jax
import jax.numpy as jnp

from mjxleg.physics import dynamics
from mjxleg.rollout import tracecache


@dataclasses.dataclass(frozen=True, eq=False)
class Rig:
    """One rig's rollout, as functions of one variant (unbatched).

    Attributes:
      name: the rig's name: the prefix of its trace-cache entries.
      prepare: ``x -> ctx``, one variant's inputs ``x`` (a pytree of arrays: its ``Params``, and any other
        per-variant array) to what its steps read (the variant's model, say).  Batched runs call it again
        inside each step, so it should be cheap.
      init: ``ctx -> carry``, the state at t = 0.
      make_step: ``ctx -> step``, with ``step(carry, _) -> (carry, record)`` one integration step (a
        ``lax.scan`` body; ``record`` a pytree of the channels at the start of the step, or None).
      finalize: ``carry -> metrics``, the metrics (a dict of scalars or arrays) of the final carry.
      nrec: records kept.  record_every: steps per record.  tail: steps after the last record interval
        (simulated, not recorded); ``nrec * record_every + tail`` steps in all.
      key: what the trace depends on besides the code and the argument shapes (``tracecache.CachedJit``).
      batch_axis: the axis of the batch in the carry of a batched run (:func:`run_batch`: ``vmap`` inside the
        ``scan``, -1 the last axis), or None: ``vmap`` of :func:`run_one` (the ``scan`` inside the ``vmap``).
    """

    name: str
    prepare: Callable[[Any], Any]
    init: Callable[[Any], Any]
    make_step: Callable[[Any], Callable]
    finalize: Callable[[Any], dict]
    nrec: int
    record_every: int = 1
    tail: int = 0
    key: str = ""
    batch_axis: int | None = -1


def scan(step, c0, nrec: int, record_every: int, tail: int = 0):
    """``nrec`` chunks of ``record_every`` steps of ``step`` from ``c0``, the first record of each chunk kept, then
    ``tail`` steps unrecorded (a second loop, compiled only when ``tail > 0``).

    Returns:
      (final carry, records with a leading (nrec,) axis).
    """
    def chunk(c, _):
        c, recs = jax.lax.scan(step, c, None, length=record_every)
        return c, jax.tree_util.tree_map(lambda x: x[0], recs)

    c, recs = jax.lax.scan(chunk, c0, None, length=nrec)
    if tail:
        c, _ = jax.lax.scan(step, c, None, length=tail)
    return c, recs


def run_one(rig: Rig, x, checkpoint: bool = False):
    """Full rollout of one variant: (metrics, records of (nrec, ...)).

    ``checkpoint=True`` rematerialises each step under reverse-mode differentiation, which cuts the memory
    of ``jax.grad`` through the scan; forward runs and ``jacfwd`` do not need it.
    """
    ctx = rig.prepare(x)
    c0 = rig.init(ctx)
    step = rig.make_step(ctx)
    if checkpoint:
        step = jax.checkpoint(step)
    cN, recs = scan(step, c0, rig.nrec, rig.record_every, rig.tail)
    return rig.finalize(cN), recs


def run_batch(rig: Rig, xb, checkpoint: bool = False):
    """Rollout of a batch (a leading axis on every leaf of ``xb``): ``scan`` over time of the ``vmap``-ed step.

    Equivalent to ``vmap(run_one)``, and that is what runs where ``rig.batch_axis`` is None.  Otherwise the
    ``vmap`` is inside the ``scan`` (the carry's batch on ``rig.batch_axis``), which keeps XLA's CPU loop
    well-behaved when channels are recorded.  The two differ in float32 rounding only.

    Returns:
      (metrics with a leading (nbatch,) axis, records of (nbatch, nrec, ...)).
    """
    if rig.batch_axis is None:
        return jax.vmap(lambda x: run_one(rig, x, checkpoint))(xb)

    def init(x):
        return rig.init(rig.prepare(x))

    def one(c, x):
        return rig.make_step(rig.prepare(x))(c, None)

    # The carry holds the batch on its axis ``rig.batch_axis`` (the human limb's: the last axis, no faster than the
    # leading one, docs/performance.md#measurements-behind-the-code).
    ax = rig.batch_axis
    to_ax = functools.partial(jax.tree_util.tree_map, lambda x: jnp.moveaxis(x, 0, ax))
    first = functools.partial(jax.tree_util.tree_map, lambda x: jnp.moveaxis(x, ax, 0))
    xb_ax = to_ax(xb)
    vstep = jax.vmap(one, in_axes=ax, out_axes=ax)
    if checkpoint:
        vstep = jax.checkpoint(vstep)

    def inner(c, i):
        with dynamics.fence(i >= 0):
            return vstep(c, xb_ax)

    def chunk(c, _):
        c, recs = jax.lax.scan(inner, c, jnp.arange(rig.record_every))
        return c, jax.tree_util.tree_map(lambda x: x[0], recs)

    c0 = to_ax(jax.vmap(init)(xb))
    cN, recs = jax.lax.scan(chunk, c0, None, length=rig.nrec)
    if rig.tail:   # the steps after the last record interval, unrecorded
        cN, _ = jax.lax.scan(inner, cN, jnp.arange(rig.tail))
    metrics = jax.vmap(rig.finalize)(first(cN))
    return metrics, jax.tree_util.tree_map(lambda x: jnp.moveaxis(x, ax if ax < 0 else ax + 1, 0), recs)


def run(rig: Rig, xb):
    """The batched rollout of ``xb`` (a leading axis on every leaf): :func:`run_batch`, or, for a batch of one,
    :func:`run_one` with the axis added back."""
    if jnp.shape(jax.tree_util.tree_leaves(xb)[0])[0] == 1:
        # A batch of one runs unbatched: XLA:CPU (jaxlib 0.10.2) stalls on this scan
        # when every batched dimension has size 1.
        one = jax.tree_util.tree_map(lambda x: x[0], xb)
        return jax.tree_util.tree_map(lambda x: x[None], run_one(rig, one))
    return run_batch(rig, xb)


def compiled(rig: Rig) -> tracecache.CachedJit:
    """``jit`` of :func:`run` for ``rig``.

    The result is a :class:`mjxleg.rollout.tracecache.CachedJit`: called, or ``.lower(xb).compile()``-d, as
    a ``jax.jit``; a second process loads the traced program instead of tracing it again.  Callers cache it
    per rig description, so repeated calls of the same shapes never recompile."""
    return tracecache.CachedJit(functools.partial(run, rig), key=rig.key, name=rig.name)
