"""Published reference values transcribed into the package data (``mjxleg/model/data``) (with their sources)."""

from __future__ import annotations

import pandas as pd

from mjxleg.model import data

SEED004_METRICS = ("femur_up_moment_Nm", "femur_mid_moment_Nm", "femur_low_moment_Nm",
                   "mcl_elongation_mm", "acl_elongation_mm", "pcl_elongation_mm",
                   "tibia_up_moment_Nm", "tibia_midup_moment_Nm", "tibia_midlow_moment_Nm",
                   "tibia_low_moment_Nm")
SEED004_TOLERANCE = 0.20  # seed 004 Sec. 4.2: "predicted relative errors of injury parameters within 20%"


def seed004_tables() -> pd.DataFrame:
    """Seed 004 Tables A1 (shape1) and A2 (shape2): peak metrics of the full body and of the
    isolated limb with 0-7 kg buttock mass.  Columns: shape, model, butt_mass_kg, the 10 metrics."""
    return pd.read_csv(data.path("seed004_tables_A1_A2.csv"), comment="#")


def seed004_optimal_mass() -> pd.DataFrame:
    """Seed 004 Fig. 14: optimal buttock mass of the isolated limb per front-end shape.

    Columns: shape (shape0..shape3), bleh_mm (bonnet-leading-edge height: 609, 664, 754, 869 mm),
    optimal_mass_kg (0.5, 1, 3, 6 kg).  The values come from the seed's text (Sec. 4.1-4.2), not
    read off the figure; the seed fits no law to them.  Provenance per row: the CSV's header.
    """
    return pd.read_csv(data.path("seed004_fig14_optimal_mass.csv"), comment="#")


def seed002_table2() -> pd.DataFrame:
    """Seed 002 Table 2: time of initial injury in Kajzer's tests (min, max, mean T_A) and the two
    validation windows, per rig and speed, with the seed model's own first rupture where the text
    gives it.  Columns: rig, speed_kmh, injury_min_ms, injury_max_ms, t_a_ms, window_all_ms,
    window_ligament_ms, seed_model_first_rupture, seed_model_rupture_ms."""
    return pd.read_csv(data.path("seed002_table2.csv"), comment="#")
