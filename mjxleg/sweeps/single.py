"""One simulation: ``simulate`` and its ``SimResult``."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import pandas as pd

from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.sweeps import chunks, results


@dataclasses.dataclass
class SimResult:
    """One simulated variant.

    Attributes:
      metrics: SI scalar metrics (``rollout.finalize`` keys).
      records: recorded channels, each ``(nrec, ...)``, plus ``time`` (s).
      row: the tidy row (edge units) as a pandas Series, with ``status``.
    """

    metrics: dict
    records: dict
    row: pd.Series

    @property
    def status(self) -> str:
        return self.row["status"]


def params_from(scenario: Scenario, params: P.Params | Mapping[str, Any] | None, overrides) -> P.Params:
    p = P.from_spec(scenario.frontend, params, "params", scenario.param_set)
    if overrides:
        p = p.replace(**overrides)
    return P.validate(p, scenario.hip_height)


def simulate(scenario: Scenario | None = None, params=None, **overrides) -> SimResult:
    """Simulate one impact.

    Args:
      scenario: static structure (default ``Scenario()``: isolated US 50th male leg, shape1).
      params: a ``Params``, a mapping of parameter overrides, or None for the defaults.
      **overrides: further parameter overrides (SI units), e.g. ``butt_mass=3.0``.

    Returns:
      A :class:`SimResult`.

    Raises:
      ParamError: an unknown name or a value out of its allowed range.

    Example:
      >>> r = simulate(Scenario(duration=0.02), butt_mass=2.0)   # doctest: +SKIP
      >>> r.row["femur_mid_moment_Nm"]                           # doctest: +SKIP
    """
    scenario = scenario or Scenario()
    p = params_from(scenario, params, overrides)
    batch = P.broadcast(p, 1)
    metrics, recs = chunks.run_blocks(scenario, batch)   # a block of the scenario's batched program: one compile
    df = results.rows(batch, metrics, results.scenario_defaults(scenario.frontend, scenario.param_set))
    m = {k: float(v[0]) for k, v in metrics.items()}
    r = {k: v[0] for k, v in recs.items()}
    return SimResult(m, r, df.iloc[0])
