"""mjxleg: batched, differentiable pedestrian lower-limb impact simulation in JAX, checked against MuJoCo C.

Quick use::

    import mjxleg
    mjxleg.enable_caches()   # optional: compile once per shape across processes (the CLI does this)
    r = mjxleg.simulate(mjxleg.Scenario(), butt_mass=2.0)
    df = mjxleg.sweep(mjxleg.Scenario(), {"butt_mass": [0.0, 1.0, 2.0]})

Importing mjxleg changes nothing in the process: no environment variable, no JAX setting, no
stream and no matplotlib backend.  The public names below load their subpackage on first use
(PEP 562), so ``import mjxleg`` itself imports neither JAX nor MuJoCo; the persistent caches are
turned on only by :func:`enable_caches`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

_EXPORTS = {  # public name -> the module that defines it
    "CalibrationResult": "mjxleg.calibration.gradient",
    "calibrate": "mjxleg.calibration.gradient",
    "ParamError": "mjxleg.errors",
    "Params": "mjxleg.model.params",
    "default_params": "mjxleg.model.params",
    "make_params": "mjxleg.model.params",
    "Scenario": "mjxleg.model.scenario",
    "cache_info": "mjxleg.rollout.tracecache",
    "clear_caches": "mjxleg.rollout.tracecache",
    "enable_caches": "mjxleg.rollout.tracecache",
    "load": "mjxleg.sweeps.results",
    "sweep": "mjxleg.sweeps.runner",
    "SimResult": "mjxleg.sweeps.single",
    "simulate": "mjxleg.sweeps.single",
}
__all__ = ["CalibrationResult", "ParamError", "Params", "Scenario", "SimResult", "cache_info", "calibrate",
           "clear_caches", "constants", "default_params", "enable_caches", "load", "make_params", "simulate",
           "sweep"]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name == "constants":
        value = importlib.import_module("mjxleg.constants")
    else:
        raise AttributeError(f"module 'mjxleg' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from mjxleg import constants
    from mjxleg.calibration.gradient import CalibrationResult, calibrate
    from mjxleg.errors import ParamError
    from mjxleg.model.params import Params, default_params, make_params
    from mjxleg.model.scenario import Scenario
    from mjxleg.rollout.tracecache import cache_info, clear_caches, enable_caches
    from mjxleg.sweeps.results import load
    from mjxleg.sweeps.runner import sweep
    from mjxleg.sweeps.single import SimResult, simulate
