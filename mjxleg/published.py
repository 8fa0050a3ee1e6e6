"""Published reference values transcribed into ``assets/`` (with their sources)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

ASSET_DIR = Path(__file__).resolve().parent.parent / "assets"
SEED004_METRICS = ("femur_up_moment_Nm", "femur_mid_moment_Nm", "femur_low_moment_Nm",
                   "mcl_elongation_mm", "acl_elongation_mm", "pcl_elongation_mm",
                   "tibia_up_moment_Nm", "tibia_midup_moment_Nm", "tibia_midlow_moment_Nm",
                   "tibia_low_moment_Nm")


def seed004_tables() -> pd.DataFrame:
    """Seed 004 Tables A1 (shape1) and A2 (shape2): peak metrics of the full body and of the
    isolated limb with 0-7 kg buttock mass.  Columns: shape, model, butt_mass_kg, the 10 metrics."""
    return pd.read_csv(ASSET_DIR / "seed004_tables_A1_A2.csv", comment="#")
