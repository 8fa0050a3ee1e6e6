"""Registry of the named studies run by ``mjxleg run <study> --out DIR``.

Each study is a function ``run(out_dir: Path, *, quick: bool = False) -> pandas.DataFrame`` that
writes ``summary.csv``, ``summary.parquet`` and its plots into ``out_dir`` and returns the
summary.  ``quick=True`` runs a reduced version (used by the tests).  A study may also define
``render_plan(quick) -> (Scenario, variant table, base Params)``, the variants ``mjxleg render``
can picture.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from ..errors import ParamError
from . import bumper_height, bunketorp1983, buttock_mass, kajzer, knee_criteria, quickstart, seed004_fit

STUDIES: dict[str, tuple[Callable, str]] = {
    "quickstart": (quickstart.run, quickstart.DESCRIPTION),
    "buttock_mass": (buttock_mass.run, buttock_mass.DESCRIPTION),
    "kajzer": (kajzer.run, kajzer.DESCRIPTION),
    "bunketorp1983": (bunketorp1983.run, bunketorp1983.DESCRIPTION),
    "knee_criteria": (knee_criteria.run, knee_criteria.DESCRIPTION),
    "bumper_height": (bumper_height.run, bumper_height.DESCRIPTION),
    "seed004_fit": (seed004_fit.run, seed004_fit.DESCRIPTION),
}
MODULES = {"quickstart": quickstart, "buttock_mass": buttock_mass, "kajzer": kajzer, "bunketorp1983": bunketorp1983,
           "knee_criteria": knee_criteria, "bumper_height": bumper_height, "seed004_fit": seed004_fit}


def run(name: str, out_dir: str | Path, **kw):
    """Run the study ``name`` into ``out_dir``."""
    if name not in STUDIES:
        raise ParamError(f"unknown study {name!r}; known: {', '.join(sorted(STUDIES))}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return STUDIES[name][0](out, **kw)
