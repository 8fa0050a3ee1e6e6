"""Device -> host: metrics dicts to tidy pandas rows, with units at the edges (column names).

Only this module (and ``io`` helpers) move data from device to host (design.md, house rule 2).
"""

from __future__ import annotations

import math
from pathlib import Path

import jax
import numpy as np
import pandas as pd

from . import constants as C
from .model import SECTIONS

# Params columns: field -> (column, factor from SI)
PARAM_COLUMNS = {
    "butt_mass": ("butt_mass_kg", 1.0),
    "speed": ("speed_kmh", 3.6),
    "vehicle_mass": ("vehicle_mass_kg", 1.0),
    "bumper_height": ("bumper_height_mm", 1e3),
    "ble_height": ("ble_height_mm", 1e3),
    "lbs_height": ("lbs_height_mm", 1e3),
    "ble_setback": ("ble_setback_mm", 1e3),
    "lbs_setback": ("lbs_setback_mm", 1e3),
    "bumper_stiffness_scale": ("bumper_stiffness_scale", 1.0),
    "ble_stiffness_scale": ("ble_stiffness_scale", 1.0),
    "lbs_stiffness_scale": ("lbs_stiffness_scale", 1.0),
    "frontend_elastic_fraction": ("frontend_elastic_fraction", 1.0),
    "frontend_damping": ("frontend_damping_Nspm", 1.0),
    "car_friction": ("car_friction", 1.0),
    "ground_friction": ("ground_friction", 1.0),
    "lig_stiffness_scale": ("lig_stiffness_scale", 1.0),
    "lig_damping": ("lig_damping_Nspm", 1.0),
    "lig_rupture_strain": ("lig_rupture_strain_pct", 100.0),
    "lig_toe_strain": ("lig_toe_strain_pct", 100.0),
    "damage_width": ("damage_width_pct", 100.0),
    "condyle_stiffness": ("condyle_stiffness_Npmm", 1e-3),
    "condyle_damping": ("condyle_damping_Nspm", 1.0),
    "bone_stiffness_scale": ("bone_stiffness_scale", 1.0),
}

# ligament keys in the metrics -> column prefix.  MCL is the superficial (anterior) MCL, as the
# MCL of seed 004; PMCL is the posterior oblique part.
LIGAMENT_COLUMNS = {"amcl": "mcl", "acl": "acl", "pcl": "pcl", "lcl": "lcl", "pmcl": "pmcl"}


def _metric_columns() -> dict:
    cols = {}
    for part in ("bumper", "ble", "lbs"):
        cols[f"{part}_force"] = (f"{part}_force_kN", 1e-3)
    for s in SECTIONS:
        cols[f"{s}_moment"] = (f"{s}_moment_Nm", 1.0)
    for key, col in LIGAMENT_COLUMNS.items():
        cols[f"{key}_elongation"] = (f"{col}_elongation_mm", 1e3)
        cols[f"{key}_strain"] = (f"{col}_strain_pct", 100.0)
        cols[f"{key}_rupture_time"] = (f"{col}_rupture_ms", 1e3)
    cols["condyle_medial_force"] = ("condyle_medial_force_kN", 1e-3)
    cols["condyle_lateral_force"] = ("condyle_lateral_force_kN", 1e-3)
    cols["tibia_accel"] = ("tibia_accel_g", 1.0 / float(C.G0))
    cols["knee_shear"] = ("knee_shear_mm", 1e3)
    cols["knee_bending"] = ("knee_bending_deg", 180.0 / math.pi)
    return cols


METRIC_COLUMNS = _metric_columns()
STATUS_OK = "ok"
PENETRATION_LIMITS = {  # definitions (constants.py): beyond these a variant is flagged
    "max_condyle_penetration": float(C.MAX_CONDYLE_PENETRATION),
    "max_frontend_penetration": float(C.MAX_FRONTEND_PENETRATION),
}


def status_of(metrics: dict) -> str:
    """Status of one variant from its SI metrics: ok, nan, exploded or penetration."""
    # a rupture time is inf when the ligament never ruptured; any NaN, or any other inf, is a failure
    bad = [k for k, v in metrics.items() if np.isnan(v) or (np.isinf(v) and not k.endswith("rupture_time"))]
    if bad:
        return f"nan: {bad[0]} is not finite"
    if metrics["max_speed"] > float(C.EXPLODE_SPEED):
        return f"exploded: a generalised velocity exceeded {float(C.EXPLODE_SPEED):g}"
    for key, lim in PENETRATION_LIMITS.items():
        if metrics[key] > lim:
            return f"penetration: {key} {metrics[key] * 1e3:.0f} mm > {lim * 1e3:.0f} mm"
    return STATUS_OK


def to_host(tree):
    return jax.tree_util.tree_map(np.asarray, jax.device_get(tree))


def rows(params_batch, metrics_batch) -> pd.DataFrame:
    """Tidy DataFrame, one row per variant: params, metrics (edge units) and ``status``."""
    pb = to_host(params_batch)
    mb = to_host(metrics_batch)
    n = int(np.shape(mb["bumper_force"])[0])
    data = {}
    for field, (col, fac) in PARAM_COLUMNS.items():
        data[col] = np.asarray(getattr(pb, field), dtype=float).reshape(n) * fac
    for key, (col, fac) in METRIC_COLUMNS.items():
        v = np.asarray(mb[key], dtype=float).reshape(n) * fac
        if key.endswith("rupture_time"):
            v = np.where(np.isinf(v), np.nan, v)
        data[col] = v
    df = pd.DataFrame(data)
    df["status"] = [status_of({k: float(np.asarray(v)[i]) for k, v in mb.items()}) for i in range(n)]
    return df


def load(out_dir: str | Path) -> pd.DataFrame:
    """The summary of a finished (or partly finished) sweep or study directory."""
    out_dir = Path(out_dir)
    chunks = sorted((out_dir / "chunks").glob("chunk-*.parquet"))
    if chunks:
        return pd.concat([pd.read_parquet(c) for c in chunks], ignore_index=True)
    for name in ("summary.parquet", "summary.csv"):
        if (out_dir / name).exists():
            return pd.read_parquet(out_dir / name) if name.endswith("parquet") else pd.read_csv(out_dir / name)
    raise FileNotFoundError(f"no results in {out_dir} (expected chunks/ or summary.parquet)")
