"""``Scenario``: the static, hashable structure of a simulation.

Changing a Scenario field recompiles; changing a ``Params`` leaf never does.
"""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType
from typing import Mapping, NamedTuple

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model import build as model_lib
from mjxleg.model import paramsets
from mjxleg.model.vocabulary import Engine, Flesh, Fracture, LigamentSet, Setup, Side, check_impact_side

# The Scenario fields that take a closed set of names, and their sets (mjxleg.model.vocabulary, constants);
# param_set takes the parameter sets of mjxleg.model.paramsets (``allowed``).  The one declaration of the
# Scenario's choices and ranges: the checks below and the TOML schema (mjxleg.sweeps.config) read them.
CHOICES: Mapping[str, type[C.Choice]] = MappingProxyType({
    "anthropometry": C.AnthropometryName,
    "setup": Setup,
    "frontend": C.FrontendName,
    "ligament_set": LigamentSet,
    "impact_side": Side,
    "fracture": Fracture,
    "engine": Engine,
    "flesh": Flesh,
})
FLAGS = ("ankle_locked",)           # the boolean fields
# what is recorded and how many variants one compiled call runs: a study configuration's [run], not its [scenario]
RUN_FIELDS = ("record", "record_every", "batch_size")
DEFAULT_BATCH_SIZE = 32             # variants per compiled call (definition: a warm simulate, one padded block,
                                    # takes ~0.3 s here at about the throughput of 64; docs/performance.md)
MAX_BATCH_SIZE = 65536              # definition: a compiled batch beyond this is a configuration error
SETUPS = Setup.values()
ENGINES = Engine.values()
FRACTURE_CRITERIA = Fracture.values()


class Range(NamedTuple):
    """The allowed interval of a numeric field: ``[lo, hi]`` (``(lo, hi]`` unless ``lo_inclusive``), SI."""

    lo: float
    hi: float
    unit: str
    lo_inclusive: bool = True

    def __contains__(self, v) -> bool:
        return (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and (v > self.lo or (self.lo_inclusive and v == self.lo)) and v <= self.hi)

    def __str__(self) -> str:
        return f"{'[' if self.lo_inclusive else '('}{_short(self.lo)}, {_short(self.hi)}] {self.unit}"


def _short(x: float) -> str:
    """The shorter of ``x``'s plain and exponent forms: ``1e-6``, ``1e-3``, ``0``, ``0.5``."""
    plain = f"{x:g}"
    mantissa, _, exponent = f"{x:e}".partition("e")
    sci = f"{float(mantissa):g}e{int(exponent)}"
    return sci if len(sci) < len(plain) else plain


RANGES: Mapping[str, Range] = MappingProxyType({
    "timestep": Range(1e-6, 1e-3, "s"),
    "duration": Range(0.0, 1.0, "s", lo_inclusive=False),
})


def allowed(field: str) -> tuple[str, ...]:
    """The names the choice field ``field`` of a Scenario takes (``CHOICES``, or the parameter sets)."""
    return paramsets.names() if field == "param_set" else CHOICES[field].values()


RIG_CHANNELS = ("rig_shear", "rig_bending", "support_force", "plate_x", "impactor_force")
CHANNELS = {
    "part_force": "contact force magnitude per front-end part (bumper, ble, lbs) [N]",
    "section_moment": "bending moment at the 7 bone sections [N m]",
    "lig_strain": "strain of each ligament [-]",
    "lig_elongation": "elongation of each ligament from its initial length [m]",
    "lig_force": "tension of each ligament [N]",
    "lig_damage": "rupture damage of each ligament [0-1]",
    "condyle_force": "condyle contact force, medial and lateral [N]",
    "knee_shear": "knee shear displacement, tibia relative to femur, +x [m]",
    "knee_bending": "knee bending angle, valgus positive [rad]",
    "tibia_accel": "tibia acceleration at bumper level, impact direction [m/s^2]",
    "vehicle_x": "position of the bumper face [m]",
    "rig_shear": "Kajzer rig: leg shearing displacement D of seed 002 Eq. (1) [m]",
    "rig_bending": "Kajzer rig: leg bending angle beta of seed 002 Eq. (2) [rad]",
    "support_force": "Kajzer rig: compressive force of the two femur support screws [N]",
    "plate_x": "Kajzer rig: displacement of the foot plate [m]",
    "impactor_force": "Kajzer rig: impactor contact force magnitude [N]",
    "bone_alpha": "fracturable-joint coefficient alpha of the 7 bone sections [0-1] (seed 000)",
    "hinge_force": "front-end contact force on each bone section's two segments [N] (seed 000)",
    "qpos": "generalised positions",
    "xpos": "body positions [m]",
}


