"""Random plans over the declared ranges: the design space as a user exploring it would draw it.

:func:`random_plan` draws each input of ``params.RANGES`` independently: log-uniform where the range starts above
0 and spans more than ``LOG_SPAN`` (×20), uniform otherwise, the bumper and lower-stiffener heights kept below the
hip (``params.field_range``).  It is the plan of the stability check of issue 35 (``tests/test_stability.py``,
slow tier): every variant of a random sweep should run, and one that does not says why in its ``status``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup

LOG_SPAN = 20.0   # definition (issue 35): a range wider than this ratio, starting above 0, is drawn log-uniform

# Inputs the isolated limb does not read (``rollout.step``, ``physics.loads``): it has no vehicle mass (the
# front-end moves at a constant speed), no ground, no Kajzer rig, and its bones do not fracture unless the
# Scenario asks for it (``Scenario.fracture``).
FRACTURE_FIELDS = tuple(f for f in P.SCALAR_FIELDS if "fracture" in f)
NOT_ISOLATED = ("vehicle_mass", "ground_friction", "support_stiffness", "plate_free") + FRACTURE_FIELDS


def isolated_inputs() -> tuple[str, ...]:
    """The ``Params`` scalar fields the isolated limb uses (``SCALAR_FIELDS`` less ``NOT_ISOLATED``)."""
    return tuple(f for f in P.SCALAR_FIELDS if f not in NOT_ISOLATED)


def draw(name: str, n: int, rng: np.random.Generator, hip_height: float | None) -> np.ndarray:
    """``n`` values of input ``name`` over its declared range (see the module docstring); an open lower end is
    never drawn."""
    lo, hi, _, incl = P.field_range(name, hip_height)
    if lo > 0 and hi / lo > LOG_SPAN:
        return np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    x = rng.uniform(lo, hi, n)
    return x if incl else np.where(x == lo, np.nextafter(lo, hi), x)


def random_plan(scenario: Scenario, n: int, seed: int = 0, fields: tuple[str, ...] | None = None) -> pd.DataFrame:
    """A plan of ``n`` variants, each input of ``fields`` (default :func:`isolated_inputs`) drawn independently
    over its declared range (:func:`draw`) from ``numpy.random.default_rng(seed)``, in field order.

    Raises:
      ParamError: ``n < 1``, an unknown field, or a scenario that is not the isolated limb with the default fields.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParamError(f"n must be an integer >= 1, got {n!r}")
    if fields is None:
        if scenario.setup != Setup.ISOLATED:
            raise ParamError(f"the default fields are the isolated limb's; give fields for setup {scenario.setup!r}")
        fields = isolated_inputs()
    bad = [f for f in fields if f not in P.SCALAR_FIELDS]
    if bad:
        raise ParamError(f"unknown parameter {bad[0]!r}; known: {', '.join(P.SCALAR_FIELDS)}")
    rng = np.random.default_rng(seed)
    return pd.DataFrame({f: draw(f, n, rng, scenario.hip_height) for f in fields})
