"""Buttock-mass study (seed 004): which mass on an isolated limb reproduces the full body?

For each of the four front-ends of seed 004 (Shape 0-3, BLE heights 609-869 mm), at 40 km/h:

1. the full-body pedestrian (``setup="full_body"``, Chinese 50th male) is struck: this is our
   in-silico reference;
2. the isolated limb with 0-7 kg buttock mass (1 kg steps) is launched at the fixed front-end,
   all shapes and masses in one batched sweep;
3. the 10 metrics of seed 004 Tables A1/A2 are compared with the full body's by seed 004 Eq. (1),
   giving the grid optimum and the seed's criterion (smallest mass with every error <= 20 %);
4. the mass is calibrated by gradient (``mjxleg.calibrate``, two starts, optax adam) and the
   calibrated mass rerun, so its ``calib_loss`` compares with the grid;
5. jointly, buttock mass and ligament stiffness scale are calibrated against the full body, and the
   mass alone against seed 004's published full-body peaks (Tables A1/A2, Shapes 1 and 2).

Every shape uses one compiled scenario per body: the front-end heights are ``Params`` leaves
(``constants.FRONTENDS``), so the four shapes are rows of one batch.
"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path

import numpy as np
import optax
import pandas as pd

from mjxleg import constants as C
from mjxleg.calibration import GAUSS_NEWTON_DAMPING, GAUSS_NEWTON_OPTIMIZER, calibrate, loss_and_grad
from mjxleg.constants import AnthropometryName, FrontendName
from mjxleg.model import params as P
from mjxleg.model import published
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup
from mjxleg.studies import buttock_analysis as buttock
from mjxleg.sweeps import runner

DESCRIPTION = ("full-body pedestrian vs isolated limb with 0-7 kg buttock mass, 4 front-ends, grid and "
               "gradient-calibrated optimal mass vs BLE height (seed 004)")
SHAPES = tuple(C.FRONTENDS)
SHAPE_FIELDS = ("bumper_height", "ble_height", "lbs_height", "ble_setback", "lbs_setback")
METRICS = list(published.SEED004_METRICS)
ANTHROPOMETRY = AnthropometryName.CN50M            # seed 004: Chinese 50th-percentile male
MASSES = np.arange(0.0, 8.0, 1.0)  # kg, seed 004 Tables A1/A2
MASS_BOUNDS = (0.0, 15.0)          # kg: the calibration may look beyond the published 0-7 kg grid
STARTS = np.array([[1.0], [6.0]])  # kg: two starting points of the batched multi-start
JOINT_STARTS = np.array([[2.0, 0.8], [6.0, 1.5]])  # kg, -
LIG_SCALE_BOUNDS = (0.5, 2.0)
JOINT_STEPS = 12
STEPS = 25
LEARNING_RATE = 0.25              # adam, logit units, cosine-decayed to 5 % over the steps
KINEMATICS_DURATION = 0.150        # s: long enough to see the pedestrian rotate onto the bonnet
SNAPSHOT_MS = (0, 25, 50, 75, 100, 125, 150)
HISTORY_CHANNELS = ("section_moment", "lig_elongation", "part_force")
SUMMARY_COLUMNS = ["shape", "bleh_mm", "butt_mass_kg", *METRICS,
                   *[f"{buttock.RELERR_PREFIX}{m}" for m in METRICS], "mean_relerr", "status"]
OPTIMAL_COLUMNS = ["shape", "bleh_mm", "grid_optimal_kg", "mass_all_within_20pct_kg", "gradient_optimal_kg",
                   "published_optimal_kg", "calib_steps", "calib_loss", "calib_wall_s"]


def scenarios(quick: bool = False) -> dict:
    """The three compiled structures: the isolated limb, the full body, and the full body's long run."""
    dur = 0.010 if quick else float(C.DEFAULT_DURATION)
    iso = Scenario(anthropometry=ANTHROPOMETRY, setup=Setup.ISOLATED, frontend=FrontendName.SHAPE1, duration=dur)
    full = Scenario(anthropometry=ANTHROPOMETRY, setup=Setup.FULL_BODY, frontend=FrontendName.SHAPE1, duration=dur,
                    record=HISTORY_CHANNELS + ("xpos",), record_every=10)
    kin = Scenario(anthropometry=ANTHROPOMETRY, setup=Setup.FULL_BODY, frontend=FrontendName.SHAPE1,
                   duration=0.020 if quick else KINEMATICS_DURATION, record=("xpos", "vehicle_x"),
                   record_every=50 if not quick else 10)
    return {"isolated": iso, "full": full, "kinematics": kin}