@dataclasses.dataclass(frozen=True)
class Scenario:
    """Static structure of one simulation.

    Each field with a closed set of names (``CHOICES``: ``mjxleg.model.vocabulary``, ``constants``) takes a
    member of its set or the member's string, and holds the plain string.

    Attributes:
      anthropometry: ``"us50m"`` or ``"cn50m"`` (``constants.AnthropometryName``, ``constants.ANTHROPOMETRIES``).
      setup: (``vocabulary.Setup``) ``"isolated"`` (seed 004: limb + buttock launched at the fixed front-end, no ground)
        or ``"standing"`` (vehicle moving, limb standing on the ground with friction and gravity, its
        buttock sphere struck by the front-end and caught by the hood top behind the BLE), or
        ``"full_body"`` (the pedestrian, struck leg straight on the ground, the other leg
        forward, upper body; ``butt_mass`` is unused), or ``"kajzer"`` (seed 002 Fig. 1: the
        leg hangs from a fixed torso, two femur support screws, a 6.25 kg impactor; ``bumper_*`` is
        the impactor, ``plate_free`` = 0 gives the shearing rig's fixed ground, 1 the bending rig's
        sliding plate; ``butt_mass`` is unused).
      frontend: front-end preset giving the default heights and curves (``constants.FrontendName``,
        ``constants.FRONTENDS``).
      ligament_set: (``vocabulary.LigamentSet``) ``"vivaplus"`` (the default, the human's knee: the VIVA+ model's
        ligaments on Lenhart 2015's attachment lines, ``model.anatomy``), ``"wittek2000"`` (seed 002) or
        ``"lenhart2015"``.
      ankle_locked: weld the foot to the tibia.
      timestep: s.   duration: s.
      record: channels to record (keys of ``CHANNELS``).
      record_every: record every this many steps.
      impact_side: (``vocabulary.Side``) ``"lateral"`` (the design convention: the struck left leg, hit on its
        lateral side) or, for setup ``"kajzer"`` only, ``"medial"`` (the mirrored leg, hit on its medial side).
      fracture: (``vocabulary.Fracture``) seed 000's fracturable joints on every bone section
        (``mjxleg.physics.fracture``):
        ``"none"`` (the default: intact bones, as seeds 002 and 004), ``"force_duration"`` (the
        seed's time-to-fracture criterion) or ``"moment"`` (a section moment threshold).
      engine: (``vocabulary.Engine``) ``"tree"`` (the default: ``mjxleg.physics.dynamics``, MuJoCo's smooth
        dynamics unrolled over the static kinematic tree, faster than MJX's step on CPU: docs/performance.md)
        or ``"mjx"`` (MJX's own ``fwd_position`` ...
        ``euler``).  Both give the same physics to float rounding (tests/test_dynamics.py).
      batch_size: variants per compiled call, the one batched program of this scenario: ``simulate`` runs its
        variant as a block of this size (padded), ``sweep`` runs each chunk as blocks of it, so the two share one
        compile whatever ``chunk_size`` a sweep is given (docs/performance.md).  A study configuration sets it from
        ``[run] chunk_size``.
      param_set: the named parameter set whose values the default ``Params`` of this scenario take
        (``mjxleg.model.paramsets``): ``"seed004_fullbody"`` (default, fitted to seed 004's full-body
        columns) or ``"assumed"`` (every value from ``constants``, no fit).
      flesh: (``vocabulary.Flesh``) ``"wobbling"`` (the default: ``constants.WOBBLING_MASS_FRACTION`` of each
        thigh and shank piece's mass on its own lateral spring-damper, ``constants.WOBBLING_FREQUENCY`` and
        ``WOBBLING_DAMPING_RATIO``; Pain & Challis 2006: a rigid model overstates impact joint loads) or ``"rigid"``
        (all of each piece's mass on the bone, as before 2026-12).
    """

    anthropometry: str = C.AnthropometryName.US50M
    setup: str = Setup.ISOLATED
    frontend: str = C.FrontendName.SHAPE1
    ligament_set: str = LigamentSet.VIVAPLUS
    ankle_locked: bool = False
    timestep: float = float(C.DEFAULT_TIMESTEP)
    duration: float = float(C.DEFAULT_DURATION)
    record: tuple = ()
    record_every: int = 10
    impact_side: str = Side.LATERAL
    fracture: str = Fracture.NONE
    engine: str = Engine.TREE
    param_set: str = paramsets.DEFAULT
    batch_size: int = DEFAULT_BATCH_SIZE
    flesh: str = Flesh.WOBBLING

    def __post_init__(self):
        # a member is stored as its plain string: repr, hash, asdict and the cache keys are the strings'
        for name, names in CHOICES.items():
            object.__setattr__(self, name, names.check(name, getattr(self, name)))
        check_impact_side(self.setup, self.impact_side)
        paramsets.load(self.param_set)   # raises ParamError naming the known sets (cached: no file read per Scenario)
        for name, rng in RANGES.items():
            if getattr(self, name) not in rng:
                raise ParamError(f"{name} must be in {rng}, got {getattr(self, name)!r}")
        if isinstance(self.record, str) or not isinstance(self.record, (tuple, list)):
            raise ParamError(f"record must be a tuple of channel names, got {self.record!r}; "
                             f"known: {', '.join(CHANNELS)}")
        if not isinstance(self.record, tuple):
            object.__setattr__(self, "record", tuple(self.record))
        for ch in self.record:
            if ch not in CHANNELS:
                raise ParamError(f"unknown record channel {ch!r}; known: {', '.join(CHANNELS)}")
            if ch in RIG_CHANNELS and self.setup != Setup.KAJZER:
                raise ParamError(f"record channel {ch!r} exists only for setup {Setup.KAJZER.value!r}, "
                                 f"not {self.setup!r}")
        if not (isinstance(self.record_every, int) and 1 <= self.record_every <= self.nstep):
            raise ParamError(f"record_every must be an integer in [1, {self.nstep}], got {self.record_every!r}")
        if not (isinstance(self.batch_size, int) and not isinstance(self.batch_size, bool)
                and 1 <= self.batch_size <= MAX_BATCH_SIZE):
            raise ParamError(f"batch_size must be an integer in [1, {MAX_BATCH_SIZE}], got {self.batch_size!r}")

    def batched(self, batch_size: int) -> "Scenario":
        """This scenario with ``batch_size`` variants per compiled call (a new program)."""
        return dataclasses.replace(self, batch_size=batch_size)

    @property
    def nstep(self) -> int:
        """Number of integration steps: the duration rounded up to whole steps, whatever is recorded.

        Until issue 35's third pass it was also rounded up to a whole number of record intervals, so a timestep
        that does not divide ``record_every`` steps into the duration simulated longer (150 us: 51.0 ms for
        50 ms) and its peaks read a longer window (the bench's 3.4 % "error" at 150 us)."""
        return int(math.ceil(self.duration / self.timestep - 1e-9))

    @property
    def record_interval(self) -> int:
        """Steps per record: ``record_every`` when channels are recorded; with none (only the time is kept) the
        largest divisor of ``nstep`` that divides ``record_every``, so no steps are left over."""
        k = self.record_every if isinstance(self.record_every, int) and self.record_every > 0 else 1
        return k if self.record else math.gcd(self.nstep, k)

    @property
    def nrec(self) -> int:
        """Records kept: one every ``record_interval`` steps, at the start of each interval."""
        return self.nstep // self.record_interval

    @property
    def tail_steps(self) -> int:
        """Steps after the last whole record interval (simulated, not recorded); 0 unless channels are recorded
        and ``record_every`` does not divide ``nstep``."""
        return self.nstep - self.nrec * self.record_interval

    def model(self) -> model_lib.LegModel:
        return model_lib.build(self.anthropometry, self.ligament_set, self.ankle_locked, self.frontend,
                               float(self.timestep), self.setup, self.impact_side, self.flesh)

    @property
    def hip_height(self) -> float:
        return C.ANTHROPOMETRIES[self.anthropometry].hip_height
