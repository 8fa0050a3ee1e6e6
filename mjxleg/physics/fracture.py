"""Seed 000's fracturable joint, as smooth carried state.

Every bone bending hinge (the seven seed-004 sections of each leg) conveys ``alpha k angle + c rate``
(``forces.bending_moment``); ``alpha`` is 1 while the section is intact and falls linearly to 0
over ``fracture_decay_time`` once a fracture has started, leaving only the damping.

Force-duration criterion (seed 000 Sec. "Modelling fracturable joint", Fig. 3; Viano 1977,
Lowne 1982), step by step:

1. ``F`` is the front-end contact force on the two segments the hinge joins.
2. ``T(F)`` is the load duration that breaks the bone at that force: Viano's line
   ``F = F_instant - slope * T`` above the floor force ``F_floor``, "never" below it.
3. ``T_fract`` is the running minimum of ``T(F)`` (seed 000: "the lower value is saved").
4. The load time ``t_load`` is the time the segment has been loaded (force above
   ``FRACTURE_ONSET_FORCE``).  The fracture starts when ``t_load > T_fract``.

Moment criterion (the alternative): the fracture starts when the section's moment exceeds the
bone's failure moment (``tibia_fracture_moment``, ``femur_fracture_moment``; Kerrigan et al. 2003).

Smooth form: the floor is a sigmoid in force that blends the breaking *rate* ``1/T`` (so that just
above the floor ``T`` is Viano's, not a mixture with "never"); initiation is
``sigmoid((t_load - T_fract) / fracture_width)`` (or ``sigmoid((|M| - M_fail) / width)``), kept as
a running maximum, so a started fracture never heals; the decay integrates that mask,
``progress += dt * initiated / decay_time``, clipped at 1, and ``alpha = 1 - progress``.  With a
sharp mask ``alpha`` is exactly the seed's linear decay from the initiation time.  The hard event
(reported ``*_fracture_time``) is the first step at which ``t_load >= T_fract`` (or
``|M| >= M_fail``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model.vocabulary import Fracture

CRITERIA = Fracture.values()   # the Scenario's fracture laws (vocabulary.Fracture)
STATEFUL = (Fracture.FORCE_DURATION.value, Fracture.MOMENT.value)   # the laws that carry a FractureState
# the two segments each bending hinge joins (SECTIONS order; segment index in model.SEGMENT_BODIES):
# femur_k+1 carries FEMUR_SECTIONS[k], tibia_k+1 carries TIBIA_SECTIONS[k] (model._limb_xml)
HINGE_SEGMENTS = np.array([(0, 1), (1, 2), (2, 3), (4, 5), (5, 6), (6, 7), (7, 8)])
N_FEMUR_HINGES = 3
MIN_DURATION = 1e-6  # s, numerical floor of T(F) above F_instant (keeps 1/T finite)


class FractureState(NamedTuple):
    """Per hinge (leading axes: limbs, then the 7 sections)."""

    load_time: Any   # s, time the section has been loaded
    t_fract: Any     # s, running minimum of the breaking duration T(F)
    initiated: Any   # 1, running maximum of the smooth initiation mask
    progress: Any    # 1, fraction of the decay time elapsed since initiation (alpha = 1 - progress)
    t_init: Any      # s, first time the hard criterion held (inf until then)


def initial_state(shape, dtype) -> FractureState:
    z = jnp.zeros(shape, dtype)
    return FractureState(z, jnp.full(shape, float(C.FRACTURE_NEVER), dtype), z, z, jnp.full(shape, jnp.inf, dtype))


def alpha(state: FractureState):
    """Seed 000's coefficient: 1 intact, falling linearly to 0 over the decay time."""
    return 1.0 - state.progress


