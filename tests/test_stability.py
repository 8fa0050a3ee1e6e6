"""Issue 35, point 5: a random sweep over the declared ranges of the isolated limb's inputs (``sweeps.explore``).

Reference: the declared ranges themselves (``params.RANGES``), drawn as ``explore.random_plan`` draws them (fixed
seed 0), 256 variants, the isolated limb into Shape 1 at the default timestep.  Tolerances: at least ``MIN_OK`` of
the variants end ``ok`` (issue 35's goal), at most ``MAX_NUMERICAL`` end ``nan`` or ``exploded`` (the integration
failing), and every variant that is not ``ok`` names its cause and a remedy in its status.  Measured: 238 of 256
``ok`` on seed 0 (93 %); the other 18 are ``penetration`` (17 a front-end part scaled to x0.01-x0.11 at 37-60 km/h,
1 the condyles), flags of the answer, not of the integration
(docs/performance.md#stability-over-the-declared-ranges)."""

import numpy as np
import pytest

import mjxleg
from mjxleg.sweeps import explore

N_VARIANTS = 256
SEED = 0
MIN_OK = 0.90            # issue 35, acceptance 5 (measured: 238 of 256, seed 0)
MAX_NUMERICAL = 0.02     # at most 2 % nan or exploded (measured: 0 of 256, seed 0)
REMEDIES = ("try ", "raise ", "lower ")


@pytest.mark.slow
def test_random_sweep_over_the_declared_ranges():
    sc = mjxleg.Scenario(frontend="shape1", batch_size=64)
    plan = explore.random_plan(sc, N_VARIANTS, SEED)
    assert list(plan.columns) == list(explore.isolated_inputs())
    df = mjxleg.sweep(sc, plan, progress=False)
    kind = df["status"].str.split(":").str[0]
    numerical = kind.isin(["nan", "exploded"]).mean()
    print(f"random sweep, {N_VARIANTS} variants: " + ", ".join(f"{k} {v}" for k, v in kind.value_counts().items()))
    assert numerical <= MAX_NUMERICAL, df.loc[kind.isin(["nan", "exploded"]), "status"].tolist()
    assert (kind == "ok").mean() >= MIN_OK, kind.value_counts().to_dict()
    failed = df.loc[kind != "ok", "status"]
    assert all(any(r in s for r in REMEDIES) for s in failed), failed.tolist()


def test_random_plan_draws_inside_the_declared_ranges():
    """Every value lies in its range (the hip bound included); wide ranges are drawn log-uniform: their median
    lies near the geometric mean of the ends, not the arithmetic one."""
    from mjxleg.model import params as P

    sc = mjxleg.Scenario()
    plan = explore.random_plan(sc, 2000, 3)
    for f in plan.columns:
        lo, hi, _, incl = P.field_range(f, sc.hip_height)
        x = plan[f].to_numpy()
        assert (x <= hi).all() and ((x >= lo) if incl else (x > lo)).all(), f
    lo, hi = P.RANGES["condyle_stiffness"][:2]
    assert np.median(plan["condyle_stiffness"]) == pytest.approx(np.sqrt(lo * hi), rel=0.2)
    with pytest.raises(mjxleg.ParamError, match="n must be"):
        explore.random_plan(sc, 0)
