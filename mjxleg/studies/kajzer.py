"""Study ``kajzer``: Kajzer's shearing and bending rigs at 20 and 40 km/h, and seed 002's parameter study.

Steps (seed 002):

1. Calibrate the femur support screws (``mjxleg.calibrate``) so the trochanter support peaks at
   1000 N in the 40 km/h shearing test (seed 002, after Kajzer et al. 1997).
2. Run both rigs at both speeds with the foot-ground friction at 50/100/200 % of 0.2 and the
   ligament stiffness at 50/100/200 %, on the leg struck on its lateral side (the design
   convention) and, mirrored, on its medial side: one batched sweep per side, the seed's 25 %
   rupture strain.
3. Seed 002 Table 2 wants the MCL first in the 40 km/h bending test, at 9-22 ms.  Where the
   reference run misses that window, the common rupture strain is fitted through
   ``mjxleg.calibrate`` (smooth rupture time of the MCL -> T_A = 15 ms) on the side whose bending
   test strains an MCL bundle most, and the whole sweep is rerun with the fitted value.
4. Report: ``summary.csv`` (one row per case), ``effects.csv`` (friction and stiffness ratios at
   10 and 25 ms beside the seed's statements), ``injury_timing.csv`` (first rupture against
   Table 2), ``calibration.csv`` and time-history plots with the Table 2 windows.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.injury import metrics as M
from mjxleg.model import published
from mjxleg.model.vocabulary import Side
from mjxleg.rigs import kajzer
from mjxleg.sweeps import results, runner

DESCRIPTION = ("Kajzer shearing/bending rigs at 20 and 40 km/h, friction and ligament-stiffness study, "
               "first rupture against seed 002 Table 2")
SIDES = ("lateral", "medial")
# The prediction's side per rig, stated before the run and the same at both speeds, for the loading the tests
# describe: shearing struck laterally below the knee (Kajzer et al. 1997, the seed's lateral shearing set-up);
# bending with the knee in valgus, where the tests' MCL ruptured.  With the femur held by its screws, a strike at
# the ankle from the medial side drives the ankle laterally and opens the knee medially (valgus); a lateral strike
# there bends it in varus.
PREDICTION_SIDE = {"shearing": Side.LATERAL.value, "bending": Side.MEDIAL.value}
SPEEDS_KMH = (20.0, 40.0)
FRICTION_FACTORS = (0.5, 1.0, 2.0)
STIFFNESS_FACTORS = (0.5, 1.0, 2.0)
# below these reference values (impactor off the leg, shear crossing zero) a ratio means nothing: NaN
RATIO_FLOOR = {"impact_force": 50.0, "shear": 1e-3, "bending": math.radians(1.0)}  # N, m, rad
RECORD = ("rig_shear", "rig_bending", "impactor_force", "support_force", "plate_x")
SEED_STATEMENTS = {
    "friction": ("seed 002: foot-ground friction has a negligible effect in the initial impact phase (shearing), "
                 "but at 0.4 the impact force lasts longer and bending angle and shear fall for t > 15 ms; "
                 "negligible throughout in the bending rig (free plate)"),
    "stiffness": ("seed 002: doubling the ligament stiffness lowers the shear at 10 ms about 2.5 times in the "
                  "shearing rig; in the bending rig the peak force hardly changes and the bending angle falls "
                  "slightly"),
}
COLUMNS = ["impact_side", "rupture_strain_source", "setup", "speed_kmh", "friction", "lig_stiffness_scale",
           "lig_rupture_strain_pct", "support_stiffness_Npmm", "peak_force_N", "peak_force_norm_N",
           "shear_at_10ms_mm", "peak_shear_mm", "peak_bending_deg", "min_bending_deg", "first_rupture",
           "first_rupture_ms", "in_table2_window", "support_force_N",
           "acl_rupture_ms", "pcl_rupture_ms", "lcl_rupture_ms", "mcl_rupture_ms", "pmcl_rupture_ms", "status"]



# ----------------------------------------------------------------------------------------------
# Calibration through mjxleg.calibrate (seed 002's two calibrated quantities)
# ----------------------------------------------------------------------------------------------
SUPPORT_BOUNDS = (1.0e3, 1.0e6)          # N/m: searched range of the support screw stiffness
RUPTURE_STRAIN_BOUNDS = (0.08, 0.30)     # searched range of the common rupture strain (literature 10-30 %)


def calibrate_supports(*, impact_side: str = Side.LATERAL, speed_kmh: float = 40.0, steps: int = 8,
                       starts=(float(C.KAJZER_SUPPORT_STIFFNESS), 0.1 * float(C.KAJZER_SUPPORT_STIFFNESS)),
                       duration: float = 0.035, verbose: bool = False, **overrides):
    """Fit ``support_stiffness`` so the trochanter support peaks at ``KAJZER_SUPPORT_FORCE_TARGET``
    in the shearing test (seed 002: ~1000 N at 40 km/h, after Kajzer et al. 1997).

    The hard peak is fitted (``smooth=False``): the support force is a smooth history, and the
    reference is a measured peak.  Damped Gauss-Newton from two starts (a decade apart) in one
    compiled step.  Returns the :class:`mjxleg.calibration.CalibrationResult`.
    """
    from mjxleg.calibration import GAUSS_NEWTON_DAMPING, GAUSS_NEWTON_OPTIMIZER, calibrate

    sc = kajzer.scenario(impact_side, duration=duration)
    p0 = kajzer.rig_params("shearing", speed_kmh, **overrides)
    ref = {"support_force": float(C.KAJZER_SUPPORT_FORCE_TARGET)}
    return calibrate(sc, p0, free=["support_stiffness"], reference=ref,
                     steps=steps, starts=np.asarray(starts, float).reshape(-1, 1),
                     bounds={"support_stiffness": SUPPORT_BOUNDS}, smooth=False, loss="mse_rel",
                     optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=GAUSS_NEWTON_DAMPING, verbose=verbose,
                     print_every=1 if verbose else None)


def mcl_rupture_time_loss(target_s: float):
    """Loss for ``calibrate``: relative error of the smooth MCL rupture time (the earlier of its two
    bundles, ``metrics.update_soft_rupture_time``) against ``target_s``."""
    import jax.numpy as jnp

    def loss(metrics, reference):
        t = jnp.minimum(metrics["soft_amcl_rupture_time"], metrics["soft_pmcl_rupture_time"])
        return jnp.abs(t - target_s) / target_s

    return loss


def calibrate_rupture_strain(*, impact_side: str, target_s: float, rig: str = "bending", speed_kmh: float = 40.0,
                             steps: int = 30, starts=((0.12,), (0.22,)), duration: float = 0.025,
                             verbose: bool = False, **overrides):
    """Fit the common ``lig_rupture_strain`` so the MCL of ``rig`` at ``speed_kmh`` ruptures at ``target_s``.

    The hard rupture time is a step function of the rupture strain, so the loss reads the smooth
    rupture time (time integral of the intact fraction), with the rupture mask annealed from wide
    to sharp by ``calibrate``.  Returns the :class:`mjxleg.calibration.CalibrationResult`.
    """
    from mjxleg.calibration import calibrate

    sc = kajzer.scenario(impact_side, duration=duration)
    p0 = kajzer.rig_params(rig, speed_kmh, **overrides)
    return calibrate(sc, p0, free=["lig_rupture_strain"], reference={"amcl_rupture_time": target_s},
                     loss=mcl_rupture_time_loss(target_s), steps=steps, starts=np.asarray(starts, float),
                     bounds={"lig_rupture_strain": RUPTURE_STRAIN_BOUNDS}, verbose=verbose,
                     print_every=2 if verbose else None)


def cases() -> pd.DataFrame:
    """The case grid: rig x speed x (friction factor, stiffness factor), each factor varied alone."""
    rows = []
    for rig in kajzer.RIGS:
        for v in SPEEDS_KMH:
            combos = [(f, 1.0) for f in FRICTION_FACTORS] + [(1.0, k) for k in STIFFNESS_FACTORS if k != 1.0]
            for f, k in combos:
                rows.append(dict(setup=rig, speed_kmh=v, friction=f * float(C.GROUND_FRICTION), lig_stiffness_scale=k))
    return pd.DataFrame(rows)


def render_plan(quick: bool = False):
    """``mjxleg render kajzer --variant N``: the lateral-side cases of ``cases()`` (seed 002's 25 % rupture
    strain, the default support stiffness; the study's fitted values are in its calibration.csv)."""
    cs = cases()
    g = _grid(cs, float(C.LIG_RUPTURE_STRAIN), float(C.KAJZER_SUPPORT_STIFFNESS))
    return kajzer.scenario("lateral", duration=0.010 if quick else 0.050), pd.DataFrame(g), kajzer.base_params()


def _is_reference(df: pd.DataFrame, friction: str = "friction"):
    """Mask of the reference cases: friction 0.2 (seed 002) and the reference ligament stiffness."""
    return (df["lig_stiffness_scale"] == 1.0) & np.isclose(df[friction], float(C.GROUND_FRICTION))


def _grid(cs: pd.DataFrame, rupture_strain: float, support_stiffness: float) -> dict:
    g = {k: [] for k in ("bumper_height", "plate_free", "speed", "ground_friction", "lig_stiffness_scale")}
    for _, c in cs.iterrows():
        for k, v in kajzer.rig_columns(c["setup"]).items():
            g[k].append(v)
        g["speed"].append(c["speed_kmh"] / 3.6)
        g["ground_friction"].append(c["friction"])
        g["lig_stiffness_scale"].append(c["lig_stiffness_scale"])
    n = len(cs)
    g["lig_rupture_strain"] = [rupture_strain] * n
    g["support_stiffness"] = [support_stiffness] * n
    return {k: np.asarray(v, float) for k, v in g.items()}


def _histories(sweep_dir: Path) -> dict:
    """variant -> {channel: (t, x)} with the trochanter support (index 0) for support_force."""
    h = results.load_histories(sweep_dir)
    out: dict = {}
    for (var, ch), g in h.groupby(["variant", "channel"]):
        g = g[g["index"] == 0]
        out.setdefault(int(var), {})[ch] = (g["time_s"].to_numpy(), g["value"].to_numpy(float))
    return out


def _in_window(rig: str, speed: float, name: str, t_ms: float, table2: pd.DataFrame) -> bool:
    row = table2[(table2["rig"] == rig) & (table2["speed_kmh"] == speed)].iloc[0]
    ok_lig = name in kajzer.MCL_PARTS if rig == "bending" else name in kajzer.CRUCIATE_OR_COLLATERAL
    return bool(ok_lig and np.isfinite(t_ms) and row["injury_min_ms"] <= t_ms <= row["injury_max_ms"])


def _summarise(df: pd.DataFrame, cs: pd.DataFrame, hist: dict, side: str, source: str) -> pd.DataFrame:
    table2 = published.seed002_table2()
    out = []
    for i, (_, r) in enumerate(df.iterrows()):
        c = cs.iloc[i]
        h = hist.get(int(r["variant"]), {})
        name, t_ms = kajzer.first_rupture(r)
        f = float(r["bumper_force_kN"]) * 1e3
        row = dict(impact_side=side, rupture_strain_source=source, setup=c["setup"], speed_kmh=c["speed_kmh"],
                   friction=c["friction"], lig_stiffness_scale=c["lig_stiffness_scale"],
                   lig_rupture_strain_pct=r["lig_rupture_strain_pct"],
                   support_stiffness_Npmm=r["support_stiffness_Npmm"],
                   peak_force_N=f,
                   peak_force_norm_N=float(M.mertz_normalised_force(f, kajzer.leg_mass(),
                                                                    float(C.KAJZER_STANDARD_LEG_MASS))),
                   shear_at_10ms_mm=1e3 * kajzer.value_at(*h["rig_shear"], 0.010) if "rig_shear" in h else math.nan,
                   peak_shear_mm=r["rig_peak_shear_mm"], peak_bending_deg=r["rig_peak_bending_deg"],
                   min_bending_deg=r["rig_min_bending_deg"], first_rupture=name, first_rupture_ms=t_ms,
                   in_table2_window=_in_window(c["setup"], c["speed_kmh"], name, t_ms, table2),
                   support_force_N=r["support_force_N"], status=r["status"])
        for key in kajzer.LIGAMENTS:
            row[f"{key}_rupture_ms"] = r[f"{key}_rupture_ms"]
        row["_variant"] = int(r["variant"])
        out.append(row)
    return pd.DataFrame(out)


def _effects(summary: pd.DataFrame, hists: dict) -> pd.DataFrame:
    """Ratios of force, shear and bending at 10 and 25 ms: friction x2 and x0.5, stiffness x2 and x0.5."""
    rows = []
    quantities = {"impact_force": "impactor_force", "shear": "rig_shear", "bending": "rig_bending"}
    for (side, src, rig, v), g in summary.groupby(["impact_side", "rupture_strain_source", "setup", "speed_kmh"]):
        h = hists[(side, src)]
        mu0 = float(C.GROUND_FRICTION)
        ref = g[_is_reference(g)].iloc[0]
        for factor, col, val in (("friction", "friction", 2 * mu0), ("friction", "friction", 0.5 * mu0),
                                 ("stiffness", "lig_stiffness_scale", 2.0), ("stiffness", "lig_stiffness_scale", 0.5)):
            other = "lig_stiffness_scale" if factor == "friction" else "friction"
            oval = 1.0 if factor == "friction" else mu0
            sel = g[np.isclose(g[col], val) & np.isclose(g[other], oval)]
            if sel.empty:
                continue
            var = sel.iloc[0]
            for qname, ch in quantities.items():
                for t_ms in (10.0, 25.0):
                    a = kajzer.value_at(*h[int(var["_variant"])][ch], t_ms / 1e3)
                    b = kajzer.value_at(*h[int(ref["_variant"])][ch], t_ms / 1e3)
                    rows.append(dict(impact_side=side, rupture_strain_source=src, setup=rig, speed_kmh=v,
                                     factor=factor, value=val, reference_value=mu0 if factor == "friction" else 1.0,
                                     quantity=qname, t_ms=t_ms, varied=a, reference=b, difference=a - b,
                                     ratio=a / b if abs(b) > RATIO_FLOOR[qname] else math.nan,
                                     seed_statement=SEED_STATEMENTS[factor]))
    return pd.DataFrame(rows)


def _load_or(path: Path, key: dict, fn):
    """Resume: reuse a calibration stored in ``path`` when it was made for the same ``key``."""
    if path.exists():
        d = json.loads(path.read_text())
        if d.get("key") == key:
            return d["result"]
    res = fn()
    path.write_text(json.dumps({"key": key, "result": res}, indent=1))
    return res


def _cal_row(name, r, target, unit, note) -> dict:
    return dict(quantity=name, fitted=float(list(r.values.values())[0]), unit=unit, target=target,
                final_loss=float(r.loss), model_value=float(list(r.metrics.values())[0]), steps=len(r.loss_history),
                n_simulations=int(r.n_simulations), compile_s=float(r.compile_s), wall_s=float(r.wall_s), note=note)


def run(out_dir: Path, *, quick: bool = False, chunk_size: int = 10) -> pd.DataFrame:
    """Run the study into ``out_dir``; ``quick`` = 15 ms, no calibrations, one side (tests)."""
    out_dir = Path(out_dir)
    duration = 0.015 if quick else 0.050
    sides = SIDES[:1] if quick else SIDES
    cs = cases()
    if quick:
        cs = cs[_is_reference(cs)].reset_index(drop=True)
    cal_rows = []

    # 1. support screws
    if quick:
        ks = float(C.KAJZER_SUPPORT_STIFFNESS)
    else:
        key = {"what": "support_stiffness", "target_N": float(C.KAJZER_SUPPORT_FORCE_TARGET)}
        res = _load_or(out_dir / "calibration_supports.json", key, lambda: _cal_row(
            "support_stiffness", calibrate_supports(verbose=True), float(C.KAJZER_SUPPORT_FORCE_TARGET),
            "N/m", "trochanter support peak -> 1000 N, shearing 40 km/h, lateral side (seed 002)"))
        cal_rows.append(res)
        ks = res["fitted"]
        print(f"[kajzer] support stiffness fitted: {ks / 1e3:.1f} N/mm (support peak {res['model_value']:.0f} N)")

    # 2. reference sweeps (seed 002's 25 % rupture strain)
    eps0 = float(C.LIG_RUPTURE_STRAIN)
    frames, hists, sweeps = [], {}, {}
    for side in sides:
        sc = kajzer.scenario(side, duration=duration, record=RECORD)
        d = out_dir / f"sweep_{side}_seed002"
        df = runner.sweep(sc.batched(chunk_size), _grid(cs, eps0, ks), base=kajzer.base_params(), out_dir=d)
        sweeps[side] = df
        hists[(side, "seed002")] = _histories(d)
        frames.append(_summarise(df, cs, hists[(side, "seed002")], side, "seed002"))
    summary = pd.concat(frames, ignore_index=True)

    # 3. the 40 km/h bending test: MCL first within Table 2?  If not, fit the rupture strain.
    if not quick:
        b40 = summary[(summary["setup"] == "bending") & (summary["speed_kmh"] == 40.0) & _is_reference(summary)]
        if not b40["in_table2_window"].any():
            side = _mcl_side(sweeps)
            t2 = published.seed002_table2()
            t_a = float(t2[(t2["rig"] == "bending") & (t2["speed_kmh"] == 40)]["t_a_ms"].iloc[0]) / 1e3
            key = {"what": "lig_rupture_strain", "side": side, "t_a_s": t_a, "support_stiffness": ks}
            res = _load_or(out_dir / "calibration_rupture.json", key, lambda: _cal_row(
                "lig_rupture_strain", calibrate_rupture_strain(impact_side=side, target_s=t_a,
                                                                      support_stiffness=ks, verbose=True),
                t_a, "1", f"smooth MCL rupture time -> T_A = {t_a * 1e3:.0f} ms, bending 40 km/h, {side} side "
                          "(seed 002 Table 2)"))
            cal_rows.append(res)
            eps = res["fitted"]
            print(f"[kajzer] rupture strain fitted on the {side} side: {100 * eps:.1f} %")
            for s in sides:
                sc = kajzer.scenario(s, duration=duration, record=RECORD)
                d = out_dir / f"sweep_{s}_fitted"
                df = runner.sweep(sc.batched(chunk_size), _grid(cs, eps, ks), base=kajzer.base_params(), out_dir=d)
                hists[(s, "fitted")] = _histories(d)
                summary = pd.concat([summary, _summarise(df, cs, hists[(s, "fitted")], s, "fitted")],
                                    ignore_index=True)

    effects = _effects(summary, hists) if not quick else pd.DataFrame()
    timing = _timing(summary)
    summary[COLUMNS].to_csv(out_dir / "summary.csv", index=False)
    summary[COLUMNS].to_parquet(out_dir / "summary.parquet", index=False)
    effects.to_csv(out_dir / "effects.csv", index=False)
    timing.to_csv(out_dir / "injury_timing.csv", index=False)
    pd.DataFrame(cal_rows).to_csv(out_dir / "calibration.csv", index=False)
    _print(summary, effects, timing, cal_rows)
    _plots(summary, hists, out_dir)
    return summary[COLUMNS]


def _mcl_side(sweeps: dict) -> str:
    """The side whose 40 km/h bending test strains an MCL bundle most (of the five ligaments).

    ``sweeps``: side -> the reference sweep's rows (``runner.sweep`` output, edge-unit columns)."""
    best, best_margin = None, -math.inf
    for side, df in sweeps.items():
        sel = df[(df["plate_free"] == 1.0) & np.isclose(df["speed_kmh"], 40.0)
                 & _is_reference(df, friction="ground_friction")].iloc[0]
        mcl = max(sel["mcl_strain_pct"], sel["pmcl_strain_pct"])
        other = max(sel["acl_strain_pct"], sel["pcl_strain_pct"], sel["lcl_strain_pct"])
        if mcl - other > best_margin:
            best, best_margin = side, mcl - other
    return best

def _timing(summary: pd.DataFrame) -> pd.DataFrame:
    """First rupture of the reference cases (friction 0.2, stiffness 1) against seed 002 Table 2."""
    t2 = published.seed002_table2()
    ref = summary[_is_reference(summary)]
    rows = []
    for _, r in ref.iterrows():
        t = t2[(t2["rig"] == r["setup"]) & (t2["speed_kmh"] == r["speed_kmh"])].iloc[0]
        rows.append(dict(impact_side=r["impact_side"], rupture_strain_source=r["rupture_strain_source"],
                         setup=r["setup"], speed_kmh=r["speed_kmh"], first_rupture=r["first_rupture"],
                         first_rupture_ms=r["first_rupture_ms"],
                         test_window_ms=f"{t['injury_min_ms']:g}-{t['injury_max_ms']:g}",
                         test_mean_ms=t["t_a_ms"], seed_model=(f"{t['seed_model_first_rupture']} at "
                                                                f"{t['seed_model_rupture_ms']:g} ms"
                                                                if isinstance(t["seed_model_first_rupture"], str)
                                                                else "not stated"),
                         in_table2_window=r["in_table2_window"]))
    return pd.DataFrame(rows)


def prediction(timing: pd.DataFrame) -> pd.DataFrame:
    """The prediction at seed 002's 25 %: each rig on its ``PREDICTION_SIDE``, both speeds (rows of ``timing``)."""
    sel = timing[(timing["rupture_strain_source"] == "seed002")
                 & (timing["impact_side"] == timing["setup"].map(PREDICTION_SIDE))]
    return sel.reset_index(drop=True)


def _print(summary, effects, timing, cal_rows) -> None:
    with pd.option_context("display.width", 220, "display.max_columns", 30):
        for r in cal_rows:
            print(f"calibrated {r['quantity']} = {r['fitted']:.4g} {r['unit']} (target {r['target']:g}, "
                  f"model {r['model_value']:.4g}, loss {r['final_loss']:.3g}; {r['note']})")
        print("\nFirst rupture against seed 002 Table 2 (friction 0.2, reference stiffness):")
        print(timing.round(1).to_string(index=False))
        pred = prediction(timing)
        if len(pred) == len(kajzer.RIGS) * len(SPEEDS_KMH):
            print(f"\nPrediction at seed 002's 25 % on the stated sides ({PREDICTION_SIDE}): "
                  f"{int(pred['in_table2_window'].sum())} of {len(pred)} first ruptures inside the tests' windows "
                  f"(seed 002's own model: 2 of 4)")
        if len(effects):
            show = effects[(effects["value"].isin([0.4, 2.0]))]
            print("\nParameter effects (ratio varied / reference) at 10 and 25 ms:")
            piv = show.pivot_table(index=["impact_side", "rupture_strain_source", "setup", "speed_kmh", "factor"],
                                   columns=["quantity", "t_ms"], values="ratio")
            print(piv.round(2).to_string())
            for s in SEED_STATEMENTS.values():
                print(f"  {s}")


def _plots(summary: pd.DataFrame, hists: dict, out_dir: Path) -> None:
    from matplotlib.figure import Figure

    t2 = published.seed002_table2()
    chans = [("impactor_force", "impact force [kN]", 1e-3), ("rig_shear", "shear D [mm]", 1e3),
             ("rig_bending", "bending angle β [deg]", 180 / math.pi)]
    for (side, src), h in hists.items():
        sub = summary[(summary["impact_side"] == side) & (summary["rupture_strain_source"] == src)]
        for rig in kajzer.RIGS:
            for v in SPEEDS_KMH:
                g = sub[(sub["setup"] == rig) & (sub["speed_kmh"] == v)]
                if g.empty:
                    continue
                w = t2[(t2["rig"] == rig) & (t2["speed_kmh"] == v)].iloc[0]
                fig = Figure(figsize=(15, 4))
                axes = fig.subplots(1, 3)
                is_ref = _is_reference(g)
                for ax, (ch, label, fac) in zip(axes, chans):
                    for idx, r in g.iterrows():
                        t, x = h[int(r["_variant"])][ch]
                        lab = f"μ={r['friction']:.2f}, k×{r['lig_stiffness_scale']:g}"
                        ls = "-" if r["lig_stiffness_scale"] == 1.0 else "--"
                        ax.plot(1e3 * t, fac * x, ls, label=lab)
                        if np.isfinite(r["first_rupture_ms"]) and is_ref.loc[idx]:
                            ax.axvline(r["first_rupture_ms"], color="k", lw=0.8, ls=":")
                    ax.axvspan(w["injury_min_ms"], w["injury_max_ms"], color="red", alpha=0.12,
                               label="Table 2: initial injury (tests)")
                    ax.axvline(w["window_all_ms"], color="gray", lw=1, ls="-.", label="validation window, all tests")
                    ax.axvline(w["window_ligament_ms"], color="gray", lw=1, ls="--",
                               label="validation window, ligament-only tests")
                    ax.set_xlabel("time [ms]")
                    ax.set_ylabel(label)
                    ax.grid(alpha=0.3)
                axes[0].legend(fontsize=7)
                first = g[is_ref]
                fr = first.iloc[0] if len(first) else None
                fr_txt = f"first rupture {fr['first_rupture']} at {fr['first_rupture_ms']:.1f} ms" if fr is not None \
                    and fr["first_rupture"] != "none" else "no rupture"
                fig.suptitle(f"Kajzer {rig} rig, {v:g} km/h, {side} impact, rupture strain "
                             f"{g['lig_rupture_strain_pct'].iloc[0]:.1f} % ({src}): {fr_txt} (dotted)")
                fig.tight_layout()
                fig.savefig(out_dir / f"histories_{side}_{src}_{rig}_{int(v)}kmh.png", dpi=90)
