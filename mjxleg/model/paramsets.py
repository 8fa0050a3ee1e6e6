"""Named parameter sets: calibrated values of ``Params`` fields, each with its provenance.

A parameter set overrides some ``Params`` fields of ``params.default_params``.  Two sets exist:

* ``"assumed"``: no override.  Every value is the one in ``mjxleg.constants``, many of them
  marked ``ASSUMPTION`` there (the model as it was before any fit).
* ``"seed004_fullbody"`` (the default): the front-end force scales and the bone flexural-rigidity
  scale fitted by ``mjxleg.calibrate`` to the full-body columns of seed 004 Tables A1/A2 (study
  ``seed004_fit``).  The file ``mjxleg/model/data/paramsets/seed004_fullbody.json`` records, for each
  value, its start, bounds, unit and source, and for the whole fit the reference and its columns,
  the loss, steps, starts, the cost and the git revision of the fit.

Each entry has a *scope*:

* ``"human"``: a property of the body model (e.g. ``bone_stiffness_scale``); it applies wherever
  ``default_params`` is used, the Kajzer and Bunketorp rigs included;
* ``"seed004_frontend"``: a property of seed 004's front-end bucks (Shapes 0-3, which share one
  structure stiffness, seed 004 Sec. 2.2: Shape 2 was scaled from Shape 1 "to maintain the
  equivalent front-end stiffness"); rigs with front-ends of their own (Kajzer impactor, Bunketorp
  car) ask for ``scopes=("human",)``.

A set is selected by name: ``Scenario(param_set=...)``, ``params.default_params(frontend,
param_set=...)``, or ``mjxleg.simulate(..., )`` through its scenario.  The values are never tuned
by hand: ``mjxleg run seed004_fit`` rewrites the file from a fresh calibration.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path
from typing import Any, Mapping

from mjxleg.errors import ParamError
from mjxleg.model import data

DEFAULT = "seed004_fullbody"
ASSUMED = "assumed"
SCOPES = ("human", "seed004_frontend")
_DATA = "paramsets"


@dataclasses.dataclass(frozen=True)
class Entry:
    """One fitted value: ``name`` is a ``Params`` field, ``value`` its SI value."""

    name: str
    value: float
    unit: str
    scope: str
    start: float
    lower: float
    upper: float
    source: str


@dataclasses.dataclass(frozen=True)
class ParamSet:
    """A named set of ``Params`` overrides with the provenance of the fit that made it."""

    name: str
    description: str
    entries: tuple
    provenance: Mapping[str, Any]

    def overrides(self, scopes: tuple = SCOPES) -> dict:
        """``{field: value}`` of the entries whose scope is in ``scopes``."""
        bad = set(scopes) - set(SCOPES)
        if bad:
            raise ParamError(f"scopes must be a subset of {SCOPES}, got {sorted(bad)}")
        return {e.name: e.value for e in self.entries if e.scope in scopes}

    def to_json(self) -> str:
        return json.dumps({"name": self.name, "description": self.description,
                           "entries": [dataclasses.asdict(e) for e in self.entries],
                           "provenance": dict(self.provenance)}, indent=2, sort_keys=False) + "\n"


def _files():
    return data.path(_DATA)


def names() -> tuple:
    """Every selectable set: ``"assumed"`` and each file of the package's ``data/paramsets``.

    Example:
      >>> names()
      ('assumed', 'seed004_fullbody')
    """
    found = sorted(p.name[:-5] for p in _files().iterdir() if p.name.endswith(".json"))
    return (ASSUMED, *found)


def from_json(text: str) -> ParamSet:
    d = json.loads(text)
    entries = tuple(Entry(**e) for e in d["entries"])
    for e in entries:
        if e.scope not in SCOPES:
            raise ParamError(f"parameter set {d['name']!r}: entry {e.name!r} has scope {e.scope!r}; allowed {SCOPES}")
    return ParamSet(name=d["name"], description=d["description"], entries=entries, provenance=d["provenance"])


@functools.lru_cache(maxsize=16)
def load(name: str = DEFAULT) -> ParamSet:
    """The parameter set ``name`` (see ``names()``).

    Raises:
      ParamError: an unknown name, naming the known ones.
    """
    if not isinstance(name, str):
        raise ParamError(f"param_set must be a string, one of {names()}; got {name!r}")
    if name == ASSUMED:
        return ParamSet(ASSUMED, "every value from mjxleg.constants (no fit)", (), {})
    path = _files().joinpath(f"{name}.json")
    if not path.is_file():
        raise ParamError(f"param_set must be one of {names()}, got {name!r}")
    return from_json(path.read_text())


def data_path(name: str) -> Path:
    """Path of a set's file inside the installed package (where ``seed004_fit --install`` writes)."""
    return Path(str(_files().joinpath(f"{name}.json")))