def shape_params(shape: str) -> dict:
    """The SI front-end fields of one shape (``constants.FRONTENDS``)."""
    fe = C.FRONTENDS[shape]
    return {f: float(getattr(fe, f)) for f in SHAPE_FIELDS}


def shape_base(shape: str) -> P.Params:
    return P.default_params(shape)


@functools.lru_cache(maxsize=8)
def optimizer(steps: int):
    """adam with a cosine-decayed step (logit coordinates of the bounded parameters)."""
    return optax.adam(optax.cosine_decay_schedule(LEARNING_RATE, max(steps, 1), alpha=0.05))


def _grid(shapes, masses) -> pd.DataFrame:
    rows = [{"butt_mass": m, **shape_params(s)} for s in shapes for m in masses]
    return pd.DataFrame(rows)


def render_plan(quick: bool = False):
    """``mjxleg render buttock_mass --variant N``: the isolated-limb grid, shape-major (shape x mass)."""
    shapes = ("shape1", "shape2") if quick else SHAPES
    return scenarios(quick)["isolated"], _grid(shapes, np.array([0.0, 4.0]) if quick else MASSES), shape_base("shape1")


def _shape_of(df: pd.DataFrame, shapes) -> list:
    """Shape name of each row from its BLE height."""
    ble = {round(float(C.FRONTENDS[s].ble_height) * 1e3, 3): s for s in shapes}
    return [ble[round(float(h), 3)] for h in df["ble_height_mm"]]


