"""The Scenario's vocabulary: the closed sets of names its fields take, each declared once, here.

Each set is a :class:`mjxleg.constants.Choice` (a ``StrEnum``): a member is its string (``Setup.KAJZER ==
"kajzer"``, ``f"{Setup.KAJZER}"`` is ``kajzer``), so code writes the member while configuration files, tables,
cache keys and messages keep the strings.  The anthropometries and front-ends are named in ``constants``,
next to their tables (``constants.AnthropometryName``, ``constants.FrontendName``); the parameter sets are the
files of ``mjxleg.model.paramsets``.  ``mjxleg.model.scenario`` says which field takes which set
(``scenario.CHOICES``); ``build``, ``anatomy``, the physics and the TOML schema read them from here.  This
module sits below ``build`` and ``anatomy``, which ``scenario`` imports, so all three can read it.
"""

from __future__ import annotations

from mjxleg.constants import Choice
from mjxleg.errors import ParamError


class Setup(Choice):
    """What is simulated (``Scenario.setup``; ``mjxleg.model.build`` has one builder each)."""

    ISOLATED = "isolated"     # seed 004: the limb and its buttock mass launched at a fixed front-end, no ground
    STANDING = "standing"     # the limb standing on the ground, struck by a moving vehicle (the Bunketorp rig)
    FULL_BODY = "full_body"   # the pedestrian: both legs, pelvis, torso and head
    KAJZER = "kajzer"         # seed 002 Fig. 1: the leg hanging from a fixed torso, struck by an impactor


class LigamentSet(Choice):
    """The knee-ligament geometry and properties (``mjxleg.model.anatomy.ligament_geometry``)."""

    WITTEK2000 = "wittek2000"     # seed 002
    LENHART2015 = "lenhart2015"
    VIVAPLUS = "vivaplus"         # VIVA+'s ACL, PCL, LCL and MCL on Lenhart 2015's lines; its other bundles Lenhart's


class Flesh(Choice):
    """How the flesh of the thigh and the shank moves (``mjxleg.model.build``)."""

    RIGID = "rigid"           # all of each bone piece's mass moves with the bone
    WOBBLING = "wobbling"     # constants.WOBBLING_MASS_FRACTION of it on a lateral spring-damper per piece


class Side(Choice):
    """A side of the leg: the side the front-end strikes (``Scenario.impact_side``), a condyle's side."""

    LATERAL = "lateral"
    MEDIAL = "medial"


class Fracture(Choice):
    """The bone failure law of every bending section (``mjxleg.physics.fracture``)."""

    NONE = "none"                       # intact bones
    FORCE_DURATION = "force_duration"   # seed 000's time-to-fracture criterion
    MOMENT = "moment"                   # a section moment threshold


class Engine(Choice):
    """The rollout's rigid-body dynamics: ``mjxleg.physics.dynamics``, or MJX's own step."""

    TREE = "tree"
    MJX = "mjx"


def impact_sides(setup: str) -> tuple[str, ...]:
    """The impact sides a setup allows: both for the Kajzer rig (its mirrored leg), else lateral only."""
    return Side.values() if setup == Setup.KAJZER else (Side.LATERAL.value,)


def check_impact_side(setup: str, impact_side) -> str:
    """``impact_side`` as a plain string if ``setup`` allows it.

    Raises:
      ParamError: naming the field and the sides the setup allows.
    """
    sides = impact_sides(setup)
    if not (isinstance(impact_side, str) and impact_side in sides):
        raise ParamError(f"impact_side must be one of {sides} for setup {setup!r}, got {impact_side!r}; "
                         f"{Side.MEDIAL.value!r} only for setup {Setup.KAJZER.value!r}")
    return str(impact_side)


__all__ = ["Engine", "Flesh", "Fracture", "LigamentSet", "Setup", "Side", "check_impact_side", "impact_sides"]
