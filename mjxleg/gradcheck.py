"""Gradient check: ``jax.jacfwd`` (and ``jax.grad``) through the full rollout against central finite differences.

Run it in a process where float64 is on from the start (toggling x64 inside a process that has
already run float32 JAX code is not supported by JAX)::

    JAX_ENABLE_X64=1 python -m mjxleg.gradcheck --duration 0.05
    JAX_ENABLE_X64=1 python -m mjxleg.gradcheck --rig          # the Kajzer bending rig
    JAX_ENABLE_X64=1 python -m mjxleg.gradcheck --fracture     # through a fracturing rollout
    JAX_ENABLE_X64=1 python -m mjxleg.gradcheck --reverse      # reverse mode: run_one and checkpointed run_batch

It prints a JSON object with the derivatives, the finite differences and the relative errors.
"""

from __future__ import annotations

import argparse
import json
import sys

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg.constants import AnthropometryName
from mjxleg.model.vocabulary import Fracture, Setup, Side
from mjxleg.rollout import tracecache

METRICS = ("soft_femur_up_moment", "soft_amcl_elongation")
PARAMS = ("butt_mass", "lig_stiffness_scale")


def _jacobian_check(sc, base, params, metrics, x0, rel_step) -> dict:
    """jacfwd and central differences of ``metrics`` w.r.t. ``params`` at ``x0`` for one rollout."""
    from mjxleg import rollout

    lm = sc.model()
    m0 = rollout.base_model(lm, sc)

    def f(x):
        p = base.replace(**{name: x[i] for i, name in enumerate(params)})
        met, _ = rollout.run_one(lm, sc, m0, p)
        return jnp.stack([met[k] for k in metrics])

    x = jnp.asarray(x0, dtype=float)
    basis = jnp.eye(len(x0), dtype=x.dtype)

    @tracecache.jit
    def value_and_jacfwd(x):
        # jax.jacfwd's own construction (vmap of jvp over the unit tangents), keeping the primal: the central
        # differences below reuse this one program's value, so a check compiles one float64 program, not two
        y, jt = jax.vmap(lambda t: jax.jvp(f, (x,), (t,)), out_axes=(None, 0))(basis)
        return y, jt.T

    y0, J = value_and_jacfwd(x)
    J = np.asarray(J)
    J_fd = np.zeros_like(J)
    for j in range(len(x0)):
        h = rel_step * float(x[j])
        e = jnp.zeros(len(x0), x.dtype).at[j].set(h)
        J_fd[:, j] = (np.asarray(value_and_jacfwd(x + e)[0]) - np.asarray(value_and_jacfwd(x - e)[0])) / (2 * h)
    rel = np.abs(J - J_fd) / np.abs(J_fd)
    return {"dtype": str(y0.dtype), "duration": sc.duration, "metrics": tuple(metrics), "params": tuple(params),
            "x0": [float(v) for v in x0], "value": np.asarray(y0).tolist(),
            "J": J.tolist(), "J_fd": J_fd.tolist(), "rel": rel.tolist()}


def _one_record(sc_kw: dict):
    import mjxleg

    sc = mjxleg.Scenario(**sc_kw, record_every=1)
    return mjxleg.Scenario(**sc_kw, record_every=sc.nstep)


def check(duration: float = 0.015, x0=(2.0, 1.0), rel_step: float = 1e-4, damage_width: float = 0.02,
          anthropometry: str = AnthropometryName.US50M) -> dict:
    """Jacobian of the smooth peaks ``METRICS`` w.r.t. ``PARAMS`` by jacfwd and by central differences.

    Args:
      duration: simulated time (s).  x0: the point (kg, -).  rel_step: FD step relative to x0.
      damage_width: rupture-mask temperature (the wide value calibration starts from).

    Returns:
      dict with dtype, J (jacfwd), J_fd (central differences) and rel (elementwise |J - J_fd| / |J_fd|).
    """
    import mjxleg

    sc = _one_record(dict(anthropometry=anthropometry, duration=duration))
    base = jax.tree_util.tree_map(jnp.asarray, mjxleg.default_params()).replace(damage_width=damage_width)
    return _jacobian_check(sc, base, PARAMS, METRICS, x0, rel_step)


REVERSE_METRIC = "soft_femur_up_moment"