def run(out_dir: Path, *, quick: bool = False, chunk_size: int = 16, steps: int | None = None) -> pd.DataFrame:
    out_dir = Path(out_dir)
    shapes = ("shape1", "shape2") if quick else SHAPES
    masses = np.array([0.0, 4.0]) if quick else MASSES
    steps = (3 if quick else STEPS) if steps is None else steps
    sc = scenarios(quick)

    # 1. full-body references, all shapes in one batch
    t0 = time.perf_counter()
    full = runner.sweep(sc["full"].batched(len(shapes)), pd.DataFrame([shape_params(s) for s in shapes]),
                     out_dir=out_dir / "full_body", progress=False)
    full.insert(0, "shape", _shape_of(full, shapes))
    full.to_csv(out_dir / "full_body.csv", index=False)
    print(f"full body: {len(shapes)} shapes in {time.perf_counter() - t0:.0f} s")
    kin = runner.sweep(sc["kinematics"].batched(len(shapes)), pd.DataFrame([shape_params(s) for s in shapes]),
                    out_dir=out_dir / "full_body_kinematics", progress=False)

    # 2. the isolated limb, every shape x mass in one sweep
    t0 = time.perf_counter()
    iso = runner.sweep(sc["isolated"].batched(min(chunk_size, len(shapes) * len(masses))), _grid(shapes, masses),
                    out_dir=out_dir / "isolated", progress=False)
    grid_wall = _grid_wall(out_dir / "isolated", time.perf_counter() - t0)
    iso.insert(0, "shape", _shape_of(iso, shapes))

    # 3. Eq. (1) errors against the full body, per shape
    parts = []
    for s in shapes:
        ref = full.loc[full["shape"] == s, METRICS].iloc[0]
        e = buttock.relative_errors(iso[iso["shape"] == s].reset_index(drop=True), ref)
        parts.append(e)
    summary = pd.concat(parts, ignore_index=True)
    summary["bleh_mm"] = summary["ble_height_mm"]
    summary[SUMMARY_COLUMNS].to_csv(out_dir / "summary.csv", index=False)
    summary.to_parquet(out_dir / "summary.parquet", index=False)
    opt = buttock.optimal_by_shape(summary).rename(columns={"within_tol_kg": "mass_all_within_20pct_kg"})

    # 4. gradient calibration of the mass against the full body, per shape, then a rerun
    pub_opt = published.seed004_optimal_mass().set_index("shape")["optimal_mass_kg"]
    cal_rows, cost_rows = [], []
    for s in shapes:
        ref = full.loc[full["shape"] == s, METRICS].iloc[0]
        r = calibrate(sc["isolated"], shape_base(s), free=["butt_mass"], reference=ref, steps=steps,
                            starts=STARTS, bounds={"butt_mass": MASS_BOUNDS}, optimizer=optimizer(steps),
                            verbose=not quick, print_every=5)
        cal_rows.append({"shape": s, "gradient_optimal_kg": r.values["butt_mass"], "calib_steps": steps,
                         "calib_soft_loss": r.loss, "calib_wall_s": r.wall_s, "calib_compile_s": r.compile_s,
                         "calib_simulations": r.n_simulations,
                         **{f"start_{i}_kg": float(v) for i, v in enumerate(r.final_values[:, 0])}})
        cost_rows.append(_cost_row(sc["isolated"], s, ref, r, masses, grid_wall / len(shapes)))
    cal = pd.DataFrame(cal_rows)
    at_fit = pd.DataFrame([{"butt_mass": float(row.gradient_optimal_kg), **shape_params(row.shape)}
                           for row in cal.itertuples()])
    rerun = runner.sweep(sc["isolated"].batched(max(len(shapes), 2)), at_fit, progress=False)
    rerun.insert(0, "shape", list(cal["shape"]))
    for i, s in enumerate(shapes):
        ref = full.loc[full["shape"] == s, METRICS].iloc[0]
        e = buttock.relative_errors(rerun.iloc[[i]].reset_index(drop=True), ref)
        cal.loc[cal["shape"] == s, "calib_loss"] = float(e["mean_relerr"].iloc[0])
    opt = opt.merge(cal, on="shape")
    opt["published_optimal_kg"] = [float(pub_opt.get(s, math.nan)) for s in opt["shape"]]
    opt[OPTIMAL_COLUMNS].to_csv(out_dir / "optimal_mass.csv", index=False)
    opt.to_csv(out_dir / "optimal_mass_details.csv", index=False)
    cost = pd.DataFrame(cost_rows)
    cost.to_csv(out_dir / "calibration_cost.csv", index=False)

    # 5. joint calibration (mass + ligament stiffness) and the published-reference path
    joint = _joint_calibration(sc["isolated"], full, "shape2" if "shape2" in shapes else shapes[0], steps, quick)
    joint.to_csv(out_dir / "joint_calibration.csv", index=False)
    pubcal = _published_calibration(sc["isolated"], steps, quick)
    pubcal.to_csv(out_dir / "published_calibration.csv", index=False)

    # 6. laws and plots
    laws = _laws(opt)
    pd.DataFrame([{"data": k, "kind": law.kind, "formula": law.formula, "rms_residual_kg": law.rms_residual_kg}
                  for k, law in laws.items()]).to_csv(out_dir / "mass_law.csv", index=False)
    plot_opt = opt.rename(columns={"mass_all_within_20pct_kg": "within_tol_kg"})
    buttock.plot_error_vs_mass(summary, out_dir / "error_vs_mass.png")
    buttock.plot_optimal_mass(plot_opt, published.seed004_optimal_mass(), list(laws.values()) or None,
                              out_dir / "optimal_mass_vs_bleh.png")
    sc_full, sc_kin = sc["full"], sc["kinematics"]
    plot_kinematics(out_dir / "full_body_kinematics", sc_kin, kin, out_dir / "full_body_kinematics.png")
    plot_histories(out_dir / "full_body", sc_full, full, out_dir / "isolated", iso,
                   out_dir / "full_body_histories.png")
    seed004_comparison(full, summary).to_csv(out_dir / "comparison_seed004.csv", index=False)
    _print(summary, opt, cost, joint, pubcal, full)
    return summary[SUMMARY_COLUMNS]


def _grid_wall(sweep_dir: Path, elapsed: float) -> float:
    """Wall time (compile included) of the isolated grid sweep: this run's, or the first run's when
    the sweep was resumed from disk (a resumed sweep costs nothing and would hide the grid's cost)."""
    import json
    f = sweep_dir / "grid_wall_s.json"
    if f.exists():
        return float(json.loads(f.read_text())["grid_wall_s"])
    f.write_text(json.dumps({"grid_wall_s": elapsed}))
    return elapsed


