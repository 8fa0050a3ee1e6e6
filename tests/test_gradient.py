"""Gradients through the full rollout against central finite differences, in float64.

Reference: central differences of the same rollout, relative step 1e-4 (``mjxleg.gradcheck``).
Forward mode (``jax.jacfwd``) and reverse mode (``jax.grad`` through ``run_one``; the checkpointed
``run_batch`` is left to ``python -m mjxleg.gradcheck --reverse``); all in the slow tier (each float64
program compiles for 1-3 min).
The metrics are the smooth (log-sum-exp) peaks of the femur-up moment and of the MCL elongation;
the parameters are the buttock mass and the ligament stiffness scale.  ``damage_width`` 0.02 is
the wide rupture temperature calibration starts from.  float64 must be on from the start of a
process, so the check runs in a subprocess with ``JAX_ENABLE_X64=1``.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

REL_TOL = 0.05      # the gradient tolerance: relative error <= 5 %
DURATION = 0.025    # s; over 15 ms the femur-up peak's elasticity w.r.t. the ligament stiffness scale fell to
                    # 0.007 on the vivaplus knee (its MCL takes load later); the full 50 ms gave 0.24 % before
MIN_ELASTICITY = 0.01   # |d ln(peak) / d ln(param)| floor: each peak really depends on each parameter
REVERSE_TIMEOUT = 1200.0    # s; the run_one check alone, nearly all compiling


def _run_gradcheck(*args, timeout: float = 1200.0) -> dict:
    """Run ``python -m mjxleg.gradcheck ARGS`` with float64 on from the start; the JSON result.
    ``timeout``: s."""
    env = dict(os.environ, JAX_ENABLE_X64="1")
    out = subprocess.run([sys.executable, "-m", "mjxleg.gradcheck", *args],
                         capture_output=True, text=True, env=env, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["dtype"] == "float64"
    return r


def _gradcheck(*args):
    """Run ``python -m mjxleg.gradcheck ARGS`` (a Jacobian check); (result, J, J_fd, rel)."""
    r = _run_gradcheck(*args)
    J, J_fd, rel = (np.array(r[k]) for k in ("J", "J_fd", "rel"))
    print(f"\njacfwd (rows {r['metrics']}, cols {r['params']}):\n{J}\ncentral FD:\n{J_fd}\nrelative error:\n{rel}")
    return r, J, J_fd, rel


@pytest.mark.slow
def test_jacfwd_matches_central_differences_float64():
    r, J, J_fd, rel = _gradcheck("--duration", str(DURATION))
    assert np.all(np.isfinite(J))
    assert np.all(np.abs(J_fd) > 0), J_fd       # every entry is a real sensitivity
    assert rel.max() <= REL_TOL, rel


@pytest.mark.slow
def test_kajzer_rig_gradients_match_central_differences_float64():
    """The Kajzer bending rig (40 km/h, medial side): the smooth PMCL rupture time and the trochanter
    support peak w.r.t. the rupture strain and the screw stiffness (the study's two calibrations).
    Measured: max relative error 6e-7 over 12 ms (rupture at ~8 ms with a 10 % rupture strain)."""
    r, J, J_fd, rel = _gradcheck("--rig")
    assert 0.0 < r["value"][0] < r["duration"]          # the PMCL ruptures inside the window
    assert J[0, 0] > 0                                  # a higher rupture strain ruptures later
    assert np.all(np.abs(J_fd) > 0), J_fd
    assert rel.max() <= REL_TOL, rel


@pytest.mark.slow
def test_fracturing_rollout_gradients_match_central_differences_float64():
    """Through a fracturing rollout (seed 000 force-duration criterion, tibia floor 2 kN so the tibia
    breaks at ~5 ms of a 10 ms impact): the smooth tibia-up moment peak and the smallest tibia alpha
    w.r.t. the force that breaks at once and the decay time Delta T, initiation-mask width 0.5 ms."""
    r, J, J_fd, rel = _gradcheck("--fracture")
    assert np.all(np.isfinite(J))
    assert 0.0 <= r["value"][1] < 1.0                   # the tibia did fracture (alpha fell)
    assert J[1, 1] > 0                                  # a slower decay leaves more stiffness
    assert np.all(np.abs(J_fd) > 0), J_fd
    assert rel.max() <= REL_TOL, rel



@pytest.mark.slow
def test_reverse_mode_matches_central_differences_float64():
    """``jax.grad`` of the smooth femur-up moment peak w.r.t. the buttock mass and the ligament
    stiffness scale through ``run_one`` at (2 kg, 1), against central differences of the same scalar.
    Measured over 25 ms (``DURATION``); over 15 ms on seed 002's knee: max relative error 7e-9, elasticities 0.02-0.13.

    Left to the command (``python -m mjxleg.gradcheck --reverse``; here ``--no-forward --no-batch``),
    to keep the slow tier inside CI's time: the comparison with ``jax.jacfwd`` (2e-14), and
    ``jax.grad`` through ``run_batch(checkpoint=True)`` on two variants (7e-9 against central
    differences, its variant 0 checked against this point's gradient to 1e-5), whose checkpointed batch
    gradient alone takes ~5 min to compile on 2 busy cores."""
    r = _run_gradcheck("--reverse", "--no-forward", "--no-batch", "--duration", str(DURATION),
                       timeout=REVERSE_TIMEOUT)
    g, fd = (np.array(r[k]) for k in ("grad", "fd"))
    print(f"\n{r['metric']} w.r.t. {r['params']}\nrun_one at {r['x0']}: value {r['value']} N m\n"
          f"  grad {g}\n  FD {fd}\n  rel {r['rel']}")
    assert r["grad_fwd"] is None and r["grad_batch"] is None      # --no-forward, --no-batch took neither
    assert np.all(np.isfinite(g))
    # well away from zero: the peak's elasticity w.r.t. each parameter exceeds MIN_ELASTICITY
    assert np.all(np.abs(fd * np.array(r["x0"]) / r["value"]) > MIN_ELASTICITY), fd
    assert max(r["rel"]) <= REL_TOL, r["rel"]                    # against central differences
