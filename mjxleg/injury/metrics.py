"""Injury metrics, one function each (SI units in, SI units out).

The rollout carries the streaming form of each metric in its scan state (``update_*``), so full
time histories are never needed for the summary; ``*_of_history`` are the same definitions on a
recorded history, used to check the streaming forms and for post-processing.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg.errors import ParamError, check_range


def update_peak(prev, x):
    """Running peak of ``|x|``."""
    return jnp.maximum(prev, jnp.abs(x))


def update_peak_until_rupture(gated, running_max, x, damage_before, damage_after):
    """Running peak of ``x`` that stops growing once the ligament has ruptured: ``(gated, running_max)``.

    Seed 004 reads ligament elongation "at the time of rupture occurring or maximum value
    (ligament not rupture)".  With the smooth damage mask ``d`` in [0, 1] this is the Stieltjes sum
    ``integral (1 - d) dM`` over the rise of the true running maximum ``M`` of ``x``: each step adds
    ``(1 - d) * (M_new - M_old)`` with ``d`` the mean of the damage before and after the step (the trapezoid
    rule).  It is the maximum while intact (d = 0), frozen after rupture (d = 1), the elongation at the
    threshold when a sigmoid mask is crossed, and a rupture step with a sharp mask counts half its rise (the
    rupture lies within the step; ``peak_until_rupture_of_history`` does the same).

    The form before issue 35's second pass added ``(1 - d_before) * max(x - gated, 0)``, the rise measured from
    the lagging gated value rather than from the running maximum: as the step shrinks it keeps tracking ``x``
    deeper into the mask, so it grew like ``w log(1 / dt)`` (the study's MCL at rupture: 19.77, 19.78, 19.93,
    20.13 mm at 150, 100, 25 and 6.25 us, where the threshold is 19.54 mm).  This form converges at second order
    (``tests/test_metrics.py``).

    Args:
      gated: the peak so far; ``running_max``: the maximum of ``x`` so far (both start at the initial value).
      x: this step's value; ``damage_before``/``damage_after``: the mask before and after this step.
    """
    new_max = jnp.maximum(running_max, x)
    keep = 1.0 - 0.5 * (damage_before + damage_after)
    return gated + keep * (new_max - running_max), new_max


def update_rupture_time(prev, peak_strain, rupture_strain, t):
    """First time ``peak_strain >= rupture_strain`` (the hard event; ``inf`` until it happens)."""
    return jnp.where((peak_strain >= rupture_strain) & jnp.isinf(prev), t, prev)


def update_soft_rupture_time(acc, damage, dt):
    """Smooth rupture time: the time integral of the intact fraction, ``sum dt (1 - damage)``.

    With the sharp (reporting) rupture mask it equals ``min(t_rupture, duration)`` to within the
    step; with a wide mask it is a differentiable function of the rupture strain and of every
    parameter that moves the strain history, so ``mjxleg.calibrate`` can fit a rupture time.
    """
    return acc + dt * (1.0 - damage)


def update_soft_peak(acc, x, temperature):
    """Streaming log-sum-exp: ``temperature * acc`` after the last step is a smooth upper bound
    of ``max x`` within ``temperature * log(nstep)``, with gradients spread over near-peak steps."""
    return jnp.logaddexp(acc, x / temperature)


LIG_STRAIN_MIN = -1.0  # definition: strain = l / l0 - 1 >= -1 because a length l is >= 0


def ligament_ais(strain):
    """AIS of a ligament from its peak strain (fraction), seed 000 Table 1 (after Butler et al. 1986).

    ``strain < 12 %``: 1 (the table's "0-1"); ``12 % <= strain <= 15 %``: 2; ``15 % < strain < 20 %``:
    3 (the table's "3-"); ``strain >= 20 %``: 3.  A negative strain is a slack ligament (shorter than its
    rest length, as ``strain_at_rupture_or_max`` reports one that was never stretched taut): AIS 1.

    Args:
      strain: peak strain (1), a number or array, finite and ``>= LIG_STRAIN_MIN`` (-1: zero length).

    Returns:
      An int array of ``strain``'s shape.

    Raises:
      ParamError: a strain that is not a real number, NaN, infinite or below -1.

    Example:
      >>> ligament_ais([0.05, 0.13, 0.25]).tolist()   # seed 000 Table 1: below 12 %, 12-15 %, at least 20 %
      [1, 2, 3]
    """
    from mjxleg.constants import LIG_AIS_STRAIN

    e = check_range("strain", strain, LIG_STRAIN_MIN, unit="(strain = l / l0 - 1, 1)", allow_empty=True)
    lo, mid, _ = (e.dtype.type(float(c)) for c in LIG_AIS_STRAIN)  # a float32 0.12 is 12 %
    return np.where(e < lo, 1, np.where(e <= mid, 2, 3)).astype(int)


def acceleration(v, v_prev, dt):
    """Backward-difference acceleration (m/s^2) of a point from consecutive velocities."""
    return (v - v_prev) / dt


def knee_shear_and_bending(knee_qpos):
    """Knee shear displacement (m, tibia +x relative to the femur) and bending angle (rad, valgus +).

    ``knee_qpos`` is the 6 knee DOFs (slide x, y, z, hinge valgus, flexion, axial) of the tibia in
    the femur frame; the valgus hinge turns about +y, which moves the ankle laterally (-x).
    """
    return knee_qpos[..., 0], knee_qpos[..., 3]


def kajzer_shear_and_bending(pos, pos0, g):
    """Leg shearing displacement D and bending angle beta of seed 002 Eqs. (1) and (2).

    ``D = Y_P2 - Y_P3 - g sin(beta)``, ``beta = atan((Y_P1 - Y_P2) / (Z_P2 - Z_P1))``, where Y is the
    displacement of a marker in the impact direction (world x here) since t = 0 and Z its current height.
    P1 (distal) and P2 (``g`` below the knee centre) are on the tibia, P3 on the femur.

    Args:
      pos: (3, 3) world positions of P1, P2, P3 now (m).   pos0: (3, 3) at t = 0.   g: m.
    Returns:
      (D [m], beta [rad]); beta > 0 when the distal tibia has moved further in the impact direction.
    """
    y = pos[..., 0] - pos0[..., 0]
    beta = jnp.arctan2(y[..., 0] - y[..., 1], pos[..., 1, 2] - pos[..., 0, 2])
    return y[..., 1] - y[..., 2] - g * jnp.sin(beta), beta


def mertz_normalised_force(force, leg_mass, standard_leg_mass):
    """Impact force normalised to the standard subject (seed 002 Eq. 3, after Mertz 1984):
    ``F_N = F sqrt(M_s / M)``, with M the subject's leg mass and M_s the standard (50th male) leg mass.

    Example:
      >>> round(float(mertz_normalised_force(1000.0, 10.0, 12.0)), 1)   # a 10 kg leg scaled to a 12 kg one
      1095.4
    """
    return force * jnp.sqrt(standard_leg_mass / leg_mass)


def condyle_forces(pair_forces):
    """Medial and lateral condyle forces (N) from the 4 contact pairs
    (medial-plateau, lateral-plateau, medial-eminence, lateral-eminence)."""
    return jnp.stack([pair_forces[..., 0] + pair_forces[..., 2], pair_forces[..., 1] + pair_forces[..., 3]], -1)


def strain_at_rupture_or_max(l_init, elongation_peak, rest_length):
    """Strain reported with the elongation: ``(l_init + elongation_peak) / l0 - 1``."""
    return (l_init + elongation_peak) / rest_length - 1.0


# ---- the same definitions on recorded histories (numpy) --------------------------------------
def peak_until_rupture_of_history(x: np.ndarray, ruptured: np.ndarray) -> float:
    """Max of ``x`` up to the first step ``k`` where ``ruptured`` is true, with half the rise of step ``k``
    (the rupture lies within it: ``update_peak_until_rupture`` with a sharp mask); the overall max if never."""
    x = np.asarray(x, dtype=float)
    idx = np.flatnonzero(np.asarray(ruptured))
    if not idx.size:
        return float(np.max(x))
    k = idx[0]
    before = np.max(x[:k]) if k else x[0]
    return float(before + 0.5 * (max(before, x[k]) - before))


def rupture_time_of_history(t: np.ndarray, strain: np.ndarray, rupture_strain: float) -> float:
    """First time the strain reaches ``rupture_strain``; ``inf`` if never.

    Example:
      >>> import numpy as np
      >>> round(rupture_time_of_history(np.array([0.0, 1e-3, 2e-3]), np.array([0.0, 0.2, 0.3]), 0.25), 6)
      0.002
    """
    idx = np.flatnonzero(np.maximum.accumulate(np.asarray(strain)) >= rupture_strain)
    return float(np.asarray(t)[idx[0]]) if idx.size else float("inf")


# ---- SAE J211/1 channel frequency class filter -------------------------------------------------
# SAE J211/1 (2014) Appendix C: the filter's design frequency is 2.0775 CFC (Hz).
J211_DESIGN_RATIO = 2.0775
# The bilinear prewarp tan(wd dt / 2) is finite and positive only for a design frequency below the
# Nyquist frequency fs / 2, so the sampling rate must exceed 2 * 2.0775 CFC = 4.155 CFC.
J211_MIN_FS_RATIO = 2.0 * J211_DESIGN_RATIO


def _check_cfc_dt(cfc, dt) -> tuple:
    """``(cfc, dt)`` as floats after checking both are finite and > 0 and ``1 / dt`` exceeds 4.155 CFC."""
    vals = []
    for name, v, what in (("cfc", cfc, "channel frequency class (Hz), e.g. 60, 180, 600, 1000"),
                          ("dt", dt, "sample interval (s)")):
        allowed = f"a finite number > 0, the {what}"
        if isinstance(v, (bool, np.bool_, str, bytes)) or v is None or isinstance(v, jax.core.Tracer):
            raise ParamError(f"{name} must be {allowed} (a concrete Python or numpy number), got {v!r}")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ParamError(f"{name} must be {allowed}, got {v!r}") from None
        if not (np.isfinite(f) and f > 0.0):
            raise ParamError(f"{name} must be {allowed}, got {f!r}")
        vals.append(f)
    cfc, dt = vals
    fs_min = J211_MIN_FS_RATIO * cfc
    if not 1.0 / dt > fs_min:
        raise ParamError(
            f"dt = {dt:g} s (sampling rate {1.0 / dt:g} Hz) is too coarse for CFC {cfc:g}: the SAE J211/1 design "
            f"frequency {J211_DESIGN_RATIO:g} * CFC = {J211_DESIGN_RATIO * cfc:g} Hz must be below the Nyquist "
            f"frequency 1 / (2 dt): the minimum sampling rate 1 / dt is {J211_MIN_FS_RATIO:g} * CFC = {fs_min:g} Hz "
            f"(exclusive; dt < {1.0 / fs_min:g} s)")
    return cfc, dt


def cfc_coefficients(cfc: float, dt: float):
    """Second-order Butterworth coefficients of an SAE J211/1 CFC filter (Appendix C).

    ``wd = 2 pi 2.0775 CFC``, ``wa = tan(wd dt / 2)``; returns ``(b, a)`` in ``scipy.signal`` form
    (``a[0] = 1``) for one pass.  Run forward and backward (``cfc_filter``) it is the phaseless
    4-pole filter of the standard.

    Raises:
      ParamError: ``cfc`` or ``dt`` not finite and > 0, or a sampling rate ``1 / dt`` not above
        ``J211_MIN_FS_RATIO * cfc`` (4.155 CFC: the design frequency must be below the Nyquist frequency).

    Reference: SAE J211/1 (2014), Instrumentation for impact test, Appendix C.
    """
    cfc, dt = _check_cfc_dt(cfc, dt)
    wd = 2.0 * np.pi * cfc * J211_DESIGN_RATIO
    wa = np.tan(wd * dt / 2.0)
    den = 1.0 + np.sqrt(2.0) * wa + wa * wa
    a0 = wa * wa / den
    b1 = -2.0 * (wa * wa - 1.0) / den
    b2 = (-1.0 + np.sqrt(2.0) * wa - wa * wa) / den
    return np.array([a0, 2.0 * a0, a0]), np.array([1.0, -b1, -b2])


def cfc_filter(x, cfc: float, dt: float, axis: int = -1):
    """Phaseless SAE J211/1 CFC filter of ``x`` sampled every ``dt`` seconds (forward + backward pass).

    Args:
      x: real signal (any shape with at least one sample along ``axis``; filtered along ``axis``).  An
        integer (or unsigned) array is converted to JAX's default float dtype (float32 unless x64 is
        enabled) before filtering; boolean, complex and non-numeric input is rejected.
      cfc: channel frequency class (Hz), finite and > 0, e.g. 60, 180, 600, 1000.  A Python or numpy number.
      dt: sample interval (s), finite and > 0, with ``1 / dt > 4.155 cfc`` (``J211_MIN_FS_RATIO``; the
        filter design needs ``2.0775 cfc < 1 / (2 dt)``).  J211 asks for a sample rate of at least 10x the CFC.
      axis: the time axis.

    Returns:
      The filtered signal, same shape.  Differentiable (a ``lax.scan`` recursion), zero initial
      conditions on each pass; jit-able with ``x`` traced (``cfc``, ``dt`` and ``axis`` static).

    Raises:
      ParamError: a bad ``cfc`` or ``dt`` (see ``cfc_coefficients``), ``axis`` out of range, no samples along
        ``axis``, a non-real dtype, or a NaN or infinite sample.  The sample values are checked only when ``x``
        is concrete: inside a trace (``jit``, ``grad``, ``vmap``) they are not known and are not checked.

    Example:
      >>> import numpy as np
      >>> y = cfc_filter(np.ones(100), 180.0, 1e-4)       # a constant passes the CFC 180 low-pass
      >>> bool(abs(float(y[50]) - 1.0) < 1e-3)
      True
    """
    b, a = cfc_coefficients(cfc, dt)
    allowed = "a real (float or int) array with at least 1 sample along axis, finite"
    try:
        x = jnp.asarray(x)
    except (TypeError, ValueError):
        raise ParamError(f"x must be {allowed}, got {type(x).__name__} {x!r:.60}") from None
    if x.dtype.kind in "iu":
        x = x.astype(jax.dtypes.canonicalize_dtype(float))  # explicit: ints are filtered as the default float dtype
    elif x.dtype.kind != "f":
        raise ParamError(f"x must be {allowed}, got dtype {x.dtype}")
    if x.ndim == 0:
        raise ParamError(f"x must be {allowed}, got a 0-d array (one value, no time axis)")
    if isinstance(axis, (bool, np.bool_)) or not isinstance(axis, (int, np.integer)) or not -x.ndim <= axis < x.ndim:
        raise ParamError(f"axis must be an int in [{-x.ndim}, {x.ndim - 1}] for x of shape {x.shape}, got {axis!r}")
    if x.shape[axis] == 0:
        raise ParamError(f"x must be {allowed}; got shape {x.shape}, no samples along axis {axis}")
    if not isinstance(x, jax.core.Tracer):
        finite = np.isfinite(np.asarray(x))
        if not finite.all():
            idx = tuple(int(i[0]) for i in np.nonzero(~finite))
            raise ParamError(f"x must be {allowed}: no NaN or inf, got {float(np.asarray(x)[idx])!r} at index {idx}")
    x = jnp.moveaxis(x, axis, 0)

    def one_pass(sig):
        def step(c, xn):
            x1, x2, y1, y2 = c
            yn = b[0] * xn + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2
            return (xn, x1, yn, y1), yn

        z = jnp.zeros_like(sig[0])
        _, y = jax.lax.scan(step, (z, z, z, z), sig)
        return y

    y = one_pass(x)
    y = one_pass(y[::-1])[::-1]
    return jnp.moveaxis(y, 0, axis)
