"""Study ``knee_criteria``: the (shear, bending) at which each knee ligament ruptures.

Steps:

1. Geometry (``mjxleg.physics.knee_geometry``): the US 50th-male knee with seed 002's ligaments
   (``wittek2000``).  For each ligament (ACL, PCL, LCL, MCL = the anterior MCL bundle, PMCL), each
   axial compression (0 and 3 mm) and each bending angle of the grid (-20 to +20 deg, valgus
   positive; rotation about the plateau under the lateral condyle for valgus, the medial one for
   varus), find every signed shear within +/-30 mm at which the ligament's strain ``L / l0 - 1``
   reaches the rupture strain of seed 002 (``LIG_RUPTURE_STRAIN``, 25 %).  Each root is checked
   against the closed form (``knee_geometry.critical_shear_exact``).
2. Dynamic overlay (full mode only): Kajzer's shearing and bending rigs (``mjxleg.rigs.kajzer``) at 20
   and 40 km/h, struck on the lateral side (the design convention) and, mirrored, on the medial
   side, with seed 002's 25 % rupture strain and the default support stiffness (the ``kajzer``
   study calibrates it; this one does not).  At each ligament's rupture time the model's knee
   DOFs are read and reduced to (shear, bending, compression) about the same rotation centres
   (``knee_geometry.reduced_pose``, which drops the anterior drawer, flexion and axial rotation;
   ``overlay.csv`` gives both, and the strain the reduced pose gives beside the simulated one).
   The knee frame is anatomical, so positive shear is the tibia moving medially on both sides.
3. Outputs: ``curves.csv`` (``ligament, axial_compression_mm, bending_deg, critical_shear_mm``,
   one row per crossing), ``overlay.csv``, ``summary.csv`` / ``summary.parquet`` (one row per
   ligament and compression, beside the EEVC WG17 shear and bending limits) and
   ``knee_criteria.png``.

``quick=True`` skips the dynamic overlay.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.constants import AnthropometryName
from mjxleg.model.vocabulary import LigamentSet
from mjxleg.physics import knee_geometry as G
from mjxleg.rigs import kajzer
from mjxleg.sweeps import results, runner

DESCRIPTION = ("knee-ligament geometry: the shear at which ACL, PCL, LCL and MCL rupture vs knee bending "
               "(0/3 mm compression), with the Kajzer rig rupture points")
ANTHROPOMETRY = AnthropometryName.US50M
LIGAMENT_SET = LigamentSet.WITTEK2000
CURVE_COLUMNS = ["ligament", "axial_compression_mm", "bending_deg", "critical_shear_mm"]
BENDING_DEG = np.arange(-20.0, 20.0 + 0.5, 1.0)   # definition: bending grid, 1 deg steps over +/-20 deg
COMPRESSIONS_M = (0.0, 0.003)                      # study brief: axial knee compression 0 and 3 mm
SHEAR_LIMIT_M = 0.030                              # study brief: crossings within +/-30 mm
BENDING_SEARCH_RAD = math.radians(45.0)            # definition: search range of the rupture bending at zero shear
TABLE_BENDING_DEG = (-10.0, 0.0, 10.0)             # definition: bending angles tabulated in the summary
ROOT_CHECK_TOL_M = 1e-7                            # definition: |numerical - closed-form root| allowed (m)
DERIV_STEP_M = 1e-6                                # definition: finite-difference step of d strain / d shear
SIDES = ("lateral", "medial")
SPEEDS_KMH = (20.0, 40.0)
DURATION_S = 0.050                                 # seed 002: 50 ms of the Kajzer tests
RECORD = ("qpos", "lig_strain", "rig_shear", "rig_bending")
OVERLAY_COLUMNS = ["impact_side", "setup", "speed_kmh", "ligament", "rupture_ms", "first_rupture", "shear_mm",
                   "bending_deg", "axial_compression_mm", "drawer_mm", "flexion_deg", "axial_rotation_deg",
                   "knee_qpos_shear_mm", "rig_shear_mm", "rig_bending_deg", "simulated_strain_pct",
                   "reduced_pose_strain_pct"]
MM, DEG = 1e3, 180.0 / math.pi


def curves(kg: G.KneeGeometry, bending_deg=BENDING_DEG, compressions_m=COMPRESSIONS_M,
           rupture_strain: float = float(C.LIG_RUPTURE_STRAIN), shear_limit_m: float = SHEAR_LIMIT_M) -> pd.DataFrame:
    """One row per crossing: ligament, compression (mm), bending (deg), critical shear (mm), plus
    ``branch`` (+1 where the strain grows with the shear, -1 where it falls) and ``closed_form_error_m``."""
    rows = []
    for name in kg.names:
        i = kg.index(name)
        for u in compressions_m:
            for b_deg in bending_deg:
                b = math.radians(float(b_deg))
                roots = G.critical_shears(kg, name, b, u, rupture_strain, shear_limit_m)
                exact = G.critical_shear_exact(kg, name, b, u, rupture_strain)
                for s in roots:
                    err = float(np.min(np.abs(exact - s))) if exact.size else math.inf
                    e = G.ligament_strain(kg, np.array([s - DERIV_STEP_M, s + DERIV_STEP_M]), b, u)[:, i]
                    rows.append(dict(ligament=name, axial_compression_mm=u * MM, bending_deg=float(b_deg),
                                     critical_shear_mm=s * MM, branch=int(np.sign(e[1] - e[0])),
                                     closed_form_error_m=err))
    return pd.DataFrame(rows, columns=CURVE_COLUMNS + ["branch", "closed_form_error_m"])


def _at(cv: pd.DataFrame, name: str, u_mm: float, b_deg: float, sign: int) -> float:
    """The crossing nearest zero on the ``sign`` side of zero shear (mm), NaN if none."""
    sel = cv[(cv["ligament"] == name) & np.isclose(cv["axial_compression_mm"], u_mm)
             & np.isclose(cv["bending_deg"], b_deg)]["critical_shear_mm"]
    sel = sel[np.sign(sel) == sign]
    return float(sel.abs().min() * sign) if len(sel) else math.nan


def _summary(kg: G.KneeGeometry, cv: pd.DataFrame, overlay: pd.DataFrame, eps: float) -> pd.DataFrame:
    eevc_s = float(C.EEVC_KNEE_SHEAR_LIMIT) * MM
    eevc_b = float(C.EEVC_KNEE_BENDING_LIMIT) * DEG
    rows = []
    for name in kg.names:
        i = kg.index(name)
        for u in COMPRESSIONS_M:
            u_mm = u * MM
            sub = cv[(cv["ligament"] == name) & np.isclose(cv["axial_compression_mm"], u_mm)]
            e0 = float(G.ligament_strain(kg, 0.0, 0.0, u)[i])
            bend = G.critical_bendings(kg, name, 0.0, u, eps, BENDING_SEARCH_RAD) * DEG
            row = dict(ligament=name, axial_compression_mm=u_mm, rupture_strain_pct=100 * eps,
                       strain_at_zero_shear_bending_pct=100 * e0)
            for b in TABLE_BENDING_DEG:
                tag = f"{'m' if b < 0 else 'p' if b > 0 else ''}{abs(b):g}deg"
                row[f"critical_shear_pos_{tag}_mm"] = _at(cv, name, u_mm, b, +1)
                row[f"critical_shear_neg_{tag}_mm"] = _at(cv, name, u_mm, b, -1)
            k = sub["critical_shear_mm"].abs().idxmin() if len(sub) else None
            row["min_abs_critical_shear_mm"] = float(sub.loc[k, "critical_shear_mm"]) if k is not None else math.nan
            row["bending_at_min_deg"] = float(sub.loc[k, "bending_deg"]) if k is not None else math.nan
            row["bending_with_crossing_deg"] = (f"{sub['bending_deg'].min():g} to {sub['bending_deg'].max():g}"
                                                if len(sub) else "none")
            row["rupture_bending_valgus_at_zero_shear_deg"] = float(bend[bend > 0].min()) if (bend > 0).any() \
                else math.nan
            row["rupture_bending_varus_at_zero_shear_deg"] = float(bend[bend < 0].max()) if (bend < 0).any() \
                else math.nan
            row["eevc_shear_limit_mm"] = eevc_s
            row["eevc_bending_limit_deg"] = eevc_b
            ov = overlay[overlay["ligament"] == name] if len(overlay) else overlay
            row["dynamic_ruptures"] = len(ov)
            row["dynamic_reduced_pose_strain_pct_mean"] = float(ov["reduced_pose_strain_pct"].mean()) if len(ov) \
                else math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def _dynamic(kg: G.KneeGeometry, out_dir: Path, eps: float, chunk_size: int) -> pd.DataFrame:
    """Kajzer rigs x speeds x sides: knee pose at each ligament's rupture time (``OVERLAY_COLUMNS``)."""
    model_names = {v: k for k, v in G.REPORT_NAMES.items()}  # reported -> model name
    cases = [(rig, v) for rig in kajzer.RIGS for v in SPEEDS_KMH]
    grid = {k: [] for k in ("bumper_height", "plate_free", "speed")}
    for rig, v in cases:
        for k, val in kajzer.rig_columns(rig, ANTHROPOMETRY).items():
            grid[k].append(val)
        grid["speed"].append(v / 3.6)
    grid["lig_rupture_strain"] = [eps] * len(cases)
    grid = {k: np.asarray(v, float) for k, v in grid.items()}
    rows = []
    for side in SIDES:
        sc = kajzer.scenario(side, duration=DURATION_S, record=RECORD, record_every=1, anthropometry=ANTHROPOMETRY)
        d = out_dir / f"sweep_{side}"
        df = runner.sweep(sc.batched(chunk_size), grid, base=kajzer.base_params(), out_dir=d, progress=False)
        lm = sc.model()
        q_knee = np.array([lm.mj.jnt_qposadr[lm.mj.dof_jntid[i]] for i in lm.knee_dof])
        hist = results.load_histories(d)
        for j, (rig, v) in enumerate(cases):
            r = df.iloc[j]
            h = hist[hist["variant"] == int(r["variant"])]

            def channel(ch, h=h):
                g = h[h["channel"] == ch]
                t = np.sort(g["time_s"].unique())
                return t, g["value"].to_numpy(float).reshape(len(t), -1)

            t, qpos = channel("qpos")
            _, strain = channel("lig_strain")
            _, rshear = channel("rig_shear")
            _, rbend = channel("rig_bending")
            first, _ = kajzer.first_rupture(r)
            for name in kg.names:
                mname = model_names.get(name, name)
                t_ms = float(r[f"{results.LIGAMENT_COLUMNS[mname.lower()]}_rupture_ms"])
                if not np.isfinite(t_ms):
                    continue
                k = int(np.argmin(np.abs(t - t_ms / 1e3)))
                pose = G.reduced_pose(qpos[k, q_knee], kg)
                e_red = G.ligament_strain(kg, pose["shear"], pose["bending"], pose["compression"])[kg.index(name)]
                rows.append(dict(impact_side=side, setup=rig, speed_kmh=v, ligament=name, rupture_ms=t_ms,
                                 first_rupture=first == mname, shear_mm=float(pose["shear"]) * MM,
                                 bending_deg=float(pose["bending"]) * DEG,
                                 axial_compression_mm=float(pose["compression"]) * MM,
                                 drawer_mm=float(pose["drawer"]) * MM, flexion_deg=float(pose["flexion"]) * DEG,
                                 axial_rotation_deg=float(pose["axial_rotation"]) * DEG,
                                 knee_qpos_shear_mm=float(qpos[k, q_knee[0]]) * MM,
                                 rig_shear_mm=float(rshear[k, 0]) * MM, rig_bending_deg=float(rbend[k, 0]) * DEG,
                                 simulated_strain_pct=100 * float(strain[k, lm.ligaments.names.index(mname)]),
                                 reduced_pose_strain_pct=100 * float(e_red)))
    return pd.DataFrame(rows, columns=OVERLAY_COLUMNS)


