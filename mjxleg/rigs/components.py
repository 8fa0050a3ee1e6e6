"""Component rigs: our bones and knee in virtual versions of the PMHS component tests.

Human body models are validated from the component up (bones and knee against PMHS component tests, then
a subsystem such as Kajzer's rigs, then the full body).  Each rig here is a function of its set-up (span,
load point, preload, impactor motion, pad), callable from Python, so that any published configuration can
be run; the study ``components`` runs the published ones and compares.

* :func:`three_point_bending`: a bone of the model (its bending hinges, the stiffness ``model.build`` gives
  them times ``Params.bone_stiffness_scale``) pinned at two supports ``span`` apart, with an axial
  compressive preload, struck by an impactor whose displacement is prescribed, through an optional foam pad
  (:class:`Pad`) in series.  The bone is a chain of rigid pieces with rotational springs, as in the rollout;
  the beam's equilibrium is solved at each instant (quasi-static: the impactor's 1-2 m/s takes 5-15 ms to
  load the bone to failure, several periods of the bone's first bending mode, and inertia is left out), with
  the preload's second-order moment ``P w`` included (the hinge rotations solve ``(K - P G) theta = F g``).
  The bone fails by the rollout's moment criterion: at the first instant a hinge's moment reaches
  ``femur_fracture_moment`` (``tibia_fracture_moment``).
* :func:`knee_valgus_bending`: the model's knee (ligaments, condyles; ``physics.knee.knee_force``) in
  4-point valgus bending, i.e. a pure moment about the valgus axis: the valgus angle is prescribed, flexion
  is held by the rig's pots, and the three translations and the axial rotation are free (solved for
  equilibrium at every angle).  The knee's soft-tissue restraint (muscle tone, an ASSUMPTION) is off by
  default (``muscle_tone=0``, ``Params.knee_muscle_tone``): a PMHS knee has none (``constants.KNEE_MUSCLE_TONE``).
  The ligament dampers act at the test's
  angular rate along the equilibrium path (their moment is ``c omega sum (dl/dtheta)^2``).  The knee fails
  at the first ligament whose strain reaches ``lig_rupture_strain``.

Everything is ``jax``: a rig's outputs are differentiable with respect to ``Params`` (the component fits
use ``jax.jacfwd``).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.errors import ParamError, check_range
from mjxleg.model.build import LegModel
from mjxleg.model.params import Params
from mjxleg.physics import knee as K

BONES = ("femur", "tibia")
BISECTION_STEPS = 60  # bisection steps on the impactor force (fixed: one static loop); 2^-60 of the bracket


@dataclasses.dataclass(frozen=True)
class Beam:
    """One bone of the model as a hinge chain: hinge positions from the bone's proximal end (m) and their
    bending stiffness (N m/rad) before ``Params.bone_stiffness_scale``."""

    bone: str
    length: float
    hinge_at: np.ndarray
    stiffness: np.ndarray
    names: tuple


def bone_beam(lm: LegModel, bone: str) -> Beam:
    """The femur or the tibia of ``lm``'s struck leg as a :class:`Beam`.

    >>> from mjxleg.model.build import build
    >>> b = bone_beam(build("us50m"), "femur")
    >>> b.names, [round(float(x), 4) for x in b.hinge_at]
    (('femur_up', 'femur_mid', 'femur_low'), [0.1056, 0.2111, 0.3166])
    """
    an = lm.anthro
    if bone == "femur":
        sections, length, idx = C.FEMUR_SECTIONS, an.thigh_length, slice(0, 3)
    elif bone == "tibia":
        sections, length, idx = C.TIBIA_SECTIONS, an.shank_length, slice(3, 7)
    else:
        raise ParamError(f"bone must be one of {BONES}, got {bone!r}")
    return Beam(bone, float(length), np.array([f * length for f in sections.values()]),
                np.asarray(lm.bend_stiffness[idx], float), tuple(sections))


@dataclasses.dataclass(frozen=True)
class Pad:
    """A foam pad between impactor and bone: its nominal stress-strain loading curve over a loaded area."""

    thickness: float        # m
    area: float             # m^2
    strain: np.ndarray      # (n,) nominal strain, increasing from 0
    stress: np.ndarray      # (n,) nominal stress (Pa), increasing from 0

    def compression(self, force):
        """Pad compression (m) under ``force`` (N): ``thickness x strain(force / area)``."""
        return self.thickness * jnp.interp(force / self.area, jnp.asarray(self.stress), jnp.asarray(self.strain))


def _influence(x, s, span):
    """Transverse deflection at ``x`` of a pin-pinned chain of span ``span`` from a unit kink at ``s`` (and the
    simply supported moment at ``x`` under a unit load at ``s``): ``x (L - s) / L`` for ``x <= s``."""
    return jnp.where(x <= s, x * (span - s), s * (span - x)) / span


def three_point_bending(beam: Beam, p: Params, *, span: float, time, displacement, axial_force=None,
                        load_at: float | None = None, centre: float | None = None, pad: Pad | None = None) -> dict:
    """A bone in dynamic 3-point bending with an axial preload; the impactor's displacement is prescribed.

    Args:
      beam: the bone (:func:`bone_beam`).
      p: the parameters (``bone_stiffness_scale``, ``femur_fracture_moment`` / ``tibia_fracture_moment``).
      span: distance between the two supports (m); both supports are pins, one free to slide axially.
      time: (T,) instants (s).
      displacement: (T,) impactor displacement from first contact (m), >= 0.
      axial_force: (T,) compressive preload (N) through the supports' line, or None for pure bending.
      load_at: the impactor's distance from the proximal support (m), default mid-span.
      centre: where the middle of the span lies along the bone, from its proximal end (m); default the
        bone's middle (the femur_mid section of the femur).
      pad: a foam pad in series with the bone, or None for a rigid impactor face.

    Returns:
      dict of arrays: ``time``, ``force`` (N), ``deflection`` (bone at the load point, m), ``pad`` (m),
      ``moment`` (T, n hinges inside the span, N m), ``hinges`` (their names), ``failure_moment`` (N m),
      ``failed`` (T,) 1 from the first instant a hinge's moment reaches the failure moment, and
      ``failure_time``/``failure_force``/``failure_deflection``/``failure_displacement`` (nan if none).
    """
    check_range("span", span, 0.05, 1.0, "m", low_open=True)
    centre = 0.5 * beam.length if centre is None else centre
    lo = centre - 0.5 * span
    inside = (beam.hinge_at > lo + 1e-9) & (beam.hinge_at < lo + span - 1e-9)
    if not inside.any():
        raise ParamError(f"span = {span} m centred {centre} m along the {beam.bone} holds none of its hinges")
    x = jnp.asarray(beam.hinge_at[inside] - lo)
    a = 0.5 * span if load_at is None else load_at
    check_range("load_at", a, 0.0, span, "m", low_open=True, high_open=True)
    k = jnp.asarray(beam.stiffness[inside]) * p.bone_stiffness_scale
    m_fail = p.femur_fracture_moment if beam.bone == "femur" else p.tibia_fracture_moment
    t = jnp.asarray(time)
    u = jnp.asarray(displacement)
    P = jnp.zeros_like(u) if axial_force is None else jnp.asarray(axial_force)
    G = _influence(x[:, None], x[None, :], span)
    g = _influence(x, a, span)

    def per_unit_load(P_t):   # hinge rotations per newton of impactor force under preload P_t
        return jnp.linalg.solve(jnp.diag(k) - P_t * G, g)

    theta1 = jax.vmap(per_unit_load)(P)                      # (T, n)
    compliance = theta1 @ g                                  # (T,) m/N at the load point
    pad_of = (lambda f: pad.compression(f)) if pad is not None else (lambda f: jnp.zeros_like(f))

    def gap(f):   # impactor travel the force f needs, minus the prescribed travel
        return compliance * f + pad_of(f) - u

    hi = u / compliance
    lo_f = jnp.zeros_like(u)

    def bisect(bracket, _):
        a_, b_ = bracket
        mid = 0.5 * (a_ + b_)
        over = gap(mid) > 0
        return (jnp.where(over, a_, mid), jnp.where(over, mid, b_)), None

    (fa, fb), _ = jax.lax.scan(bisect, (lo_f, hi), None, length=BISECTION_STEPS)
    f0 = jax.lax.stop_gradient(0.5 * (fa + fb))
    # one Newton correction carries the implicit derivative d(force)/d(params) (value unchanged to rounding)
    slope = jax.vmap(jax.grad(lambda f, c: c * f + pad_of(f)))(f0, compliance)
    force = f0 - gap(f0) / slope
    moment = force[:, None] * theta1 * k[None, :]
    peak = jnp.max(jnp.abs(moment), axis=1)
    failed = (jax.lax.cummax(peak) >= m_fail).astype(force.dtype)
    out = dict(time=t, force=force, deflection=compliance * force, pad=pad_of(force), moment=moment,
               hinges=tuple(n for n, i in zip(beam.names, inside) if i), failure_moment=m_fail, failed=failed)
    out.update(_first_crossing(t, peak, m_fail, dict(failure_time=t, failure_force=force,
                                                        failure_deflection=compliance * force,
                                                        failure_displacement=u)))
    return out


def _first_crossing(t, signal, level, channels: dict) -> dict:
    """Each channel linearly interpolated at the first instant ``signal`` reaches ``level`` (nan if never)."""
    above = signal >= level
    i = jnp.argmax(above)
    j = jnp.maximum(i - 1, 0)
    w = jnp.clip((level - signal[j]) / jnp.maximum(signal[i] - signal[j], 1e-12), 0.0, 1.0)
    hit = jnp.any(above) & (i > 0)
    return {name: jnp.where(hit, c[j] + w * (c[i] - c[j]), jnp.nan) for name, c in channels.items()}


KNEE_HELD = (3, 4)             # valgus (prescribed) and flexion (held by the pots)
KNEE_FREE = np.array([0, 1, 2, 5])   # translations x, y, z and axial rotation, solved for equilibrium
KNEE_PATH_NEWTON = 8           # Newton steps per angle, warm-started from the previous angle


def knee_valgus_bending(lm: LegModel, p: Params, *, max_angle: float = math.radians(30.0), n: int = 301,
                        rate: float = float(C.BOSE_VALGUS_RATE), muscle_tone: float | None = 0.0) -> dict:
    """The knee in 4-point valgus bending to ``max_angle`` at ``rate``.

    The knee first settles under its ligaments' pretension (all DOFs but flexion free); the valgus angle then
    rises from the settled one in ``n`` steps.  Ligament strains are measured between their attachment sites
    (``ligament_set`` of the model).

    Returns:
      dict: ``angle`` (n,) valgus from the settled pose (rad), ``moment`` (n,) the valgus moment the rig
      applies (N m, elastic + ligament damping at ``rate``), ``elastic_moment``, ``strain`` (n, nlig),
      ``ligaments`` (names), ``q`` (n, 6) knee DOFs, and at the first ligament failure (strain reaching
      ``lig_rupture_strain``): ``failure_angle``, ``failure_moment``, ``failure_index`` (the ligament's
      index, -1 if none fails).
    """
    check_range("max_angle", max_angle, 0.0, math.radians(60.0), "rad", low_open=True)
    check_range("rate", rate, 0.0, 1e3, "rad/s")
    if muscle_tone is not None:   # a PMHS knee has none (0); None keeps p's knee_muscle_tone
        p = p.replace(knee_muscle_tone=muscle_tone)
    rest = jnp.asarray(lm.ligaments.rest_length)

    def residual_at(q_held):
        def residual(xf):
            q = q_held.at[KNEE_FREE].set(xf)
            return K.knee_force(lm, p, q)[KNEE_FREE]
        return residual

    q0 = K.settle_knee(lm, p)   # the rollout's settled pose, at this knee's muscle tone
    angles = jnp.linspace(0.0, max_angle, n)

    def step(q_prev, d_angle):
        q_held = q_prev.at[3].set(q0[3] + d_angle)
        xf = K.newton_steps(residual_at(q_held), q_prev[KNEE_FREE], KNEE_PATH_NEWTON)
        q = q_held.at[KNEE_FREE].set(xf)
        gen = K.knee_force(lm, p, q)
        length, _ = K.knee_lengths_and_penetrations(lm, q)
        return q, (q, -gen[3], length)

    _, (q, m_el, length) = jax.lax.scan(step, q0, angles)
    dl = jnp.gradient(length, angles, axis=0)                       # dl/dtheta along the path (m/rad)
    taut = length > rest[None, :]
    m_damp = rate * p.lig_damping * jnp.sum(jnp.where(taut, dl * dl, 0.0), axis=1)
    moment = m_el + m_damp
    strain = length / rest[None, :] - 1.0
    peak = jnp.max(strain, axis=1)
    cross = _first_crossing(angles, peak, p.lig_rupture_strain, dict(failure_angle=angles, failure_moment=moment))
    i_fail = jnp.argmax(peak >= p.lig_rupture_strain)
    index = jnp.where(jnp.any(peak >= p.lig_rupture_strain), jnp.argmax(strain[i_fail]), -1)
    return dict(angle=angles, moment=moment, elastic_moment=m_el, strain=strain, ligaments=lm.ligaments.names,
                q=q, failure_index=index, **cross)
