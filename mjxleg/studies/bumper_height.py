"""Study ``bumper_height``: the EEVC WG17 legform against the human limb over bumper heights.

A simplified bumper (the ``FRONTEND`` bumper part alone: the BLE and the lower stiffener are parked
``PARKED_SETBACK`` behind it, out of reach within ``DURATION``) strikes each model at its own knee height
and at ``OFFSETS_MM`` from it, at 40 km/h (``Params.speed``).  Models (``MODELS``):

* ``full_body``: the full-body pedestrian (``setup="full_body"``, the 1400 kg vehicle moving);
* ``isolated_0kg``, ``isolated_28kg``, ``isolated_calibrated``: the isolated limb of seed 004
  (``setup="isolated"``: the limb launched at the front-end, which does not slow down) with 0 kg, about
  half the upper body (``constants.BUMPER_STUDY_HALF_UPPER_BODY_MASS``) and the gradient-calibrated
  buttock mass of the ``buttock_mass`` study (:func:`calibrated_buttock_mass`, its recorded result) at the hip;
* ``eevc_legform``: ``mjxleg.rigs.legform`` (rigid segments, its knee of one shearing and one bending element).

Human variants (``VARIANTS``): ``baseline``; ``rigid_bones`` (bone bending stiffness x
``constants.BUMPER_STUDY_RIGID_BONE_SCALE``, the stiffest that stays stable at the default timestep: the
bending joints nearly locked); ``locked_ankle`` (``Scenario(ankle_locked=True)``: the foot welded to the
tibia).  The legform has only its ``baseline``.  All human variants of one Scenario are one batch of one
compiled rollout; the legform is one batch of its own.

Knee response, in the EEVC definitions: ``peak_shear_mm`` and ``peak_bending_deg`` are the peaks of the
knee's shear displacement and bending (valgus) angle, the tibia relative to the femur at the knee joint
(human: ``metrics.knee_shear_and_bending`` of the knee's slide-x and valgus DOFs; legform: its shear slide
and bending hinge); ``peak_tibia_accel_g`` is the CFC 180 peak of the tibia acceleration in the impact
direction (legform: at the EEVC accelerometer 66 mm below the knee; human: at bumper level, the rollout's
``tibia_accel_cfc180``).  Regulation outcomes (``mjxleg.injury.criteria``): ``eevc_pass`` from those three;
``flexpli_r127_pass`` and ``euroncap_points`` from the worst tibia section moment and the MCL, ACL and PCL
elongations (human only; the EEVC legform has no such gauges: NA).

``--quick`` (the tests): ``isolated_0kg`` and ``eevc_legform`` at two offsets, ``QUICK_DURATION``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg import rollout
from mjxleg.constants import AnthropometryName, FrontendName
from mjxleg.errors import ParamError
from mjxleg.injury import criteria
from mjxleg.model import data
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup
from mjxleg.rigs import legform
from mjxleg.sweeps import results
from mjxleg.viz import plots

DESCRIPTION = ("EEVC WG17 legform vs the human limb (full body, isolated 0/28 kg/calibrated; rigid bones, locked "
               "ankle) struck by a simplified bumper at the knee and +/-40, +/-80 mm, 40 km/h")
ANTHROPOMETRY = AnthropometryName.CN50M     # the pedestrian of seed 004 and of the buttock_mass study
FRONTEND = FrontendName.SHAPE1         # its bumper part: radius, curve (constants.FRONTENDS)
OFFSETS_MM = (-80.0, -40.0, 0.0, 40.0, 80.0)   # study brief: bumper centre from the knee height
QUICK_OFFSETS_MM = (-80.0, 80.0)
MODELS = ("full_body", "isolated_0kg", "isolated_28kg", "isolated_calibrated", "eevc_legform")
QUICK_MODELS = ("isolated_0kg", "eevc_legform")
VARIANTS = ("baseline", "rigid_bones", "locked_ankle")
ISOLATED_MASS = {"isolated_0kg": 0.0, "isolated_28kg": float(C.BUMPER_STUDY_HALF_UPPER_BODY_MASS)}
CALIBRATED_MODEL = "isolated_calibrated"   # its mass: calibrated_buttock_mass(), read once per run
CALIBRATED_MASS_FILE = "buttock_mass_gradient_optimum.csv"


def calibrated_buttock_mass(frontend: str = FRONTEND, anthropometry: str = ANTHROPOMETRY,
                            param_set: str | None = None) -> float:
    """The buttock mass (kg) the ``buttock_mass`` study calibrated by gradient for ``frontend``, as recorded in
    ``mjxleg/model/data/buttock_mass_gradient_optimum.csv`` (provenance in its header).

    Raises:
      ParamError: no recorded result for that front-end, anthropometry and parameter set.
    """
    from mjxleg.model import paramsets

    param_set = paramsets.DEFAULT if param_set is None else param_set
    df = pd.read_csv(data.path(CALIBRATED_MASS_FILE), comment="#")
    row = df[(df["frontend"] == frontend) & (df["anthropometry"] == anthropometry) & (df["param_set"] == param_set)]
    if len(row) != 1:
        raise ParamError(f"{CALIBRATED_MASS_FILE} has no buttock mass for frontend={frontend!r}, anthropometry="
                         f"{anthropometry!r}, param_set={param_set!r}; rerun `mjxleg run buttock_mass`")
    return float(row["gradient_optimal_kg"].iloc[0])


DURATION = 0.040            # s: the knee shear and bending peak within it (the legform by ~20 ms)
QUICK_DURATION = 0.005
PARKED_SETBACK = P.RANGES["ble_setback"][1]   # m: the BLE and stiffener this far behind the bumper face
SNAPSHOT_OFFSET_MM = 80.0   # study brief: snapshots of the kinematics at +80 mm
SNAPSHOT_MS = (0.0, 8.0, 16.0, 24.0, 32.0)
RECORD_EVERY = 20           # steps between recorded body positions (2 ms at 1e-4 s)
COLUMNS = ["model", "variant", "bumper_offset_mm", "bumper_height_mm", "knee_height_mm", "peak_shear_mm",
           "peak_bending_deg", "peak_tibia_accel_g", "acl_strain_pct", "pcl_strain_pct", "mcl_strain_pct",
           "lcl_strain_pct", "eevc_pass", "flexpli_r127_pass", "euroncap_points", "peak_bumper_force_kN",
           "peak_other_parts_force_kN", "status"]
TIBIA_MOMENTS = [f"{s}_moment_Nm" for s in C.TIBIA_SECTIONS]


def simplified_bumper(bumper_height: float, **overrides) -> P.Params:
    """``FRONTEND``'s Params with its bumper at ``bumper_height`` (m) and the BLE and lower stiffener parked
    ``PARKED_SETBACK`` behind the bumper face (validated)."""
    p = P.default_params(FRONTEND).replace(bumper_height=bumper_height, ble_setback=PARKED_SETBACK,
                                           lbs_setback=PARKED_SETBACK, **overrides)
    return P.validate(p, C.ANTHROPOMETRIES[ANTHROPOMETRY].hip_height)


def _offsets(quick: bool) -> tuple:
    return QUICK_OFFSETS_MM if quick else OFFSETS_MM


def _human_cases(models, quick: bool) -> list[tuple[Scenario, list[dict]]]:
    """(Scenario, rows) per compiled batch; a row: model, variant, offset, Params overrides."""
    dur = QUICK_DURATION if quick else DURATION
    kh = C.ANTHROPOMETRIES[ANTHROPOMETRY].knee_height
    rigid = float(C.BUMPER_STUDY_RIGID_BONE_SCALE)
    bone = float(P.default_params(FRONTEND).bone_stiffness_scale)   # the parameter set's (calibrated) EI scale
    masses = dict(ISOLATED_MASS)
    if CALIBRATED_MODEL in models:
        masses[CALIBRATED_MODEL] = calibrated_buttock_mass()
    out = []
    for setup in (Setup.ISOLATED, Setup.FULL_BODY):
        names = [m for m in models if (m == "full_body") == (setup == Setup.FULL_BODY)]
        if not names:
            continue
        for locked in (False, True):
            variants = ("locked_ankle",) if locked else ("baseline", "rigid_bones")
            if quick:
                variants = variants[:1]
                if locked:
                    continue
            rows = []
            for m in names:
                for v in variants:
                    for off in _offsets(quick):
                        ov = {"bone_stiffness_scale": rigid * bone if v == "rigid_bones" else bone}
                        if m in masses:
                            ov["butt_mass"] = masses[m]
                        rows.append(dict(model=m, variant=v, bumper_offset_mm=off, knee_height_mm=1e3 * kh,
                                         params=simplified_bumper(kh + 1e-3 * off, **ov)))
            sc = Scenario(anthropometry=ANTHROPOMETRY, setup=setup, frontend=FRONTEND, duration=dur,
                          ankle_locked=locked, record=("xpos", "vehicle_x"), record_every=RECORD_EVERY)
            out.append((sc, rows))
    return out


def _regulation(df: pd.DataFrame) -> pd.DataFrame:
    """``eevc_pass``, ``flexpli_r127_pass`` and ``euroncap_points`` of the finite rows (NA elsewhere)."""
    df = df.copy()
    df["eevc_pass"] = pd.array([pd.NA] * len(df), dtype="boolean")
    df["flexpli_r127_pass"] = pd.array([pd.NA] * len(df), dtype="boolean")
    df["euroncap_points"] = np.nan
    g0 = float(C.G0)
    knee = df[["peak_shear_mm", "peak_bending_deg", "peak_tibia_accel_g"]].to_numpy(float)
    ok = np.all(np.isfinite(knee), axis=1)
    if ok.any():
        df.loc[ok, "eevc_pass"] = np.asarray(criteria.eevc_pass(1e-3 * knee[ok, 0], np.radians(knee[ok, 1]),
                                                                g0 * knee[ok, 2]), bool)
    gauges = df[["tibia_moment_Nm", "mcl_elongation_mm", "acl_elongation_mm", "pcl_elongation_mm"]].to_numpy(float)
    ok = np.all(np.isfinite(gauges), axis=1)
    if ok.any():
        args = (gauges[ok, 0], 1e-3 * gauges[ok, 1], 1e-3 * gauges[ok, 2], 1e-3 * gauges[ok, 3])
        df.loc[ok, "flexpli_r127_pass"] = np.asarray(criteria.flexpli_r127_pass(*args), bool)
        df.loc[ok, "euroncap_points"] = np.asarray(criteria.euroncap_points(*args), float)
    return df


def _run_humans(models, quick: bool):
    """(rows DataFrame, snapshots: (model, variant) -> (times s, body positions, chains)) of the human models."""
    frames, snaps = [], {}
    for sc, rows in _human_cases(models, quick):
        pb = P.stack([r["params"] for r in rows])
        t0 = time.perf_counter()
        metrics, recs = rollout.compiled_rollout(sc)(pb)
        print(f"[bumper_height] {sc.setup}{' (ankle locked)' if sc.ankle_locked else ''}: {len(rows)} variants, "
              f"{time.perf_counter() - t0:.0f} s (compile included)")
        res = results.rows(pb, metrics)
        lm = sc.model()
        hist = results.history_rows(recs, np.arange(len(rows)))
        for i, r in enumerate(rows):
            x = res.iloc[i]
            frames.append(dict(
                model=r["model"], variant=r["variant"], bumper_offset_mm=r["bumper_offset_mm"],
                bumper_height_mm=1e3 * float(np.asarray(r["params"].bumper_height)), knee_height_mm=r["knee_height_mm"],
                peak_shear_mm=x["knee_shear_mm"], peak_bending_deg=x["knee_bending_deg"],
                peak_tibia_accel_g=x["tibia_accel_cfc180_g"],
                **{f"{lig}_strain_pct": x[f"{lig}_strain_pct"] for lig in ("acl", "pcl", "mcl", "lcl")},
                tibia_moment_Nm=float(np.max(x[TIBIA_MOMENTS].to_numpy(float))),
                **{f"{lig}_elongation_mm": x[f"{lig}_elongation_mm"] for lig in ("mcl", "acl", "pcl")},
                peak_bumper_force_kN=x["bumper_force_kN"],
                peak_other_parts_force_kN=max(x["ble_force_kN"], x["lbs_force_kN"]), status=x["status"]))
            if r["bumper_offset_mm"] == SNAPSHOT_OFFSET_MM or (quick and r["bumper_offset_mm"] == max(_offsets(quick))):
                snaps[(r["model"], r["variant"])] = _human_snapshot(hist, i, lm)
    return pd.DataFrame(frames), snaps


def _chains_of(lm) -> list:
    def bid(n):
        return mujoco.mj_name2id(lm.mj, mujoco.mjtObj.mjOBJ_BODY, n)

    leg = [bid(n) for n in ("femur_1", "femur_2", "femur_3", "femur_4", "tibia_1", "tibia_2", "tibia_3", "tibia_4",
                            "tibia_5", "foot")]
    return [[b for b in leg if b >= 0]]


def _human_snapshot(hist: pd.DataFrame, variant: int, lm):
    """(times, body positions relative to the bumper face (x), chains) of one recorded variant."""
    d = hist[(hist["variant"] == variant) & (hist["channel"] == "xpos")]
    t = np.sort(d["time_s"].unique())
    pos = d.sort_values(["time_s", "index"])["value"].to_numpy(float).reshape(len(t), -1, 3)
    v = hist[(hist["variant"] == variant) & (hist["channel"] == "vehicle_x")].sort_values("time_s")
    pos[..., 0] -= v["value"].to_numpy(float)[:, None]
    return t, pos, _chains_of(lm)


def _run_legform(quick: bool):
    dur = QUICK_DURATION if quick else DURATION
    kh = legform.KNEE_HEIGHT
    offs = _offsets(quick)
    pb = P.stack([simplified_bumper(kh + 1e-3 * o) for o in offs])
    t0 = time.perf_counter()
    df, hist = legform.simulate(FRONTEND, pb, knee_height=kh, duration=dur, histories=True)
    print(f"[bumper_height] eevc_legform: {len(offs)} variants, {time.perf_counter() - t0:.0f} s (compile included)")
    rows = pd.DataFrame(dict(
        model="eevc_legform", variant="baseline", bumper_offset_mm=list(offs),
        bumper_height_mm=1e3 * df["bumper_height_m"],
        knee_height_mm=1e3 * kh, peak_shear_mm=df["peak_shear_mm"], peak_bending_deg=df["peak_bending_deg"],
        peak_tibia_accel_g=df["peak_tibia_accel_g"], acl_strain_pct=np.nan, pcl_strain_pct=np.nan,
        mcl_strain_pct=np.nan, lcl_strain_pct=np.nan, tibia_moment_Nm=np.nan, mcl_elongation_mm=np.nan,
        acl_elongation_mm=np.nan, pcl_elongation_mm=np.nan, peak_bumper_force_kN=df["peak_bumper_force_kN"],
        peak_other_parts_force_kN=np.maximum(df["peak_ble_force_kN"], df["peak_lbs_force_kN"]), status=df["status"]))
    i = int(np.argmin(np.abs(np.asarray(offs) - (SNAPSHOT_OFFSET_MM if not quick else max(offs)))))
    lf = legform.build()
    data = mujoco.MjData(lf.mj)
    every = RECORD_EVERY
    qs = hist["qpos"][i, ::every]
    fem, tib = (mujoco.mj_name2id(lf.mj, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("femur", "tibia"))
    pos = []
    for q in qs:   # femur top, knee centre, tibia bottom (both body frames sit at the knee centre)
        data.qpos[:] = q
        mujoco.mj_kinematics(lf.mj, data)
        top = data.xpos[fem] + data.xmat[fem].reshape(3, 3) @ np.array([0.0, 0.0, legform.FEMUR_LENGTH])
        bottom = data.xpos[tib] + data.xmat[tib].reshape(3, 3) @ np.array([0.0, 0.0, -legform.TIBIA_LENGTH])
        pos.append(np.stack([top, np.array(data.xpos[tib]), bottom]))
    t = hist["time"][i, ::every]
    return rows, {("eevc_legform", "baseline"): (t, np.array(pos), [[0, 1, 2]])}


def findings(df: pd.DataFrame) -> pd.DataFrame:
    """Per model and variant: peak shear and bending at the lowest, central and highest offsets, their ranges,
    and the share of the offsets that pass EEVC (the README's table)."""
    rows = []
    for (m, v), g in df.groupby(["model", "variant"], sort=False):
        g = g.sort_values("bumper_offset_mm")
        row = {"model": m, "variant": v}
        for col, short in (("peak_shear_mm", "shear_mm"), ("peak_bending_deg", "bending_deg")):
            for off in (g["bumper_offset_mm"].iloc[0], 0.0, g["bumper_offset_mm"].iloc[-1]):
                sel = g.loc[g["bumper_offset_mm"] == off, col]
                row[f"{short}_at_{off:+.0f}mm"] = float(sel.iloc[0]) if len(sel) else math.nan
            row[f"{short}_range"] = float(g[col].max() - g[col].min())
        row["eevc_pass_fraction"] = float(np.mean(g["eevc_pass"].fillna(False).to_numpy(bool)))
        rows.append(row)
    return pd.DataFrame(rows)


def run(out_dir: Path, *, quick: bool = False) -> pd.DataFrame:
    """Run the study into ``out_dir`` (``quick``: two models, two offsets, 5 ms; the tests)."""
    if not isinstance(quick, bool):
        raise ParamError(f"quick must be True or False, got {quick!r}")
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    models = QUICK_MODELS if quick else MODELS
    human, snaps = _run_humans([m for m in models if m != "eevc_legform"], quick)
    leg, leg_snap = _run_legform(quick)
    snaps.update(leg_snap)
    df = _regulation(pd.concat([human, leg], ignore_index=True))
    summary = df[COLUMNS]
    order = {m: i for i, m in enumerate(MODELS)}
    vorder = {v: i for i, v in enumerate(VARIANTS)}
    summary = summary.iloc[np.lexsort((summary["bumper_offset_mm"].to_numpy(),
                                       summary["variant"].map(vorder).to_numpy(),
                                       summary["model"].map(order).to_numpy()))].reset_index(drop=True)
    summary.to_csv(out_dir / "summary.csv", index=False)
    summary.to_parquet(out_dir / "summary.parquet", index=False)
    df.to_csv(out_dir / "rows.csv", index=False)
    fnd = findings(summary)
    fnd.to_csv(out_dir / "findings.csv", index=False)
    _plot_peaks(summary, out_dir / "peak_shear_bending.png")
    _plot_snapshots(snaps, out_dir / "kinematics_plus80mm.png", quick)
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(summary.round(2).to_string(index=False))
        print("\nFindings (peaks at the lowest, central and highest bumper offsets):")
        print(fnd.round(2).to_string(index=False))
    print(f"[bumper_height] {len(summary)} cases in {time.perf_counter() - t_start:.0f} s")
    return summary


def _plot_peaks(df: pd.DataFrame, path: Path) -> None:
    plt = plots.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    styles = {"baseline": "-", "rigid_bones": "--", "locked_ankle": ":"}
    for k, (col, label, limit) in enumerate((("peak_shear_mm", "peak knee shear [mm]", 1e3 * float(
            C.EEVC_KNEE_SHEAR_LIMIT)), ("peak_bending_deg", "peak knee bending [deg]",
                                        math.degrees(float(C.EEVC_KNEE_BENDING_LIMIT))))):
        ax = axes[k]
        for i, (m, g0) in enumerate(df.groupby("model", sort=False)):
            for v, g in g0.groupby("variant", sort=False):
                g = g.sort_values("bumper_offset_mm")
                ax.plot(g["bumper_offset_mm"], g[col], styles.get(v, "-"), marker="o", ms=3, color=f"C{i}",
                        label=f"{m}, {v}")
        ax.axhline(limit, color="k", lw=0.8, ls="-.", label="EEVC WG17 limit")
        ax.set_xlabel("bumper centre above the knee [mm]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="best")
    fig.suptitle(f"Simplified bumper ({FRONTEND}) at 40 km/h: knee response against bumper height", fontsize=10)
    fig.tight_layout()
    plots.save(fig, path, dpi=100)


def _plot_snapshots(snaps: dict, path: Path, quick: bool) -> None:
    """Side views (x, z) of the struck leg at ``SNAPSHOT_MS``, one panel per model (baseline) at +80 mm."""
    plt = plots.pyplot()
    keys = [k for k in snaps if k[1] == "baseline"]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 4.2), squeeze=False)
    for ax, key in zip(axes[0], keys):
        t, pos, chains = snaps[key]
        pos = pos.copy()
        pos[..., 0] -= pos[0, chains[0][1 if len(chains[0]) == 3 else 4], 0]   # the knee (tibia_1 / legform)
        for j, tm in enumerate(SNAPSHOT_MS):
            i = int(np.argmin(np.abs(1e3 * t - tm)))
            if abs(1e3 * t[i] - tm) > 1.5 and not quick:
                continue
            for ch in chains:
                colour = plt.cm.viridis(j / max(len(SNAPSHOT_MS) - 1, 1))
                ax.plot(pos[i, ch, 0], pos[i, ch, 2], "-o", ms=2, color=colour, label=f"{1e3 * t[i]:.0f} ms")
        ax.set_title(f"{key[0]}", fontsize=9)
        ax.set_xlabel("x from the knee at t = 0 [m]\n(front-end frame, impact +x)", fontsize=8)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("z [m]")
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(f"Kinematics with the bumper {SNAPSHOT_OFFSET_MM:+.0f} mm from the knee (struck leg, side view)",
                 fontsize=10)
    fig.tight_layout()
    plots.save(fig, path, dpi=100)