def run(out_dir: Path, *, quick: bool = False, chunk_size: int = 4) -> pd.DataFrame:
    """Run the study into ``out_dir``; ``quick`` skips the dynamic Kajzer overlay (tests)."""
    out_dir = Path(out_dir)
    t0 = time.time()
    kg = G.knee_geometry(ANTHROPOMETRY, LIGAMENT_SET)
    eps = float(C.LIG_RUPTURE_STRAIN)
    cv = curves(kg, rupture_strain=eps)
    worst = float(cv["closed_form_error_m"].max()) if len(cv) else 0.0
    if worst > ROOT_CHECK_TOL_M:
        raise RuntimeError(f"crossing search disagrees with the closed form by {worst:.3g} m")
    t_geo = time.time() - t0
    overlay = pd.DataFrame(columns=OVERLAY_COLUMNS) if quick else _dynamic(kg, out_dir, eps, chunk_size)
    t_dyn = time.time() - t0 - t_geo
    summary = _summary(kg, cv, overlay, eps)
    cv[CURVE_COLUMNS].to_csv(out_dir / "curves.csv", index=False)
    overlay.to_csv(out_dir / "overlay.csv", index=False)
    summary.to_csv(out_dir / "summary.csv", index=False)
    summary.to_parquet(out_dir / "summary.parquet", index=False)
    _plot(kg, cv, overlay, out_dir / "knee_criteria.png", quick)
    _print(summary, overlay, worst, t_geo, t_dyn, quick)
    return summary