def _cost_row(sc_iso, shape, ref, r, masses, grid_wall_per_shape) -> dict:
    """Simulations and wall time of the grid and of the gradient to reach the grid's best loss.

    Both losses are the calibration's own (smooth metrics, sharp rupture mask): the grid masses are
    evaluated with ``calibrate.loss_and_grad`` in pairs, which reuses the calibration's compile.
    """
    pts = np.asarray(masses, float)
    if len(pts) % len(STARTS):
        pts = np.concatenate([pts, pts[-1:]])
    grid_loss = []
    for i in range(0, len(pts), len(STARTS)):
        ev = loss_and_grad(sc_iso, shape_base(shape), free=["butt_mass"], reference=ref,
                                 at=pts[i:i + len(STARTS), None], bounds={"butt_mass": MASS_BOUNDS},
                                 optimizer=optimizer(len(r.loss_history)))
        grid_loss.extend(ev.loss.tolist())
    grid_loss = np.asarray(grid_loss[:len(masses)])
    best = float(np.min(grid_loss))
    hist = np.asarray(r.loss_history)
    reach = np.nonzero(hist <= best)[0]
    k = int(reach[0]) if len(reach) else None
    run_s = max(r.wall_s - r.compile_s, 0.0)
    per_step = run_s / max(len(hist), 1)
    return {"shape": shape, "grid_simulations": len(masses), "grid_wall_s": grid_wall_per_shape,
            "grid_best_soft_loss": best, "grid_best_kg": float(masses[int(np.argmin(grid_loss))]),
            "calib_final_soft_loss": float(r.loss), "calib_steps_to_grid_loss": k,
            "calib_simulations_to_grid_loss": None if k is None else (k + 1) * len(STARTS),
            "calib_wall_s_to_grid_loss": None if k is None else per_step * (k + 1),
            "calib_simulations_total": r.n_simulations, "calib_run_wall_s": run_s,
            "calib_compile_s": r.compile_s}


def _joint_calibration(sc_iso, full, shape, steps, quick) -> pd.DataFrame:
    ref = full.loc[full["shape"] == shape, METRICS].iloc[0]
    # two correlated parameters (both raise the femur moments): the damped Gauss-Newton recipe of
    # mjxleg.calibrate, which tests/test_calibrate.py shows recovers both from either start
    r = calibrate(sc_iso, shape_base(shape), free=["butt_mass", "lig_stiffness_scale"], reference=ref,
                        steps=min(steps, JOINT_STEPS), starts=JOINT_STARTS, loss="mse_rel",
                        optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=GAUSS_NEWTON_DAMPING,
                        bounds={"butt_mass": MASS_BOUNDS, "lig_stiffness_scale": LIG_SCALE_BOUNDS},
                        verbose=not quick, print_every=3)
    df = r.per_start()
    df.insert(0, "shape", shape)
    df["reference"] = "full_body (mjxleg)"
    df["loss"] = "mse_rel (Gauss-Newton)"
    df["calib_wall_s"] = r.wall_s
    return df


def _published_calibration(sc_iso, steps, quick) -> pd.DataFrame:
    """Buttock mass against seed 004's published full-body peaks (Tables A1/A2)."""
    tab = published.seed004_tables()
    rows = []
    for shape in ("shape1", "shape2"):
        ref = tab[(tab["shape"] == shape) & (tab["model"] == "full")][METRICS].iloc[0]
        r = calibrate(sc_iso, shape_base(shape), free=["butt_mass"], reference=ref, steps=steps,
                            starts=STARTS, bounds={"butt_mass": MASS_BOUNDS}, optimizer=optimizer(steps),
                            verbose=not quick, print_every=5)
        rows.append({"shape": shape, "reference": "seed 004 Table " + ("A1" if shape == "shape1" else "A2"),
                     "gradient_optimal_kg": r.values["butt_mass"], "calib_soft_loss": r.loss,
                     "seed004_optimal_kg": float(published.seed004_optimal_mass().set_index("shape")
                                                 .loc[shape, "optimal_mass_kg"]),
                     "calib_wall_s": r.wall_s})
    return pd.DataFrame(rows)