def check_reverse(duration: float = 0.015, x0=(2.0, 1.0), x1=(3.0, 0.9), rel_step: float = 1e-4,
                  damage_width: float = 0.02, anthropometry: str = AnthropometryName.US50M, forward: bool = True,
                  batch: bool = True) -> dict:
    """Reverse mode: ``jax.grad`` of the smooth femur-up moment peak (N m) w.r.t. ``PARAMS`` against central FD.

    (a) One rollout, ``rollout.run_one`` (no checkpointing) at ``x0``: the scalar is the peak
    ``REVERSE_METRIC`` of that variant; its gradient is also taken by ``jax.jacfwd`` of the same
    function, so that forward and reverse mode can be compared at one point.

    (b) A batch of two variants, ``rollout.run_batch(..., checkpoint=True)``, variant 0 at ``x0`` and
    variant 1 at ``x1``: the scalar is the sum over the batch of the peak, differentiated w.r.t. each
    variant's own parameters (a (2, len(PARAMS)) gradient).  The variants are independent, so row
    ``b`` is the gradient of variant ``b``'s peak; row 0 is the gradient of (a), and a second point
    distinct from ``x0`` makes an exchange of the batch lanes visible.

    The finite differences use the value of the same compiled ``value_and_grad`` program at the
    perturbed points (one program per case, not two).

    Args:
      duration: simulated time (s).  x0, x1: the points (kg, -).  rel_step: FD step relative to the
        perturbed coordinate.  damage_width: rupture-mask temperature.  forward: also take ``jax.jacfwd``
        at ``x0`` (one more compile; ``--no-forward`` leaves it out).  batch: also check (b) (the
        checkpointed batch gradient, the longest compile of the checks: ~5 min on 2 busy cores;
        ``--no-batch`` leaves it out, and the ``_batch`` entries are then None).

    Returns:
      dict with dtype, metric, params, x0, xb (the batch points), and for (a) value (N m), grad
      (jax.grad), grad_fwd (jax.jacfwd), fd (central differences), rel (|grad - fd| / |fd|) and
      rel_fwd (|grad - grad_fwd| / |grad_fwd|); for (b) the same with the suffix ``_batch``
      (value_batch: the peak of each variant; rel_fwd_batch compares row 0 with grad_fwd).  Without
      ``forward``, grad_fwd, rel_fwd and rel_fwd_batch are None.
    """
    import mjxleg
    from mjxleg import rollout
    from mjxleg.model.params import broadcast

    sc = _one_record(dict(anthropometry=anthropometry, duration=duration))
    lm = sc.model()
    m0 = rollout.base_model(lm, sc)
    base = jax.tree_util.tree_map(jnp.asarray, mjxleg.default_params()).replace(damage_width=damage_width)
    nb = 2
    base_b = broadcast(base, nb)

    def f_one(x):
        p = base.replace(**{name: x[i] for i, name in enumerate(PARAMS)})
        met, _ = rollout.run_one(lm, sc, m0, p)
        return met[REVERSE_METRIC]

    def f_batch(xb):   # xb: (nb, len(PARAMS)); returns (sum over the batch, per-variant peaks)
        pb = base_b.replace(**{name: xb[:, i] for i, name in enumerate(PARAMS)})
        met, _ = rollout.run_batch(lm, sc, m0, pb, checkpoint=True)
        return jnp.sum(met[REVERSE_METRIC]), met[REVERSE_METRIC]

    def central(fv, x):
        """Central differences of the scalar ``fv(x)`` w.r.t. every element of ``x``."""
        fd = np.zeros(x.shape)
        for j in np.ndindex(x.shape):
            h = rel_step * float(x[j])
            fd[j] = (float(fv(x.at[j].add(h))) - float(fv(x.at[j].add(-h)))) / (2 * h)
        return fd

    x = jnp.asarray(x0, dtype=float)
    vg_one = tracecache.jit(jax.value_and_grad(f_one))
    y0, g = vg_one(x)
    g = np.asarray(g)
    g_fwd = np.asarray(tracecache.jit(jax.jacfwd(f_one))(x)) if forward else None
    fd = central(lambda v: vg_one(v)[0], x)

    def rel(a, b):
        return (np.abs(a - b) / np.abs(b)).tolist()

    out = {"dtype": str(y0.dtype), "duration": sc.duration, "metric": REVERSE_METRIC, "params": tuple(PARAMS),
           "x0": [float(v) for v in x0], "value": float(y0), "grad": g.tolist(),
           "grad_fwd": None if g_fwd is None else g_fwd.tolist(), "fd": fd.tolist(), "rel": rel(g, fd),
           "rel_fwd": None if g_fwd is None else rel(g, g_fwd)}
    out.update(xb=None, value_batch=None, grad_batch=None, fd_batch=None, rel_batch=None, rel_fwd_batch=None)
    if not batch:
        return out
    xb = jnp.asarray([x0, x1], dtype=float)
    vg_batch = tracecache.jit(jax.value_and_grad(f_batch, has_aux=True))
    (_, yb), gb = vg_batch(xb)
    gb = np.asarray(gb)
    fd_b = central(lambda v: vg_batch(v)[0][0], xb)

    out.update(xb=np.asarray(xb).tolist(), value_batch=np.asarray(yb).tolist(), grad_batch=gb.tolist(),
               fd_batch=fd_b.tolist(), rel_batch=rel(gb, fd_b),
               rel_fwd_batch=None if g_fwd is None else rel(gb[0], g_fwd))
    return out


