"""Published reference values transcribed into the package data (``mjxleg/model/data``) (with their sources)."""

from __future__ import annotations

import pandas as pd

from mjxleg.constants import FrontendName
from mjxleg.model import data

# the columns of a table of relative errors against a reference (seed 004 Eq. (1)): one per metric, and their mean
RELERR_PREFIX = "relerr_"
MEAN_COLUMN = "mean_relerr"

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

    Example:
      >>> seed004_optimal_mass()[["shape", "bleh_mm", "optimal_mass_kg"]].to_numpy().tolist()
      [['shape0', 609, 0.5], ['shape1', 664, 1.0], ['shape2', 754, 3.0], ['shape3', 869, 6.0]]
    """
    return pd.read_csv(data.path("seed004_fig14_optimal_mass.csv"), comment="#")


def seed002_table2() -> pd.DataFrame:
    """Seed 002 Table 2: time of initial injury in Kajzer's tests (min, max, mean T_A) and the two
    validation windows, per rig and speed, with the seed model's own first rupture where the text
    gives it.  Columns: rig, speed_kmh, injury_min_ms, injury_max_ms, t_a_ms, window_all_ms,
    window_ligament_ms, seed_model_first_rupture, seed_model_rupture_ms."""
    return pd.read_csv(data.path("seed002_table2.csv"), comment="#")


SEED000_TABLE_FILE = "seed000_bunketorp.csv"
SEED000_TESTS_FILE = "seed000_bunketorp_tests.csv"


# ----------------------------------------------------------------------------------------------
# Seed 000 (the breakable-leg model): Bunketorp's car-front tests, Tables 2-6
# ----------------------------------------------------------------------------------------------
def seed000_table() -> pd.DataFrame:
    """Seed 000 Tables 2-6, one row per configuration (the order of ``rigs.bunketorp.CONFIGURATIONS``).

    Columns: ``configuration``, ``bumper_type``, ``bumper_level_mm``, ``hood_edge_level_mm`` (Table 2);
    ``peak_force_test_kN`` (mean of 5 tests), ``peak_force_seed_kN`` (the seed's simulation) (Table 3);
    ``peak_accel_test_g``, ``peak_accel_seed_g`` (Table 4); ``condyle_medial_force_seed_kN``,
    ``condyle_lateral_force_seed_kN`` (Table 5); ``mcl_strain_seed_pct`` (with ``mcl_strain_seed_relation``:
    ``">"`` for the rigid-high ">20"), ``acl_strain_seed_pct``, ``pcl_strain_seed_pct`` (Table 6).
    """
    return pd.read_csv(data.path(SEED000_TABLE_FILE), comment="#")


SEED000_AIS_CODES = {"0": 0, "1": 1, "2": 2, "3-": 3, "3": 3}  # seed 000 Table 1: "3-" is reported as AIS 3
SEED000_TEST_AIS_COLUMNS = ("condyle_medial_ais", "condyle_lateral_ais", "mcl_ais", "acl_ais", "pcl_ais")


def seed000_tests() -> pd.DataFrame:
    """Seed 000 Tables 5 and 6: damage in each of the 5 tests per configuration.

    Columns: ``configuration``, ``test`` (1-5); for each of ``SEED000_TEST_AIS_COLUMNS`` the code as printed
    (``<col>_code``: "0", "2", "3-", "3") and its AIS number (``<col>``: "3-" counts as 3); ``bone_damage``
    ("(3)" lateral condyle fracture, "[3]" tibial fracture, "" none) and ``tibia_fractured`` (bool).
    """
    df = pd.read_csv(data.path(SEED000_TESTS_FILE), comment="#", dtype=str, keep_default_na=False)
    df["test"] = df["test"].astype(int)
    for col in SEED000_TEST_AIS_COLUMNS:
        df[f"{col}_code"] = df[col]
        df[col] = df[col].map(SEED000_AIS_CODES).astype(int)
    df["tibia_fractured"] = df["bone_damage"] == "[3]"
    return df


IVARSSON_DIR = "ivarsson2009_femur"
IVARSSON_CHANNELS = {"force": "Ivarsson_et_al_2009_impactor_force.csv",
                     "displacement": "Ivarsson_et_al_2009_impactor_displacement.csv",
                     "axial_force": "Ivarsson_et_al_2009_axial_force.csv"}


def ivarsson2009_setup() -> pd.DataFrame:
    """The 23 male tests of Ivarsson et al. 2009 (femoral shaft, Stapp 53) as the SAFER HBM v11 validation runs
    them: test, subject, age, sex, mode (``combined`` or ``bending``), direction (AP/PA), free_length_mm
    (between the potting cups) and rating_start_ms (SAFER's ISO/TS 18571 window start)."""
    return pd.read_csv(data.path("ivarsson2009_setup.csv"), comment="#", dtype={"test": str})


def ivarsson2009_channel(channel: str) -> pd.DataFrame:
    """One channel of the Ivarsson et al. 2009 time histories (SAFER's digitisation, ``../shared/data``), in SI:
    column ``time_s`` and one column per test id.  ``channel``: ``force`` (impactor force, N),
    ``displacement`` (impactor displacement, m; the files give mm) or ``axial_force`` (preload, N)."""
    if channel not in IVARSSON_CHANNELS:
        raise ValueError(f"channel must be one of {tuple(IVARSSON_CHANNELS)}, got {channel!r}")
    df = pd.read_csv(data.path(IVARSSON_DIR, IVARSSON_CHANNELS[channel]), sep=";", skiprows=1)
    scale = 1e-3 if channel == "displacement" else 1e3     # mm -> m; kN -> N
    out = df.drop(columns="Time") * scale
    out.insert(0, "time_s", df["Time"] * 1e-3)
    return out


def ivarsson2009_foam() -> pd.DataFrame:
    """SAFER's nominal stress-strain curve of the Ivarsson 2009 foam pad: columns strain, stress_MPa."""
    return pd.read_csv(data.path("ivarsson2009_foam.csv"), comment="#")


# Seed 004 Sec. 4.1: the full body's MCL "breaks ... at 20 ms" (Shape 1) and "at about 22.5 ms" (Shape 2).
SEED004_MCL_RUPTURE_TIME = {FrontendName.SHAPE1.value: 0.020, FrontendName.SHAPE2.value: 0.0225}   # s
SEED004_MCL_RUPTURE_SOURCE = ("seed 004 (Ma et al. 2020) Sec. 4.1: full-body MCL rupture at 20 ms (Shape 1), 22.5 ms "
                              "(Shape 2)")


def ivarsson2009_corridors() -> pd.DataFrame:
    """ARCGen response corridors of the Ivarsson 2009 male tests (``tests/data/make_ivarsson_corridors.py``):
    columns mode (``bending``, ``combined``), curve (``average``, ``inner``, ``outer``), point, time_ms (from
    contact onset), force_kN."""
    return pd.read_csv(data.path("ivarsson2009_corridors.csv"), comment="#")