def seed004_comparison(full: pd.DataFrame, summary: pd.DataFrame) -> pd.DataFrame:
    """Ours next to seed 004 Tables A1/A2 (Shapes 1 and 2): full body and isolated limb, per mass.

    One row per (shape, model, mass) the seed tabulates, with ``<metric>`` (ours),
    ``<metric>_seed004`` and ``<metric>_ratio`` (ours / published).
    """
    tab = published.seed004_tables()
    rows = []
    for _, ref in tab.iterrows():
        s = ref["shape"]
        if ref["model"] == "full":
            ours = full[full["shape"] == s]
        else:
            ours = summary[(summary["shape"] == s) & np.isclose(summary["butt_mass_kg"], ref["butt_mass_kg"])]
        if ours.empty:
            continue
        row = {"shape": s, "model": ref["model"], "butt_mass_kg": ref["butt_mass_kg"]}
        for m in METRICS:
            row[m] = float(ours[m].iloc[0])
            row[f"{m}_seed004"] = float(ref[m])
            row[f"{m}_ratio"] = row[m] / float(ref[m])
        rows.append(row)
    return pd.DataFrame(rows)


def _laws(opt: pd.DataFrame) -> dict:
    laws = {}
    for col in ("grid_optimal_kg", "gradient_optimal_kg"):
        d = opt[["bleh_mm", col]].dropna()
        if d["bleh_mm"].nunique() >= 2:
            laws[col] = buttock.fit_mass_law(d["bleh_mm"].to_numpy(), d[col].to_numpy(), kind="linear")
    return laws


# ----------------------------------------------------------------------------------------------
# Full-body pictures
# ----------------------------------------------------------------------------------------------
def _chains(lm) -> list:
    """Body-origin chains to draw as a stick figure: head-torso-pelvis, and each leg to the foot."""
    import mujoco

    def bid(n):
        return mujoco.mj_name2id(lm.mj, mujoco.mjtObj.mjOBJ_BODY, n)

    spine = [bid("head"), bid("torso"), bid("pelvis")]
    legs = []
    for limb in lm.limbs:
        legs.append([bid("pelvis"), *[int(b) for b in limb.segment_body], int(limb.foot_body)])
    return [spine, *legs]


def _xpos(hist_dir, variant, nbody) -> tuple:
    from mjxleg.sweeps import results
    h = results.load_histories(hist_dir, channels="xpos", variants=variant)
    t = np.sort(h["time_s"].unique())
    v = h["value"].to_numpy().reshape(len(t), nbody, 3)
    return t, v