RIG_METRICS = ("soft_pmcl_rupture_time", "support_force")
RIG_PARAMS = ("lig_rupture_strain", "support_stiffness")


def check_kajzer(duration: float = 0.012, x0=(0.10, 3.78e4), rel_step: float = 1e-4,
                 damage_width: float = 0.02) -> dict:
    """The same check on the Kajzer bending rig at 40 km/h, medial impact (``mjxleg.rigs.kajzer``): the smooth
    PMCL rupture time and the trochanter support peak w.r.t. the rupture strain and the screw stiffness,
    the two quantities the study ``kajzer`` calibrates."""
    from mjxleg.rigs import kajzer

    sc = _one_record(dict(setup=Setup.KAJZER, impact_side=Side.MEDIAL, duration=duration))
    base = jax.tree_util.tree_map(jnp.asarray, kajzer.rig_params("bending", 40.0)).replace(damage_width=damage_width)
    return _jacobian_check(sc, base, RIG_PARAMS, RIG_METRICS, x0, rel_step)


FRACTURE_METRICS = ("soft_tibia_up_moment", "tibia_min_alpha")
FRACTURE_PARAMS = ("tibia_fracture_force_instant", "fracture_decay_time")


def check_fracture(duration: float = 0.010, x0=(6000.0, 8e-3), rel_step: float = 1e-4, width: float = 5e-4) -> dict:
    """The same check through a fracturing rollout (seed 000 force-duration criterion, ``mjxleg.physics.fracture``):
    the isolated cn50m limb against Shape 1 at 40 km/h with a tibia floor force of 2 kN, so that the
    tibia fractures at about 5 ms; the smooth tibia-up moment peak and the smallest tibia alpha w.r.t.
    the force that breaks at once and the decay time Delta T.  ``width`` is the initiation-mask
    temperature (a wide one, as calibration starts from)."""
    import mjxleg

    # on the assumed set: the 2 kN floor was chosen against its ~3.6 kN section loads (the calibrated
    # front-end loads the tibia less; the check is of the gradients, not of the calibration)
    sc = _one_record(dict(anthropometry=AnthropometryName.CN50M, duration=duration, fracture=Fracture.FORCE_DURATION,
                          param_set="assumed"))
    base = jax.tree_util.tree_map(jnp.asarray, mjxleg.default_params(param_set="assumed")).replace(
        butt_mass=2.0, tibia_fracture_force=2000.0, fracture_width=width)
    return _jacobian_check(sc, base, FRACTURE_PARAMS, FRACTURE_METRICS, x0, rel_step)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjxleg.gradcheck")
    ap.add_argument("--duration", type=float, default=None, help="simulated time, s (default 0.015; rig 0.012)")
    what = ap.add_mutually_exclusive_group()
    what.add_argument("--rig", action="store_true", help="check the Kajzer bending rig (check_kajzer) instead")
    what.add_argument("--fracture", action="store_true", help="check a fracturing rollout (check_fracture) instead")
    what.add_argument("--reverse", action="store_true",
                      help="check reverse mode, jax.grad through run_one and checkpointed run_batch (check_reverse)")
    ap.add_argument("--no-forward", action="store_true",
                    help="with --reverse: leave out the comparison with jax.jacfwd (one compile less)")
    ap.add_argument("--no-batch", action="store_true",
                    help="with --reverse: leave out the checkpointed run_batch gradient (the longest compile)")
    args = ap.parse_args(argv)
    fn = (check_kajzer if args.rig else check_fracture if args.fracture
          else check_reverse if args.reverse else check)
    kw = {} if args.duration is None else {"duration": args.duration}
    if args.reverse and args.no_forward:
        kw["forward"] = False
    if args.reverse and args.no_batch:
        kw["batch"] = False
    print(json.dumps(fn(**kw)))
    return 0


if __name__ == "__main__":
    from mjxleg.entry import setup_process

    setup_process()   # an entry point: the same caches as the mjxleg command
    sys.exit(main())
