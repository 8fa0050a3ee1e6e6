"""Named parameter sets: calibrated values of ``Params`` fields, each with its provenance.

A parameter set overrides some ``Params`` fields of ``params.default_params``.  The human is fitted to the
human's references and the car to the car's, so a set holds one of two *scopes*:

* ``"human"``: a property of the body model (e.g. ``bone_stiffness_scale``); it applies wherever
  ``default_params`` is used, the Kajzer and Bunketorp rigs included;
* ``"seed004_frontend"``: a property of seed 004's front-end bucks (Shapes 0-3, which share one
  structure stiffness, seed 004 Sec. 2.2: Shape 2 was scaled from Shape 1 "to maintain the
  equivalent front-end stiffness"); rigs with front-ends of their own (Kajzer impactor, Bunketorp
  car) ask for ``scopes=("human",)``.

A car set *cites* the human set it was fitted with (its ``human_set``) and holds no human entry of its own;
selecting the car set selects both.  The sets:

* ``"assumed"``: no override.  Every value is the one in ``mjxleg.constants``, many of them
  marked ``ASSUMPTION`` there (the model as it was before any fit).
* ``"pmhs_components"`` (human): the bone flexural-rigidity scale fitted by the study ``components`` to
  the pure-bending femur tests of Ivarsson et al. 2009 (PMHS), through the calibration API.
* ``"seed004_fullbody"`` (the default; car, citing ``pmhs_components``): the front-end force scales and
  damping fitted by the study ``seed004_fit`` to the full-body columns of seed 004 Tables A1/A2, with the
  human fixed.

Each file (``mjxleg/model/data/paramsets/<name>.json``) records, for each value, its start, bounds, unit and
source, and for the whole fit the reference and its columns, the loss, steps, starts, the cost and the git
revision of the fit.  A set is selected by name: ``Scenario(param_set=...)`` (the TOML key ``param_set``),
``params.default_params(frontend, param_set=...)``.  The values are never tuned by hand: the studies write
the files from a fresh calibration.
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
HUMAN = "human"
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
    human_set: str | None = None   # the human set a car set was fitted with (its human entries apply first)

    def overrides(self, scopes: tuple = SCOPES) -> dict:
        """``{field: value}`` of the entries whose scope is in ``scopes``, the cited human set's included."""
        bad = set(scopes) - set(SCOPES)
        if bad:
            raise ParamError(f"scopes must be a subset of {SCOPES}, got {sorted(bad)}")
        out = load(self.human_set).overrides(scopes) if self.human_set else {}
        out.update({e.name: e.value for e in self.entries if e.scope in scopes})
        return out

    def to_json(self) -> str:
        d = {"name": self.name, "description": self.description}
        if self.human_set:
            d["human_set"] = self.human_set
        d.update(entries=[dataclasses.asdict(e) for e in self.entries], provenance=dict(self.provenance))
        return json.dumps(d, indent=2, sort_keys=False) + "\n"


def _files():
    return data.path(_DATA)


def names() -> tuple:
    """Every selectable set: ``"assumed"`` and each file of the package's ``data/paramsets``.

    Example:
      >>> names()
      ('assumed', 'pmhs_components', 'seed004_fullbody')
    """
    found = sorted(p.name[:-5] for p in _files().iterdir() if p.name.endswith(".json"))
    return (ASSUMED, *found)


def from_json(text: str) -> ParamSet:
    d = json.loads(text)
    entries = tuple(Entry(**e) for e in d["entries"])
    for e in entries:
        if e.scope not in SCOPES:
            raise ParamError(f"parameter set {d['name']!r}: entry {e.name!r} has scope {e.scope!r}; allowed {SCOPES}")
    human = d.get("human_set")
    if human is not None:
        if any(e.scope == HUMAN for e in entries):
            raise ParamError(f"parameter set {d['name']!r} cites the human set {human!r} and must hold no human "
                             f"entry of its own")
        cited = load(human)
        if any(e.scope != HUMAN for e in cited.entries) or cited.human_set:
            raise ParamError(f"parameter set {d['name']!r} cites {human!r}, which is not a human set")
    return ParamSet(name=d["name"], description=d["description"], entries=entries, provenance=d["provenance"],
                    human_set=human)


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