def breaking_duration(force, f_instant, f_floor, slope):
    """Load duration (s) that breaks the bone at ``force`` (N): ``(F_instant - F) / slope`` above the
    floor, ``FRACTURE_NEVER`` well below it, blended smoothly in rate over ``FRACTURE_FORCE_WIDTH``."""
    never = float(C.FRACTURE_NEVER)
    line = jnp.clip((f_instant - force) / slope, MIN_DURATION, never)
    above = jax.nn.sigmoid((force - f_floor) / float(C.FRACTURE_FORCE_WIDTH))
    return 1.0 / (above / line + (1.0 - above) / never)


def thresholds(p, n_limbs: int):
    """Per-hinge parameters (n_limbs, 7) from Params: femur values on the 3 femur sections, tibia on 4."""
    def per_hinge(femur, tibia):
        row = jnp.concatenate([jnp.broadcast_to(femur, (N_FEMUR_HINGES,)),
                               jnp.broadcast_to(tibia, (len(HINGE_SEGMENTS) - N_FEMUR_HINGES,))])
        return jnp.broadcast_to(row, (n_limbs, len(HINGE_SEGMENTS)))

    return dict(f_instant=per_hinge(p.femur_fracture_force_instant, p.tibia_fracture_force_instant),
                f_floor=per_hinge(p.femur_fracture_force, p.tibia_fracture_force),
                fail_moment=per_hinge(p.femur_fracture_moment, p.tibia_fracture_moment))


def hinge_force(segment_force):
    """Contact force on each hinge's two segments, (..., 9) -> (..., 7)."""
    return segment_force[..., HINGE_SEGMENTS[:, 0]] + segment_force[..., HINGE_SEGMENTS[:, 1]]


def step(s: FractureState, force, moment, p, t, dt, criterion: str) -> FractureState:
    """Advance every hinge's state by one step.

    Args:
      force: (n_limbs, 7) contact force on each hinge's segments (N); moment: (n_limbs, 7) hinge
        moment (N m); p: Params; t: time at the start of the step (s); dt: step (s);
      criterion: ``"force_duration"`` or ``"moment"`` (static).
    """
    if criterion not in STATEFUL:
        raise ParamError(f"fracture criterion must be one of {STATEFUL}, got {criterion!r}")
    th = thresholds(p, force.shape[0])
    loaded = jax.nn.sigmoid((force - float(C.FRACTURE_ONSET_FORCE)) / float(C.FRACTURE_FORCE_WIDTH))
    load_time = s.load_time + dt * loaded
    t_fract = jnp.minimum(s.t_fract, breaking_duration(force, th["f_instant"], th["f_floor"], p.fracture_force_slope))
    if criterion == Fracture.FORCE_DURATION:
        mask = jax.nn.sigmoid((load_time - t_fract) / p.fracture_width)
        hard = load_time >= t_fract
    else:
        mask = jax.nn.sigmoid((jnp.abs(moment) - th["fail_moment"]) / float(C.FRACTURE_MOMENT_WIDTH))
        hard = jnp.abs(moment) >= th["fail_moment"]
    initiated = jnp.maximum(s.initiated, mask)
    progress = jnp.minimum(s.progress + dt * initiated / p.fracture_decay_time, 1.0)
    t_init = jnp.where(hard & jnp.isinf(s.t_init), t, s.t_init)
    return FractureState(load_time, t_fract, initiated, progress, t_init)


def summary(s: FractureState, limb: int = 0) -> dict:
    """Metrics of one leg (SI): per bone the hard fracture-initiation time (inf if none) and the
    smallest ``alpha`` of its sections (smooth: 1 intact, 0 fully fractured), and the section index
    (``model.SECTIONS``) that fractured first (-1 if none)."""
    t = s.t_init[limb]
    out = {}
    for bone, sl in (("femur", slice(0, N_FEMUR_HINGES)), ("tibia", slice(N_FEMUR_HINGES, None))):
        out[f"{bone}_fracture_time"] = jnp.min(t[sl])
        out[f"{bone}_min_alpha"] = jnp.min(1.0 - s.progress[limb, sl])
    first = jnp.argmin(t)
    out["fracture_section"] = jnp.where(jnp.isinf(t[first]), -1, first)
    return out
