"""Gradients through the full rollout against central finite differences, in float64.

Reference: central differences of the same rollout, relative step 1e-4 (``mjxleg.gradcheck``).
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

REL_TOL = 0.05      # the gradient tolerance: relative error <= 5 %
DURATION = 0.015    # s; the same check over the full 50 ms gave a max relative error of 0.24 %


def _gradcheck(*args):
    """Run ``python -m mjxleg.gradcheck ARGS`` with float64 on from the start; (result, J, J_fd, rel)."""
    env = dict(os.environ, JAX_ENABLE_X64="1")
    out = subprocess.run([sys.executable, "-m", "mjxleg.gradcheck", *args],
                         capture_output=True, text=True, env=env, timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["dtype"] == "float64"
    J, J_fd, rel = (np.array(r[k]) for k in ("J", "J_fd", "rel"))
    print(f"\njacfwd (rows {r['metrics']}, cols {r['params']}):\n{J}\ncentral FD:\n{J_fd}\nrelative error:\n{rel}")
    return r, J, J_fd, rel


def test_jacfwd_matches_central_differences_float64():
    r, J, J_fd, rel = _gradcheck("--duration", str(DURATION))
    assert np.all(np.isfinite(J))
    assert np.all(np.abs(J_fd) > 0), J_fd       # every entry is a real sensitivity
    assert rel.max() <= REL_TOL, rel


def test_kajzer_rig_gradients_match_central_differences_float64():
    """The Kajzer bending rig (40 km/h, medial side): the smooth PMCL rupture time and the trochanter
    support peak w.r.t. the rupture strain and the screw stiffness (the study's two calibrations).
    Measured: max relative error 6e-7 over 12 ms (rupture at ~8 ms with a 10 % rupture strain)."""
    r, J, J_fd, rel = _gradcheck("--rig")
    assert 0.0 < r["value"][0] < r["duration"]          # the PMCL ruptures inside the window
    assert J[0, 0] > 0                                  # a higher rupture strain ruptures later
    assert np.all(np.abs(J_fd) > 0), J_fd
    assert rel.max() <= REL_TOL, rel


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