def _print(summary: pd.DataFrame, overlay: pd.DataFrame, worst: float, t_geo: float, t_dyn: float,
           quick: bool) -> None:
    show = ["ligament", "axial_compression_mm", "critical_shear_neg_0deg_mm", "critical_shear_pos_0deg_mm",
            "critical_shear_neg_m10deg_mm", "critical_shear_pos_m10deg_mm", "critical_shear_neg_p10deg_mm",
            "critical_shear_pos_p10deg_mm", "rupture_bending_valgus_at_zero_shear_deg",
            "rupture_bending_varus_at_zero_shear_deg", "bending_with_crossing_deg"]
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        e0 = summary["strain_at_zero_shear_bending_pct"].iloc[0]
        print(f"Critical shear [mm] at the {summary['rupture_strain_pct'].iloc[0]:g} % rupture strain (seed 002), "
              f"strain L/l0 - 1 (l0 untensed; {e0:.1f} % in the unloaded pose); closed-form check {worst:.1e} m; "
              f"geometry {t_geo:.1f} s")
        print(summary[show].round(2).to_string(index=False))
        s_eevc = summary["eevc_shear_limit_mm"].iloc[0]
        b_eevc = summary["eevc_bending_limit_deg"].iloc[0]
        print(f"EEVC WG17 limits for comparison: shear {s_eevc:g} mm, bending {b_eevc:g} deg. Ratio of the smallest "
              "|critical shear| at 0 deg and 0 mm to the shear limit, and of the valgus rupture bending at zero "
              "shear to the bending limit:")
        for _, r in summary[summary["axial_compression_mm"] == 0.0].iterrows():
            s0 = np.nanmin(np.abs([r["critical_shear_neg_0deg_mm"], r["critical_shear_pos_0deg_mm"]]))
            print(f"  {r['ligament']:5s} shear {s0:6.2f} mm ({s0 / s_eevc:5.2f} x EEVC); valgus rupture bending "
                  f"{r['rupture_bending_valgus_at_zero_shear_deg']:6.2f} deg "
                  f"({r['rupture_bending_valgus_at_zero_shear_deg'] / b_eevc:5.2f} x EEVC)")
        if quick:
            print("dynamic overlay skipped (quick)")
        elif len(overlay):
            print(f"\nKnee pose at rupture, Kajzer rigs ({t_dyn:.0f} s):")
            cols = ["impact_side", "setup", "speed_kmh", "ligament", "rupture_ms", "first_rupture", "shear_mm",
                    "bending_deg", "axial_compression_mm", "drawer_mm", "simulated_strain_pct",
                    "reduced_pose_strain_pct"]
            print(overlay[cols].round(2).to_string(index=False))
        else:
            print(f"no ligament ruptured in the Kajzer rigs ({t_dyn:.0f} s)")


