"""Quickstart: the seed-004 isolated lower limb with 0-7 kg buttock mass against one front-end.

The Chinese 50th-percentile male limb (seed 004) is launched at 40 km/h into the fixed Shape 1
front-end, once per buttock mass, in one batched sweep, on the default parameter set
(``seed004_fullbody``: front-end and bone inputs fitted to seed 004's full-body rows, never to these
isolated rows, so every number here is a prediction).  The table puts seed 004's Table A1 (isolated
limb, same masses) next to ours, with the relative error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mjxleg.constants import AnthropometryName, FrontendName
from mjxleg.model import params as P
from mjxleg.model import paramsets, published
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup
from mjxleg.sweeps import runner
from mjxleg.viz.worker import FigureWorker

DESCRIPTION = "isolated Chinese 50th-male limb, buttock mass 0-7 kg, Shape 1 front-end at 40 km/h (seed 004)"
COLUMNS = ["butt_mass_kg", *published.SEED004_METRICS, "status"]


SCENARIO_SET = paramsets.DEFAULT


def scenario(quick: bool = False) -> Scenario:
    return Scenario(anthropometry=AnthropometryName.CN50M, setup=Setup.ISOLATED, frontend=FrontendName.SHAPE1,
                    duration=0.010 if quick else 0.050, param_set=SCENARIO_SET)


def masses(quick: bool = False) -> np.ndarray:
    return np.array([0.0, 7.0]) if quick else np.arange(0.0, 8.0, 1.0)


def render_plan(quick: bool = False):
    """``mjxleg render quickstart --variant N``: variant N is buttock mass ``masses()[N]``."""
    return scenario(quick), pd.DataFrame({"butt_mass": masses(quick)}), P.default_params("shape1")


def run(out_dir: Path, *, quick: bool = False, chunk_size: int = 8) -> pd.DataFrame:
    # the figure worker starts now and imports matplotlib on the other core while the sweep runs
    with FigureWorker() as worker:
        df = runner.sweep(scenario(quick).batched(chunk_size if not quick else 2), {"butt_mass": masses(quick)})
        ref = published.seed004_tables()
        ref = ref[(ref["shape"] == "shape1") & (ref["model"] == "isolated")].set_index("butt_mass_kg")
        worker.draw("ours_vs_reference", **_figure(df, ref, out_dir / "quickstart.png"))
        df.to_csv(out_dir / "summary.csv", index=False)
        df.to_parquet(out_dir / "summary.parquet", index=False)
        comp = df[COLUMNS].copy()
        for col in published.SEED004_METRICS:
            pub = ref[col].reindex(comp["butt_mass_kg"]).to_numpy()
            comp[f"{col}_seed004"] = pub
            comp[f"{col}_relerr_pct"] = 100.0 * (comp[col] - pub) / pub
        comp.to_csv(out_dir / "comparison_seed004.csv", index=False)
        _print_table(comp)
    return df


def _print_table(comp: pd.DataFrame) -> None:
    show = ["butt_mass_kg", "femur_mid_moment_Nm", "femur_mid_moment_Nm_seed004", "tibia_up_moment_Nm",
            "tibia_up_moment_Nm_seed004", "mcl_elongation_mm", "mcl_elongation_mm_seed004",
            "acl_elongation_mm", "acl_elongation_mm_seed004", "status"]
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print("Quickstart: isolated limb vs seed 004 Table A1 (Shape 1); ours | published")
        print(comp[show].round(1).to_string(index=False))
        err = comp[[c for c in comp.columns if c.endswith("_relerr_pct")]].abs()
        moments = [f"{c}_relerr_pct" for c in published.SEED004_METRICS if c.endswith("_Nm")]
        print(f"parameter set: {SCENARIO_SET} (mjxleg.model.paramsets; fitted to seed 004's full-body rows only)")
        print(f"mean |relative error| against Table A1 over all 10 metrics: {np.nanmean(err.to_numpy()):.0f} %")
        print(f"mean |relative error| over the 7 bone moments: {np.nanmean(err[moments].to_numpy()):.0f} %; "
              f"over the 3 ligament elongations: {np.nanmean(err.drop(columns=moments).to_numpy()):.0f} %")


def _figure(df: pd.DataFrame, ref: pd.DataFrame, path: Path) -> dict:
    """The arguments of :func:`mjxleg.viz.figures.ours_vs_reference` for ``quickstart.png``."""
    groups = [("Femur moments [N m]", published.SEED004_METRICS[0:3]),
              ("Tibia moments [N m]", published.SEED004_METRICS[6:10]),
              ("Ligament elongation [mm]", published.SEED004_METRICS[3:6])]
    cols = [c for _, group in groups for c in group]
    return dict(
        path=str(path), x=df["butt_mass_kg"].to_numpy(), ours={c: df[c].to_numpy() for c in cols},
        x_ref=ref.index.to_numpy(), ref={c: ref[c].to_numpy() for c in cols},
        panels=[(title, [(c.rsplit("_", 1)[0].replace("_moment", "").replace("_elongation", ""), c)
                         for c in group]) for title, group in groups],
        xlabel="buttock mass [kg]", title="Isolated limb, Shape 1 front-end, 40 km/h: mjxleg vs seed 004 Table A1",
        ref_label="seed 004 FE",
        # fixed margins for this 15 x 4.5 in layout: tight_layout() drew the figure once more (0.3-0.5 s here)
        margins=dict(left=0.04, right=0.99, bottom=0.11, top=0.88, wspace=0.16))
