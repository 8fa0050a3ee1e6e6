"""Gradients through the full rollout against central finite differences, in float64.

Reference: central differences of the same rollout, step ``H`` (relative).  The metrics are the
smooth (log-sum-exp) peaks of the femur-up moment and of the MCL elongation; the parameters are
the buttock mass and the ligament stiffness scale.  ``damage_width`` 0.02 is the wide rupture
temperature calibration starts from, so the MCL ruptures smoothly inside the window.
"""

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

import mjxleg
from mjxleg import rollout

REL_TOL = 0.05      # issue 2: relative error <= 5 %
H = 1e-4            # relative finite-difference step
SC = mjxleg.Scenario(anthropometry="us50m", duration=0.015, record_every=15)
METRICS = ("soft_femur_up_moment", "soft_amcl_elongation")


def test_jacfwd_matches_central_differences_float64():
    with jax.enable_x64(True):
        lm = SC.model()
        m0 = mjx.put_model(lm.mj, impl="jax")
        base = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), mjxleg.default_params())
        base = base.replace(butt_mass=2.0, damage_width=0.02)

        def f(x):
            p = base.replace(butt_mass=x[0], lig_stiffness_scale=x[1])
            met, _ = rollout.run_one(lm, SC, m0, p)
            return jnp.stack([met[k] for k in METRICS])

        x0 = jnp.array([2.0, 1.0], jnp.float64)
        fj = jax.jit(f)
        y0 = fj(x0)
        assert y0.dtype == jnp.float64
        J = np.asarray(jax.jit(jax.jacfwd(f))(x0))
        assert np.all(np.isfinite(J))
        J_fd = np.zeros_like(J)
        for j in range(2):
            h = H * float(x0[j])
            e = jnp.zeros(2, jnp.float64).at[j].set(h)
            J_fd[:, j] = (np.asarray(fj(x0 + e)) - np.asarray(fj(x0 - e))) / (2 * h)
    assert np.all(np.abs(J_fd) > 0), J_fd       # every entry is a real sensitivity
    rel = np.abs(J - J_fd) / np.abs(J_fd)        # elementwise
    print(f"\njacfwd (rows {METRICS}, cols butt_mass, lig_stiffness_scale):\n{J}\ncentral FD:\n{J_fd}\n"
          f"relative error:\n{rel}")
    assert rel.max() <= REL_TOL, f"jacfwd\n{J}\nfinite differences\n{J_fd}\nrelative error\n{rel}"
