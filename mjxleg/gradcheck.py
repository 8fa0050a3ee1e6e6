"""Gradient check: ``jax.jacfwd`` through the full rollout against central finite differences.

Run it in a process where float64 is on from the start (toggling x64 inside a process that has
already run float32 JAX code is not supported by JAX)::

    JAX_ENABLE_X64=1 python -m mjxleg.gradcheck --duration 0.05

It prints a JSON object with the Jacobian, the finite differences and the relative errors.
"""

from __future__ import annotations

import argparse
import json
import sys

import jax
import jax.numpy as jnp
import numpy as np

METRICS = ("soft_femur_up_moment", "soft_amcl_elongation")
PARAMS = ("butt_mass", "lig_stiffness_scale")


def check(duration: float = 0.015, x0=(2.0, 1.0), rel_step: float = 1e-4, damage_width: float = 0.02,
          anthropometry: str = "us50m") -> dict:
    """Jacobian of the smooth peaks ``METRICS`` w.r.t. ``PARAMS`` by jacfwd and by central differences.

    Args:
      duration: simulated time (s).  x0: the point (kg, -).  rel_step: FD step relative to x0.
      damage_width: rupture-mask temperature (the wide value calibration starts from).

    Returns:
      dict with dtype, J (jacfwd), J_fd (central differences) and rel (elementwise |J - J_fd| / |J_fd|).
    """
    from mujoco import mjx

    import mjxleg
    from mjxleg import rollout

    sc = mjxleg.Scenario(anthropometry=anthropometry, duration=duration, record_every=1)
    sc = mjxleg.Scenario(anthropometry=anthropometry, duration=duration, record_every=sc.nstep)
    lm = sc.model()
    m0 = mjx.put_model(lm.mj, impl="jax")
    base = jax.tree_util.tree_map(jnp.asarray, mjxleg.default_params()).replace(damage_width=damage_width)

    def f(x):
        p = base.replace(**{PARAMS[0]: x[0], PARAMS[1]: x[1]})
        met, _ = rollout.run_one(lm, sc, m0, p)
        return jnp.stack([met[k] for k in METRICS])

    x = jnp.asarray(x0, dtype=float)
    fj = jax.jit(f)
    y0 = fj(x)
    J = np.asarray(jax.jit(jax.jacfwd(f))(x))
    J_fd = np.zeros_like(J)
    for j in range(len(x0)):
        h = rel_step * float(x[j])
        e = jnp.zeros(len(x0), x.dtype).at[j].set(h)
        J_fd[:, j] = (np.asarray(fj(x + e)) - np.asarray(fj(x - e))) / (2 * h)
    rel = np.abs(J - J_fd) / np.abs(J_fd)
    return {"dtype": str(y0.dtype), "duration": duration, "metrics": METRICS, "params": PARAMS,
            "J": J.tolist(), "J_fd": J_fd.tolist(), "rel": rel.tolist()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjxleg.gradcheck")
    ap.add_argument("--duration", type=float, default=0.015)
    args = ap.parse_args(argv)
    print(json.dumps(check(duration=args.duration)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