MARKERS = {("lateral", "shearing"): "o", ("lateral", "bending"): "s", ("medial", "shearing"): "^",
           ("medial", "bending"): "D"}


def _plot(kg: G.KneeGeometry, cv: pd.DataFrame, overlay: pd.DataFrame, path: Path, quick: bool) -> None:
    from mjxleg.viz import plots

    plt = plots.pyplot()
    fig, ax = plt.subplots(figsize=(13, 6.5))
    styles = {0.0: "-", 3.0: "--"}
    for li, name in enumerate(kg.names):
        colour = f"C{li}"
        for u in COMPRESSIONS_M:
            u_mm = u * MM
            sub = cv[(cv["ligament"] == name) & np.isclose(cv["axial_compression_mm"], u_mm)]
            labelled = False
            for branch in (-1, 1):
                br = sub[sub["branch"] == branch].groupby("bending_deg")["critical_shear_mm"].first()
                y = br.reindex(BENDING_DEG).to_numpy()  # NaN where this branch has no crossing: the line breaks
                if np.isfinite(y).any():
                    ax.plot(BENDING_DEG, y, styles.get(round(u_mm, 6), ":"), color=colour, lw=1.6,
                            label=None if labelled else f"{name}, {u_mm:g} mm compression")
                    labelled = True
        if len(overlay):
            mine = overlay[overlay["ligament"] == name]
            for (side, rig, v), g in mine.groupby(["impact_side", "setup", "speed_kmh"]):
                ax.plot(g["bending_deg"], g["shear_mm"], MARKERS[(side, rig)], color=colour, ms=8,
                        mfc=colour if v >= max(SPEEDS_KMH) else "none", mew=1.5)
    eevc_s = float(C.EEVC_KNEE_SHEAR_LIMIT) * MM
    eevc_b = float(C.EEVC_KNEE_BENDING_LIMIT) * DEG
    for y in (-eevc_s, eevc_s):
        ax.axhline(y, color="0.5", lw=0.8, ls=":")
    for x in (-eevc_b, eevc_b):
        ax.axvline(x, color="0.5", lw=0.8, ls=":")
    ax.plot([], [], ":", color="0.5", label="EEVC WG17 limits (6 mm, 15 deg)")
    for (side, rig), m in MARKERS.items():
        ax.plot([], [], m, color="k", mfc="none", label=f"Kajzer {rig}, {side} impact (filled: 40, open: 20 km/h)")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.axvline(0.0, color="k", lw=0.5)
    xs = np.concatenate([BENDING_DEG, overlay["bending_deg"].to_numpy(float)])
    ys = np.concatenate([[-SHEAR_LIMIT_M * MM, SHEAR_LIMIT_M * MM], overlay["shear_mm"].to_numpy(float)])
    ax.set_xlim(np.nanmin(xs) - 1, np.nanmax(xs) + 1)
    ax.set_ylim(np.nanmin(ys) - 2, np.nanmax(ys) + 2)
    ax.set_xlabel("knee bending angle [deg] (valgus +; centre under the lateral / medial condyle)")
    ax.set_ylabel("critical shear [mm] (tibia +x, medial, relative to the femur)")
    note = "dynamic overlay skipped (quick)" if quick else "markers: knee pose at each ligament's rupture (Kajzer rigs)"
    ax.set_title(f"Shear at which each ligament reaches {100 * float(C.LIG_RUPTURE_STRAIN):g} % strain "
                 f"(US 50th male, seed 002 ligaments)\n{note}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    plots.save(fig, path)