def plot_kinematics(hist_dir: Path, sc: Scenario, runs: pd.DataFrame, path: Path) -> Path:
    """Stick figures viewed from behind (x-z plane) at ``SNAPSHOT_MS``, one row per shape, with the front-end."""
    import matplotlib.patches
    from matplotlib.figure import Figure

    from mjxleg.sweeps import results
    lm = sc.model()
    chains = _chains(lm)
    shapes = list(runs["shape"]) if "shape" in runs.columns else _shape_of(runs, SHAPES)
    veh = results.load_histories(hist_dir, channels="vehicle_x")
    times = [t for t in SNAPSHOT_MS if t <= sc.duration * 1e3 + 1e-9]
    fig = Figure(figsize=(2.0 * len(times), 2.6 * len(shapes)))
    axes = fig.subplots(len(shapes), len(times),
                             squeeze=False, sharex=True, sharey=True)
    for i, s in enumerate(shapes):
        t, xp = _xpos(hist_dir, i, lm.mj.nbody)
        vx = veh[veh["variant"] == i].sort_values("time_s")["value"].to_numpy()
        fe = C.FRONTENDS[s]
        for j, tm in enumerate(times):
            ax = axes[i][j]
            k = int(np.argmin(np.abs(t * 1e3 - tm)))
            for c, ch in enumerate(chains):
                ax.plot(xp[k, ch, 0], xp[k, ch, 2], "-o", ms=2, lw=1.5, color=("C3" if c == 1 else "C0" if c else "k"))
            x0 = vx[k]
            for part, r in (("bumper", fe.bumper_radius), ("ble", fe.ble_radius), ("lbs", fe.lbs_radius)):
                sb = 0.0 if part == "bumper" else getattr(fe, f"{part}_setback")
                ax.add_patch(matplotlib.patches.Circle((x0 - sb - r, getattr(fe, f"{part}_height")), r, color="0.4"))
            zb = fe.ble_height + fe.ble_radius
            xb = x0 - fe.ble_setback - fe.ble_radius
            ax.plot([xb - 1.0, xb], [zb, zb], color="0.4", lw=2)
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.set_aspect("equal")
            ax.set_xlim(-0.9, 1.9)
            ax.set_ylim(-0.05, 1.8)
            if i == 0:
                ax.set_title(f"{tm:g} ms", fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{s}\nz [m]", fontsize=8)
            ax.tick_params(labelsize=6)
    fig.suptitle("Full-body pedestrian (Chinese 50th male) struck at 40 km/h, viewed from behind; "
                 "struck leg red, other leg blue", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


def plot_histories(full_dir: Path, sc: Scenario, full: pd.DataFrame, iso_dir: Path, iso: pd.DataFrame,
                   path: Path) -> Path:
    """Struck-leg time histories of the full body per shape: bone moments, ligament elongations, forces."""
    from matplotlib.figure import Figure

    from mjxleg.model.build import SECTIONS
    from mjxleg.sweeps import results
    lm = sc.model()
    names = [n.lower() for n in lm.ligaments.names]
    lig_idx = {"mcl": names.index("amcl"), "acl": names.index("acl"), "pcl": names.index("pcl")}
    h = results.load_histories(full_dir, channels=list(HISTORY_CHANNELS))
    shapes = list(full["shape"])
    fig = Figure(figsize=(16, 2.8 * len(shapes)))
    axes = fig.subplots(len(shapes), 4, squeeze=False, sharex=True)
    for i, s in enumerate(shapes):
        hv = h[h["variant"] == i]

        def series(ch, idx, hv=hv):
            d = hv[(hv["channel"] == ch) & (hv["index"] == idx)].sort_values("time_s")
            return d["time_s"].to_numpy() * 1e3, d["value"].to_numpy()

        for k, sec in enumerate(SECTIONS[:3]):
            t, v = series("section_moment", k)
            axes[i][0].plot(t, np.abs(v), label=sec)
        for k, sec in enumerate(SECTIONS[3:]):
            t, v = series("section_moment", 3 + k)
            axes[i][1].plot(t, np.abs(v), label=sec)
        for lab, idx in lig_idx.items():
            t, v = series("lig_elongation", idx)
            axes[i][2].plot(t, v * 1e3, label=lab.upper())
        for k, part in enumerate(("bumper", "BLE", "LBS")):
            t, v = series("part_force", k)
            axes[i][3].plot(t, v * 1e-3, label=part)
        axes[i][0].set_ylabel(f"{s}\n|femur moment| [N m]")
        axes[i][1].set_ylabel("|tibia moment| [N m]")
        axes[i][2].set_ylabel("elongation [mm]")
        axes[i][3].set_ylabel("contact force [kN]")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("time [ms]")
    fig.suptitle("Full-body pedestrian: struck-leg time histories (40 km/h)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def _print(summary, opt, cost, joint, pubcal, full) -> None:
    with pd.option_context("display.width", 220, "display.max_columns", 30):
        print("\nFull-body references (struck leg, 50 ms):")
        print(full[["shape", *METRICS]].round(1).to_string(index=False))
        print("\nIsolated limb vs full body, seed 004 Eq. (1), mean |relative error|:")
        piv = summary.pivot(index="butt_mass_kg", columns="shape", values="mean_relerr")
        print((100 * piv).round(1).to_string())
        print("\nOptimal buttock mass:")
        print(opt[OPTIMAL_COLUMNS].round(3).to_string(index=False))
        print("\nCost, grid vs gradient, to the grid's best loss (calibration loss):")
        print(cost.round(3).to_string(index=False))
        print("\nJoint calibration (buttock mass + ligament stiffness scale) against the full body:")
        print(joint.round(4).to_string(index=False))
        print("\nButtock mass calibrated against seed 004's published full-body peaks:")
        print(pubcal.round(3).to_string(index=False))
