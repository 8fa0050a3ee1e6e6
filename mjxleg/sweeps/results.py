"""Device -> host: metrics dicts to tidy pandas rows, with units at the edges (column names).

Only this module moves data from device to host.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import jax
import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.model import params as P
from mjxleg.model.anatomy import LIGAMENT_COLUMNS  # noqa: F401  (the column prefix of each ligament)
from mjxleg.model.build import SECTIONS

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
    "knee_muscle_tone": ("knee_muscle_tone", 1.0),
    "support_stiffness": ("support_stiffness_Npmm", 1e-3),
    "plate_free": ("plate_free", 1.0),
    "femur_fracture_force": ("femur_fracture_force_kN", 1e-3),
    "tibia_fracture_force": ("tibia_fracture_force_kN", 1e-3),
    "femur_fracture_force_instant": ("femur_fracture_force_instant_kN", 1e-3),
    "tibia_fracture_force_instant": ("tibia_fracture_force_instant_kN", 1e-3),
    "fracture_force_slope": ("fracture_force_slope_kNpms", 1e-6),
    "fracture_decay_time": ("fracture_decay_time_ms", 1e3),
    "fracture_width": ("fracture_width_ms", 1e3),
    "femur_fracture_moment": ("femur_fracture_moment_Nm", 1.0),
    "tibia_fracture_moment": ("tibia_fracture_moment_Nm", 1.0),
}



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
    cols["tibia_accel_cfc180"] = ("tibia_accel_cfc180_g", 1.0 / float(C.G0))
    cols["knee_shear"] = ("knee_shear_mm", 1e3)
    cols["knee_bending"] = ("knee_bending_deg", 180.0 / math.pi)
    return cols


METRIC_COLUMNS = _metric_columns()
# metrics only some setups have (the Kajzer rig); a column appears when its metric exists
OPTIONAL_METRIC_COLUMNS = {
    "rig_peak_shear": ("rig_peak_shear_mm", 1e3),
    "rig_peak_bending": ("rig_peak_bending_deg", 180.0 / math.pi),
    "rig_min_bending": ("rig_min_bending_deg", 180.0 / math.pi),
    "support_force": ("support_force_N", 1.0),
    "support_force_2": ("support_force_2_N", 1.0),
    # seed 000 fracturable joints (Scenario.fracture != "none"): initiation time (NaN if none), smallest alpha
    "femur_fracture_time": ("femur_fracture_time_ms", 1e3),
    "tibia_fracture_time": ("tibia_fracture_time_ms", 1e3),
    "femur_min_alpha": ("femur_min_alpha", 1.0),
    "tibia_min_alpha": ("tibia_min_alpha", 1.0),
}
EVENT_TIMES = ("rupture_time", "fracture_time")  # inf = the event did not happen (NaN in the row)
STATUS_OK = "ok"
PENETRATION_LIMITS = {  # definitions (constants.py): beyond these a variant is flagged
    "max_condyle_penetration": float(C.MAX_CONDYLE_PENETRATION),
    "max_frontend_penetration": float(C.MAX_FRONTEND_PENETRATION),
}


# The inputs that make the rollout stiff, with the Params defaults they are compared with in a failed status
STIFF_INPUTS = ("bone_stiffness_scale", "bumper_stiffness_scale", "ble_stiffness_scale", "lbs_stiffness_scale",
                "condyle_stiffness", "condyle_damping", "lig_stiffness_scale", "lig_damping", "frontend_damping")
FRONTEND_SCALES = ("bumper_stiffness_scale", "ble_stiffness_scale", "lbs_stiffness_scale")
PENETRATION_CAUSES = {   # each PENETRATION_LIMITS key: its cause and remedy in a failed status
    "max_condyle_penetration": "the condyles are too soft for this impact (raise condyle_stiffness)",
    "max_frontend_penetration": "the front-end is too soft for the speed (raise its stiffness scales or lower the "
                                "speed)",
}
TIMESTEP_REMEDY = "a smaller Scenario.timestep"


def defaults_of(params) -> dict:
    """The ``STIFF_INPUTS`` of an unbatched ``Params`` as floats: the ``defaults`` of :func:`status_of`."""
    return {f: float(np.asarray(getattr(params, f))) for f in STIFF_INPUTS}


@functools.lru_cache(maxsize=32)
def scenario_defaults(frontend: str, param_set: str) -> dict:
    """:func:`defaults_of` the default ``Params`` of a scenario's front-end and parameter set (cached: a sweep asks
    once per chunk)."""
    return defaults_of(P.default_params(frontend, param_set))


def explode_threshold(speed: float | None) -> float:
    """The generalised speed beyond which a variant is 'exploded': the larger of ``EXPLODE_SPEED`` and
    ``EXPLODE_RATE`` x the impact speed (m/s; None: ``EXPLODE_SPEED``)."""
    rate = 0.0 if speed is None or not np.isfinite(speed) else float(C.EXPLODE_RATE) * float(speed)
    return max(float(C.EXPLODE_SPEED), rate)


def _stiffest(params: dict | None, defaults: dict | None) -> str:
    """``"; the stiffest input: NAME = V (default D)"``: the input of ``STIFF_INPUTS`` furthest above its default in
    log, or ``""`` when none is above it (or nothing is known)."""
    if not params or not defaults:
        return ""
    ratios = {k: params[k] / defaults[k] for k in STIFF_INPUTS if k in params and defaults.get(k, 0) > 0}
    ratios = {k: r for k, r in ratios.items() if np.isfinite(r) and r > 1.0}
    if not ratios:
        return ""
    k = max(ratios, key=ratios.get)
    return f"; the stiffest input: {k} = {params[k]:.4g} (default {defaults[k]:.4g}), bring it toward its default"


def status_of(metrics: dict, params: dict | None = None, defaults: dict | None = None) -> str:
    """Status of one variant from its SI metrics: ``ok``, or ``nan``, ``exploded`` or ``penetration`` with the
    cause and a remedy.

    Args:
      metrics: the variant's SI metrics (``rollout.finalize`` keys).
      params: the variant's scalar inputs (SI), if known: the impact speed sets the explode threshold
        (:func:`explode_threshold`), and a failed status names the stiffest input.
      defaults: the scenario's default inputs, what ``params`` is compared with.
    """
    speed = params.get("speed") if params else None
    # a rupture time is inf when the ligament never ruptured; any NaN, or any other inf, is a failure
    bad = [k for k, v in metrics.items() if np.isnan(v) or (np.isinf(v) and not k.endswith(EVENT_TIMES))]
    if bad:
        return f"nan: {bad[0]} is not finite (the integration diverged): try {TIMESTEP_REMEDY}" \
               + _stiffest(params, defaults)
    lim = explode_threshold(speed)
    if metrics["max_speed"] > lim:
        return (f"exploded: a generalised velocity reached {metrics['max_speed']:.0f} > {lim:.0f} (m/s or rad/s): "
                f"try {TIMESTEP_REMEDY}" + _stiffest(params, defaults))
    for key, lim in PENETRATION_LIMITS.items():
        if metrics[key] > lim:
            soft = ""
            if key == "max_frontend_penetration" and params:
                k = min((k for k in FRONTEND_SCALES if k in params), key=lambda k: params[k], default=None)
                soft = f"; its softest part: {k} = {params[k]:.3g}" if k else ""
            return (f"penetration: {key} {metrics[key] * 1e3:.0f} mm > {lim * 1e3:.0f} mm: "
                    f"{PENETRATION_CAUSES[key]}{soft}")
    return STATUS_OK


def to_host(tree):
    return jax.tree_util.tree_map(np.asarray, jax.device_get(tree))


def rows(params_batch, metrics_batch, defaults: dict | None = None) -> pd.DataFrame:
    """Tidy DataFrame, one row per variant: params, metrics (edge units) and ``status``
    (:func:`status_of`; ``defaults``: the scenario's default scalar inputs, which a failed status compares with)."""
    pb = to_host(params_batch)
    mb = to_host(metrics_batch)
    n = int(np.shape(mb["bumper_force"])[0])
    data = {}
    for field, (col, fac) in PARAM_COLUMNS.items():
        data[col] = np.asarray(getattr(pb, field), dtype=float).reshape(n) * fac
    cols = dict(METRIC_COLUMNS, **{k: v for k, v in OPTIONAL_METRIC_COLUMNS.items() if k in mb})
    for key, (col, fac) in cols.items():
        v = np.asarray(mb[key], dtype=float).reshape(n) * fac
        if key.endswith(EVENT_TIMES):
            v = np.where(np.isinf(v), np.nan, v)
        data[col] = v
    if "fracture_section" in mb:
        for bone in ("femur", "tibia"):
            data[f"{bone}_fractured"] = ~np.isnan(data[f"{bone}_fracture_time_ms"])
        sec = np.asarray(mb["fracture_section"]).reshape(n).astype(int)
        data["fracture_section"] = np.array([SECTIONS[i] if i >= 0 else "" for i in sec], dtype=object)
    df = pd.DataFrame(data)
    fields = STIFF_INPUTS + ("speed",)
    given = {f: np.broadcast_to(np.asarray(getattr(pb, f), dtype=float).reshape(-1), (n,)) for f in fields}
    df["status"] = [status_of({k: float(np.asarray(v)[i]) for k, v in mb.items()},
                              {f: float(given[f][i]) for f in fields}, defaults) for i in range(n)]
    return df


def load(out_dir: str | Path) -> pd.DataFrame:
    """The summary of a finished (or partly finished) sweep or study directory.

    Reads ``out_dir/chunks/chunk-*.parquet`` (a sweep; rows in variant order, temporary files of
    an interrupted run ignored), else ``summary.parquet`` or ``summary.csv`` (a study).
    """
    out_dir = Path(out_dir)
    chunks = sorted((out_dir / "chunks").glob("chunk-*.parquet"))
    if chunks:
        df = pd.concat([pd.read_parquet(c) for c in chunks], ignore_index=True)
        if "variant" in df.columns and not df["variant"].is_monotonic_increasing:
            df = df.sort_values("variant", kind="stable", ignore_index=True)
        return df
    for name in ("summary.parquet", "summary.csv"):
        if (out_dir / name).exists():
            return pd.read_parquet(out_dir / name) if name.endswith("parquet") else pd.read_csv(out_dir / name)
    raise FileNotFoundError(f"no results in {out_dir} (expected chunks/ or summary.parquet)")


HISTORY_COLUMNS = ("variant", "time_s", "channel", "index", "value")


def history_rows(records: dict, variants) -> pd.DataFrame:
    """Recorded channels of a chunk in long format: one row per (variant, time, channel, component).

    Args:
      records: ``{channel: (nbatch, nrec, ...), "time": (nbatch, nrec)}`` as the rollout returns
        them (SI units; ``scenario.CHANNELS`` describes each).  Only the first ``len(variants)``
        rows of the batch are kept (the rest is chunk padding).
      variants: the variant number of each kept row.

    Returns:
      DataFrame with columns ``variant`` (int64), ``time_s`` (float64), ``channel`` (str),
      ``index`` (int32: the flattened component, 0 for a scalar channel) and ``value`` (float32).
    """
    rec = to_host(records)
    variants = np.asarray(variants, dtype=np.int64)
    m = len(variants)
    t = np.asarray(rec["time"], dtype=np.float64)[:m]
    nrec = t.shape[1]
    frames = []
    for ch, arr in rec.items():
        if ch == "time":
            continue
        a = np.asarray(arr)[:m].reshape(m, nrec, -1)
        ncomp = a.shape[2]
        frames.append(pd.DataFrame({
            "variant": np.repeat(variants, nrec * ncomp),
            "time_s": np.repeat(t.reshape(-1), ncomp),
            "channel": np.full(m * nrec * ncomp, ch, dtype=object),
            "index": np.tile(np.arange(ncomp, dtype=np.int32), m * nrec),
            "value": a.reshape(-1).astype(np.float32),
        }))
    if not frames:
        return pd.DataFrame({c: [] for c in HISTORY_COLUMNS})
    df = pd.concat(frames, ignore_index=True)
    df["channel"] = df["channel"].astype(str)
    return df


def load_histories(out_dir: str | Path, channels=None, variants=None) -> pd.DataFrame:
    """The recorded time histories of a sweep directory, in long format (see ``history_rows``).

    Args:
      out_dir: the sweep directory (its ``histories/chunk-*.parquet``).
      channels: a channel name or a list of them (default: all).
      variants: a variant number or a list of them (default: all).

    Raises:
      FileNotFoundError: the sweep recorded no histories.
    """
    files = sorted((Path(out_dir) / "histories").glob("chunk-*.parquet"))
    if not files:
        raise FileNotFoundError(f"no time histories in {out_dir} (give [run] record = [...] in the config)")
    filters = []
    if channels is not None:
        filters.append(("channel", "in", [channels] if isinstance(channels, str) else list(channels)))
    if variants is not None:
        filters.append(("variant", "in", [int(v) for v in np.atleast_1d(variants)]))
    frames = [pd.read_parquet(f, filters=filters or None) for f in files]
    df = pd.concat(frames, ignore_index=True)
    return df.sort_values(["variant", "channel", "time_s", "index"], kind="stable", ignore_index=True)


def load_history(out_dir: str | Path, variant: int, channel: str) -> pd.DataFrame:
    """One channel of one variant as a wide table: index ``time_s``, one column per component."""
    df = load_histories(out_dir, channels=channel, variants=variant)
    if df.empty:
        raise KeyError(f"no history of channel {channel!r} for variant {variant} in {out_dir}")
    return df.pivot(index="time_s", columns="index", values="value")


def run_info(out_dir: str | Path) -> dict:
    """``out_dir/run.json`` of a sweep: plan fingerprint, config, versions, git revision, progress."""
    import json

    return json.loads((Path(out_dir) / "run.json").read_text())
