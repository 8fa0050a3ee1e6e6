"""Injury metrics, one function each (SI units in, SI units out).

The rollout carries the streaming form of each metric in its scan state (``update_*``), so full
time histories are never needed for the summary; ``*_of_history`` are the same definitions on a
recorded history, used to check the streaming forms and for post-processing.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np


def update_peak(prev, x):
    """Running peak of ``|x|``."""
    return jnp.maximum(prev, jnp.abs(x))


def update_peak_until_rupture(prev, x, damage):
    """Running peak of ``x`` that stops growing once the ligament has ruptured.

    Seed 004 reads ligament elongation "at the time of rupture occurring or maximum value
    (ligament not rupture)".  With the smooth damage mask ``d`` in [0, 1] the peak grows by
    ``(1 - d) * max(x - prev, 0)``: the maximum while intact (d = 0), frozen after rupture (d = 1).
    Pass the damage of the *previous* step, so that the value at the rupture step itself counts
    (as ``peak_until_rupture_of_history`` does).
    """
    return prev + (1.0 - damage) * jnp.maximum(x - prev, 0.0)


def update_rupture_time(prev, peak_strain, rupture_strain, t):
    """First time ``peak_strain >= rupture_strain`` (the hard event; ``inf`` until it happens)."""
    return jnp.where((peak_strain >= rupture_strain) & jnp.isinf(prev), t, prev)


def update_soft_peak(acc, x, temperature):
    """Streaming log-sum-exp: ``temperature * acc`` after the last step is a smooth upper bound
    of ``max x`` within ``temperature * log(nstep)``, with gradients spread over near-peak steps."""
    return jnp.logaddexp(acc, x / temperature)


def acceleration(v, v_prev, dt):
    """Backward-difference acceleration (m/s^2) of a point from consecutive velocities."""
    return (v - v_prev) / dt


def knee_shear_and_bending(knee_qpos):
    """Knee shear displacement (m, tibia +x relative to the femur) and bending angle (rad, valgus +).

    ``knee_qpos`` is the 6 knee DOFs (slide x, y, z, hinge valgus, flexion, axial) of the tibia in
    the femur frame; the valgus hinge turns about +y, which moves the ankle laterally (-x).
    """
    return knee_qpos[..., 0], knee_qpos[..., 3]


def condyle_forces(pair_forces):
    """Medial and lateral condyle forces (N) from the 4 contact pairs
    (medial-plateau, lateral-plateau, medial-eminence, lateral-eminence)."""
    return jnp.stack([pair_forces[..., 0] + pair_forces[..., 2], pair_forces[..., 1] + pair_forces[..., 3]], -1)


def strain_at_rupture_or_max(l_init, elongation_peak, rest_length):
    """Strain reported with the elongation: ``(l_init + elongation_peak) / l0 - 1``."""
    return (l_init + elongation_peak) / rest_length - 1.0


# ---- the same definitions on recorded histories (numpy) --------------------------------------
def peak_until_rupture_of_history(x: np.ndarray, ruptured: np.ndarray) -> float:
    """Max of ``x`` up to and including the first step where ``ruptured`` is true (or overall)."""
    x = np.asarray(x, dtype=float)
    idx = np.flatnonzero(np.asarray(ruptured))
    end = idx[0] + 1 if idx.size else len(x)
    return float(np.max(x[:end]))


def rupture_time_of_history(t: np.ndarray, strain: np.ndarray, rupture_strain: float) -> float:
    """First time the strain reaches ``rupture_strain``; ``inf`` if never."""
    idx = np.flatnonzero(np.maximum.accumulate(np.asarray(strain)) >= rupture_strain)
    return float(np.asarray(t)[idx[0]]) if idx.size else float("inf")
