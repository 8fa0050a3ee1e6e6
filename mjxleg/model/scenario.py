"""``Scenario``: the static, hashable structure of a simulation.

Changing a Scenario field recompiles; changing a ``Params`` leaf never does.
"""

from __future__ import annotations

import dataclasses
import math

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.model import build as model_lib
from mjxleg.model import paramsets

SETUPS = ("isolated", "standing", "full_body", "kajzer")
ENGINES = ("tree", "mjx")  # rollout dynamics: mjxleg.physics.dynamics (default) or MJX itself
SETUP_BODY = {"full_body": "full", "kajzer": "kajzer", "standing": "standing"}  # setup -> model.build body
# (default "limb")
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

FRACTURE_CRITERIA = ("none", "force_duration", "moment")  # the bone failure laws of mjxleg.physics.fracture


@dataclasses.dataclass(frozen=True)
class Scenario:
    """Static structure of one simulation.

    Attributes:
      anthropometry: ``"us50m"`` or ``"cn50m"`` (``constants.ANTHROPOMETRIES``).
      setup: ``"isolated"`` (seed 004: limb + buttock launched at the fixed front-end, no ground)
        or ``"standing"`` (vehicle moving, limb standing on the ground with friction and gravity, its
        buttock sphere struck by the front-end and caught by the hood top behind the BLE), or
        ``"full_body"`` (the pedestrian, struck leg straight on the ground, the other leg
        forward, upper body; ``butt_mass`` is unused), or ``"kajzer"`` (seed 002 Fig. 1: the
        leg hangs from a fixed torso, two femur support screws, a 6.25 kg impactor; ``bumper_*`` is
        the impactor, ``plate_free`` = 0 gives the shearing rig's fixed ground, 1 the bending rig's
        sliding plate; ``butt_mass`` is unused).
      frontend: front-end preset giving the default heights and curves (``constants.FRONTENDS``).
      ligament_set: ``"wittek2000"`` (seed 002) or ``"lenhart2015"``.
      ankle_locked: weld the foot to the tibia.
      timestep: s.   duration: s.
      record: channels to record (keys of ``CHANNELS``).
      record_every: record every this many steps.
      impact_side: ``"lateral"`` (the design convention: the struck left leg, hit on its lateral side)
        or, for setup ``"kajzer"`` only, ``"medial"`` (the mirrored leg, hit on its medial side).
      fracture: seed 000's fracturable joints on every bone section (``mjxleg.physics.fracture``):
        ``"none"`` (the default: intact bones, as seeds 002 and 004), ``"force_duration"`` (the
        seed's time-to-fracture criterion) or ``"moment"`` (a section moment threshold).
      engine: ``"tree"`` (the default: ``mjxleg.physics.dynamics``, MuJoCo's smooth dynamics unrolled over
        the static kinematic tree; 10.9 -> 195 sims/s against MJX's step on CPU when it came in,
        docs/performance.md) or ``"mjx"`` (MJX's own ``fwd_position`` ...
        ``euler``).  Both give the same physics to float rounding (tests/test_dynamics.py).
      param_set: the named parameter set whose values the default ``Params`` of this scenario take
        (``mjxleg.model.paramsets``): ``"seed004_fullbody"`` (default, fitted to seed 004's full-body
        columns) or ``"assumed"`` (every value from ``constants``, no fit).
    """

    anthropometry: str = "us50m"
    setup: str = "isolated"
    frontend: str = "shape1"
    ligament_set: str = "wittek2000"
    ankle_locked: bool = False
    timestep: float = float(C.DEFAULT_TIMESTEP)
    duration: float = float(C.DEFAULT_DURATION)
    record: tuple = ()
    record_every: int = 10
    impact_side: str = "lateral"
    fracture: str = "none"
    engine: str = "tree"
    param_set: str = paramsets.DEFAULT

    def __post_init__(self):
        if self.anthropometry not in C.ANTHROPOMETRIES:
            raise ParamError(f"anthropometry must be one of {sorted(C.ANTHROPOMETRIES)}, got {self.anthropometry!r}")
        if self.setup not in SETUPS:
            raise ParamError(f"setup must be one of {SETUPS}, got {self.setup!r}")
        if self.frontend not in C.FRONTENDS:
            raise ParamError(f"frontend must be one of {sorted(C.FRONTENDS)}, got {self.frontend!r}")
        if self.impact_side not in model_lib.IMPACT_SIDES or (self.impact_side != "lateral"
                                                                and self.setup != "kajzer"):
            raise ParamError(f"impact_side must be one of {model_lib.IMPACT_SIDES}; 'medial' only for setup "
                             f"'kajzer', got {self.impact_side!r} for setup {self.setup!r}")
        if self.fracture not in FRACTURE_CRITERIA:
            raise ParamError(f"fracture must be one of {FRACTURE_CRITERIA}, got {self.fracture!r}")
        if self.engine not in ENGINES:
            raise ParamError(f"engine must be one of {ENGINES}, got {self.engine!r}")
        paramsets.load(self.param_set)   # raises ParamError naming the known sets (cached: no file read per Scenario)
        if self.ligament_set not in ("wittek2000", "lenhart2015"):
            raise ParamError(f"ligament_set must be 'wittek2000' or 'lenhart2015', got {self.ligament_set!r}")
        if not (isinstance(self.timestep, (int, float)) and 1e-6 <= self.timestep <= 1e-3):
            raise ParamError(f"timestep must be in [1e-6, 1e-3] s, got {self.timestep!r}")
        if not (isinstance(self.duration, (int, float)) and 0 < self.duration <= 1.0):
            raise ParamError(f"duration must be in (0, 1] s, got {self.duration!r}")
        if isinstance(self.record, str) or not isinstance(self.record, (tuple, list)):
            raise ParamError(f"record must be a tuple of channel names, got {self.record!r}; "
                             f"known: {', '.join(CHANNELS)}")
        if not isinstance(self.record, tuple):
            object.__setattr__(self, "record", tuple(self.record))
        for ch in self.record:
            if ch not in CHANNELS:
                raise ParamError(f"unknown record channel {ch!r}; known: {', '.join(CHANNELS)}")
            if ch in RIG_CHANNELS and self.setup != "kajzer":
                raise ParamError(f"record channel {ch!r} exists only for setup 'kajzer', not {self.setup!r}")
        if not (isinstance(self.record_every, int) and 1 <= self.record_every <= self.nstep):
            raise ParamError(f"record_every must be an integer in [1, {self.nstep}], got {self.record_every!r}")

    @property
    def nstep(self) -> int:
        """Number of integration steps, rounded up to a whole number of record intervals."""
        n = int(math.ceil(self.duration / self.timestep - 1e-9))
        k = self.record_every if isinstance(self.record_every, int) and self.record_every > 0 else 1
        return int(math.ceil(n / k) * k)

    @property
    def nrec(self) -> int:
        return self.nstep // self.record_every

    def model(self) -> model_lib.LegModel:
        return model_lib.build(self.anthropometry, self.ligament_set, self.ankle_locked, self.frontend,
                               float(self.timestep), SETUP_BODY.get(self.setup, "limb"), self.impact_side)

    @property
    def hip_height(self) -> float:
        return C.ANTHROPOMETRIES[self.anthropometry].hip_height
