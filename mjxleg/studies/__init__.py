"""Registry of the named studies run by ``mjxleg run <study> --out DIR``, one module per study.

Each study module defines ``DESCRIPTION`` (one line) and ``run(out_dir: Path, *, quick: bool = False)
-> pandas.DataFrame``, which writes ``summary.csv``, ``summary.parquet`` and its plots into ``out_dir``
and returns the summary.  ``quick=True`` runs a reduced version (used by the tests).  A study may also
define ``render_plan(quick) -> (Scenario, variant table, base Params)``, the variants ``mjxleg render``
can picture (:func:`render_variant`).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import ModuleType
from typing import Sequence

import numpy as np

from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.viz import render

STUDY_NAMES = ("quickstart", "buttock_mass", "kajzer", "bunketorp1983", "knee_criteria", "bumper_height",
               "seed004_fit", "components")


class _Studies(Mapping):
    """Study name -> its module (``mjxleg.studies.<name>``), imported when it is first looked up: a run imports
    its own study only (the fits' modules import scipy.optimize and optax, 0.8 s of a warm quickstart)."""

    def __getitem__(self, name: str) -> ModuleType:
        if name not in STUDY_NAMES:
            raise KeyError(name)
        return importlib.import_module(f"{__name__}.{name}")

    def __iter__(self) -> Iterator[str]:
        return iter(STUDY_NAMES)

    def __len__(self) -> int:
        return len(STUDY_NAMES)


STUDIES: Mapping[str, ModuleType] = _Studies()


def describe() -> dict[str, str]:
    """Study name -> its one-line description."""
    return {name: mod.DESCRIPTION for name, mod in STUDIES.items()}


def run(name: str, out_dir: str | Path, **kw):
    """Run the study ``name`` into ``out_dir``."""
    if name not in STUDIES:
        raise ParamError(f"unknown study {name!r}; known: {', '.join(sorted(STUDIES))}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return STUDIES[name].run(out, **kw)


def plan_of(target: str, quick: bool = False) -> tuple[Scenario, "object", P.Params]:
    """(scenario, variant table, base Params) of a named study or a study configuration (.toml)."""
    import pandas as pd

    from mjxleg.sweeps import config as config_lib

    if target.endswith(".toml") or Path(target).is_file():
        cfg = config_lib.load_config(target)
        return cfg.scenario, cfg.plan, cfg.base_params()
    if target not in STUDIES:
        raise ParamError(f"unknown study or config {target!r}: give a .toml file or one of "
                         f"{', '.join(sorted(STUDIES))}")
    mod = STUDIES[target]
    if not hasattr(mod, "render_plan"):
        raise ParamError(f"study {target!r} has no renderable variants")
    sc, plan, base = mod.render_plan(quick)
    return sc, pd.DataFrame(plan), base


def render_variant(target: str, variant: int, out_dir, *, times_ms: Sequence[float] = render.STRIP_TIMES_MS,
                   gif: bool = True, quick: bool = False, width: int = render.FRAME_WIDTH,
                   height: int = render.FRAME_HEIGHT) -> dict:
    """Render variant ``variant`` of a study or config: ``strip.png`` (and ``impact.gif``) in ``out_dir``.

    Returns:
      {"strip": Path, "gif": Path or None, "variant": row of the plan (dict), "status": str}.
    """
    sc, plan, base = plan_of(target, quick)
    n = len(plan)
    if not (isinstance(variant, (int, np.integer)) and 0 <= variant < n):
        raise ParamError(f"variant must be an integer in [0, {n - 1}] ({target} has {n} variants), got {variant!r}")
    row = {k: float(v) for k, v in plan.iloc[int(variant)].items()}
    times = [t for t in times_ms if t <= 1e3 * sc.duration + 1e-9]
    if not times:
        raise ParamError(f"times_ms: none of {list(times_ms)} ms lies within the duration {1e3 * sc.duration:g} ms")
    render.check_frame_size(sc.model().mj, width, height)   # before the simulation, not after it
    traj = render.trajectory(sc, base.replace(**row))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = {"strip": render.strip(traj, out / "strip.png", times, width=width, height=height), "gif": None,
           "variant": row, "status": str(traj.row["status"])}
    if gif:
        res["gif"] = render.animation(traj, out / "impact.gif", width=width // 2 * 2, height=height // 2 * 2)
    return res
