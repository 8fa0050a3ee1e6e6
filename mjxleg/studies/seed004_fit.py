"""seed004_fit: fit the car's front-end inputs to seed 004's full-body peaks, the human fixed; predict the rest.

**The fit.** Our full-body pedestrian (``setup="full_body"``, Chinese 50th male) is struck by the
Shape 1 and Shape 2 front-ends at 40 km/h.  Its free inputs are fitted, by
``mjxleg.calibration.lsq.calibrate_batched`` (the calibration API's batched least squares), to the ``full`` rows
of seed 004 Tables A1 and A2 and to nothing else (``reference_rows``):

* free (``FREE``, the car's inputs marked ASSUMPTION that the references identify): the force scales of the
  bumper, BLE and lower-stiffener characteristics and the front-end damping, shared by every shape (seed 004
  Sec. 2.2 scaled Shape 2 from Shape 1 "to maintain the equivalent front-end stiffness");
* fixed: the human, as the human set ``HUMAN_SET`` gives it (``pmhs_components``: the bone EI fitted to PMHS
  femur tests by the study ``components``).  A human input is never fitted to a car-front reference;
* compared (``FIT_COLUMNS``): the 7 bone moments of both shapes and the MCL rupture time of each (seed 004
  Sec. 4.1: the MCL "breaks ... at 20 ms" in Shape 1 and "at about 22.5 ms" in Shape 2; ``RUPTURE_TARGET``,
  the smooth rupture time of our anterior MCL): 16 numbers;
* ligament rupture is on in the fit, at seed 002's 25 %, as seed 004's ligaments ruptured.  The MCL, ACL
  and PCL elongations are reported, not fitted: seed 004 read each "at the time of rupture occurring or
  maximum value", and its 29-31 mm (MCL) are elongations of a disrupted FE knee; ours is reported at
  rupture (``mcl_elongation_at_rupture_mm``) beside its peak;
* the Jacobian is forward differences in one batched rollout, not jax derivatives: for the full body the
  forward-mode step of ``mjxleg.calibrate`` took 311 s to compile and over 9 minutes per step on 2 cores
  (2 cases x 2 starts x 5 tangents), where one batched call of the fit's 10 variants takes 0.3 s
  (docs/calibration.md);
* sourced values stay as sourced: the knee's ligaments (``vivaplus``: the VIVA+ model's lengths, pretension and
  stiffness), seed 002's condyle stiffness, the anthropometry and the front-end heights.

Shapes 0 and 3 are not fitted: they take the same characteristics (the shared structure stiffness
above) at their own heights (``constants.FRONTENDS``).

**Predictions (never fitted)**, written to ``predictions.csv``: the isolated limb at 0-7 kg on
Shapes 1 and 2 against the isolated columns of Tables A1/A2, and the grid-optimal buttock mass of
Shapes 0-3 against seed 004 Fig. 14.

Outputs: ``fit.csv``, ``parameters.csv``, ``loss_history.csv``, ``predictions.csv``,
``isolated.csv``, ``full_body.csv``, ``seed004_fullbody.json`` (the parameter set, with its
provenance; copy it to ``mjxleg/model/data/paramsets/`` to install it) and ``fit_vs_seed.png``.
"""

from __future__ import annotations

import datetime
import hashlib
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg import rollout
from mjxleg.calibration.lsq import calibrate_batched, on_bound
from mjxleg.constants import AnthropometryName, FrontendName
from mjxleg.model import data, paramsets, published
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup
from mjxleg.studies import buttock_analysis as buttock
from mjxleg.sweeps import results, store

DESCRIPTION = ("fit the car (front-end force scales, damping) to seed 004's full-body peaks (Tables A1/A2, Full), the "
               "human fixed at pmhs_components; predict the isolated limb and the optimal buttock masses")
SET_NAME = paramsets.DEFAULT
HUMAN_SET = "pmhs_components"   # the human the car is fitted with (paramsets: the car set cites it)
ANTHROPOMETRY = AnthropometryName.CN50M
FIT_SHAPES = ("shape1", "shape2")
ALL_SHAPES = ("shape0", "shape1", "shape2", "shape3")
SHAPE_FIELDS = ("bumper_height", "ble_height", "lbs_height", "ble_setback", "lbs_setback")
METRICS = tuple(published.SEED004_METRICS)
UNFITTED_METRICS = ("mcl_elongation_mm", "acl_elongation_mm", "pcl_elongation_mm")
FIT_METRICS = tuple(m for m in METRICS if m not in UNFITTED_METRICS)
RUPTURE_TARGET = "soft_amcl_rupture_time"   # SI metric (s): the smooth rupture time of our MCL (seed 004's MCL)
FIT_COLUMNS = FIT_METRICS + (RUPTURE_TARGET,)
RUPTURE_OFF_STRAIN = 2.0   # 200 % strain: no ligament of the model reaches it in these impacts
FREE = ("bumper_stiffness_scale", "ble_stiffness_scale", "lbs_stiffness_scale", "frontend_damping")
UNITS = {"bumper_stiffness_scale": "1", "ble_stiffness_scale": "1", "lbs_stiffness_scale": "1",
         "frontend_damping": "N s/m"}
SCOPES = {n: "seed004_frontend" for n in FREE}
# Bounds: what we can defend without a transcribed corridor.  The front-end curves (constants.FRONTENDS)
# reach 14-15 kN at 120 mm; a tenth of that (1.4 kN at 120 mm) is softer than any bumper or BLE we know
# of, twice is a stiff SUV.
BOUNDS = {"bumper_stiffness_scale": (0.1, 2.0), "ble_stiffness_scale": (0.1, 2.0),
          "lbs_stiffness_scale": (0.1, 2.0), "frontend_damping": (10.0, 1000.0)}
BOUND_REASONS = {
    "bumper_stiffness_scale": "x0.1-x2 of the generic curve (1.5-30 kN at 120 mm): softer than any bumper we know "
                              "of to a stiff SUV; no corridor transcribed (Martinez et al. 2007)",
    "ble_stiffness_scale": "x0.1-x2 of the generic curve (1.4-28 kN at 120 mm); no corridor transcribed",
    "lbs_stiffness_scale": "x0.1-x2 of the generic curve (1.4-28 kN at 120 mm); no corridor transcribed",
    "frontend_damping": "10-1000 N s/m per contact: 0.1-11 kN at the 11 m/s closing speed, from a negligible "
                        "viscous term to one as large as the elastic force",
}
# six starts (bumper, BLE, LBS, damping N s/m): the assumed values and five spread over the soft half of the
# box, where the first fits went; the response is rough (hard peaks), so one start is not enough
STARTS = np.array([[1.0, 1.0, 1.0, 100.0], [0.3, 0.3, 0.3, 30.0], [0.15, 0.12, 0.5, 100.0],
                   [0.5, 0.2, 1.0, 20.0], [0.2, 0.15, 0.2, 50.0], [0.12, 0.12, 1.5, 300.0]])
MAX_NFEV = 20
FD_STEP = 0.02
MASSES = np.arange(0.0, 8.0, 1.0)


def scenario(quick: bool = False, setup: str = Setup.FULL_BODY) -> Scenario:
    """The fit's structure: always on the ``assumed`` set, so a fit never starts from an earlier fit."""
    return Scenario(anthropometry=ANTHROPOMETRY, setup=setup, frontend=FrontendName.SHAPE1,
                    duration=0.010 if quick else float(C.DEFAULT_DURATION), param_set=paramsets.ASSUMED)


def shape_fields(shape: str) -> dict:
    fe = C.FRONTENDS[shape]
    return {f: float(getattr(fe, f)) for f in SHAPE_FIELDS}


def case_params(shape: str, param_set: str = HUMAN_SET, rupture: bool = True) -> P.Params:
    """One shape's Params on ``param_set`` (default the human set the car is fitted with, no car entry)."""
    p = P.default_params(shape, param_set).replace(**shape_fields(shape))
    return p if rupture else p.replace(lig_rupture_strain=RUPTURE_OFF_STRAIN)


def reference_rows(table: pd.DataFrame) -> list:
    """The fit's reference: the ``full`` rows of Shapes 1 and 2, ``FIT_METRICS`` only (nothing else is read), and
    the MCL rupture time of seed 004 Sec. 4.1 (``RUPTURE_TARGET``, s)."""
    full = table[table["model"] == "full"].set_index("shape")
    rows = []
    for s in FIT_SHAPES:
        r = full.loc[s, list(FIT_METRICS)].astype(float)
        r[RUPTURE_TARGET] = published.SEED004_MCL_RUPTURE_TIME[s]
        rows.append(r)
    return rows


def fit(table: pd.DataFrame | None = None, *, quick: bool = False, verbose: bool = True, starts=None,
        setup: str = Setup.FULL_BODY):
    """Run the calibration; returns the ``BatchedFitResult``.

    ``starts``: the (nstart, 4) starting values (default ``STARTS``, or its first row when ``quick``); each
    start's fit is independent of the others.  ``setup``: the model the fit simulates (the study fits the
    full body; the tests of what the fit reads run it on the isolated limb, a smaller program to compile)."""
    table = published.seed004_tables() if table is None else table
    p0 = P.stack([case_params(s) for s in FIT_SHAPES])
    if starts is None:
        starts = STARTS[:1] if quick else STARTS
    return calibrate_batched(scenario(quick, setup), p0, free=FREE, reference=reference_rows(table),
                             bounds=BOUNDS, starts=starts, max_nfev=2 if quick else MAX_NFEV, fd_step=FD_STEP,
                             verbose=verbose)


def _table_digest() -> str:
    path = data.path("seed004_tables_A1_A2.csv")
    return hashlib.sha256(path.read_bytes()).hexdigest()


def param_set_of(r, quick: bool) -> paramsets.ParamSet:
    rev, dirty = store.git_revision()
    defaults = P.default_params("shape1", paramsets.ASSUMED)
    entries = tuple(paramsets.Entry(
        name=n, value=round(float(r.values[n]), 6), unit=UNITS[n], scope=SCOPES[n],
        start=float(getattr(defaults, n)), lower=BOUNDS[n][0], upper=BOUNDS[n][1],
        source=(f"fitted by mjxleg run seed004_fit to seed 004 Tables A1/A2 (full rows); bounds: {BOUND_REASONS[n]}"))
        for n in FREE)
    prov = {
        "reference": "seed 004 (Ma et al. 2020) Tables A1 (shape1) and A2 (shape2), rows model = 'full' "
                     "(mjxleg/model/data/seed004_tables_A1_A2.csv)",
        "reference_sha256": _table_digest(),
        "columns": list(FIT_COLUMNS),
        "rupture_reference": published.SEED004_MCL_RUPTURE_SOURCE,
        "columns_not_fitted": {m: "seed 004 reads it at the rupture of its FE ligament (Sec. 4.1); our "
                                  "intact ligaments cannot reach it" for m in UNFITTED_METRICS},
        "cases": list(FIT_SHAPES),
        "loss": "mean squared relative residual (m - ref) / |ref| over cases x columns (mse_rel)",
        "method": "mjxleg.calibration.lsq.calibrate_batched: scipy.optimize.least_squares (trf) in log coordinates, "
                  f"forward differences (relative step {FD_STEP}) in one batched rollout per evaluation",
        "rupture": f"on in the fit, as seed 004's ligaments ruptured: lig_rupture_strain = {C.LIG_RUPTURE_STRAIN.value}"
                   " (seed 002)",
        "scenario": repr(scenario(quick)),
        "starts": [[float(v) for v in row] for row in r.start_values],
        "final_values": [[float(v) for v in row] for row in r.final_values],
        "final_losses": [float(v) for v in r.final_losses],
        "max_nfev_per_start": 2 if quick else MAX_NFEV,
        "final_loss": float(r.loss),
        "on_bound": list(on_bound(r.values, BOUNDS)),
        "mean_relerr": float(r.mean_relerr),
        "n_evaluations": int(r.n_evaluations),
        "n_simulations": int(r.n_simulations),
        "wall_s": round(float(r.wall_s), 1),
        "compile_s": round(float(r.compile_s), 1),
        "git_revision": rev,
        "git_dirty": dirty,
        "date": datetime.date.today().isoformat(),
        "quick": bool(quick),
    }
    prov["human_set"] = f"{HUMAN_SET} (fixed in the fit; mjxleg/model/data/paramsets/{HUMAN_SET}.json)"
    return paramsets.ParamSet(SET_NAME, "front-end force scales and damping fitted to seed 004's full-body peaks, "
                              f"the human fixed at {HUMAN_SET}", entries, prov, human_set=HUMAN_SET)


def _rows(sc: Scenario, plist: list) -> pd.DataFrame:
    """Metrics rows of a list of Params through the scenario's compiled batched rollout."""
    batch = P.stack(plist)
    met, _ = rollout.compiled_rollout(sc)(batch)
    df = results.rows(batch, met)
    df["max_frontend_penetration_mm"] = 1e3 * np.asarray(met["max_frontend_penetration"], dtype=float)
    return df


def _pad(plist: list, n: int) -> list:
    return plist + [plist[-1]] * (n - len(plist)) if len(plist) < n else plist


def run(out_dir: Path, *, quick: bool = False) -> pd.DataFrame:
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    tab = published.seed004_tables()
    r = fit(tab, quick=quick)
    pset = param_set_of(r, quick)
    (out_dir / f"{SET_NAME}.json").write_text(pset.to_json())
    r.history.to_csv(out_dir / "loss_history.csv", index=False)
    over = pset.overrides()

    # fit.csv: every metric of the fitted shapes (rupture on, as the fit), fitted or not
    full_ref = tab[tab["model"] == "full"].set_index("shape")
    sc_full = scenario(quick)
    nb = r.batch_size
    cases = [(s, rup) for rup in (False, True) for s in (FIT_SHAPES if quick else ALL_SHAPES)]
    fb = _rows(sc_full, _pad([case_params(s, rupture=rup).replace(**over) for s, rup in cases], nb)).iloc[:len(cases)]
    fb.insert(0, "rupture", [rup for _, rup in cases])
    fb.insert(0, "shape", [s for s, _ in cases])
    fb.to_csv(out_dir / "full_body.csv", index=False)
    fit_rows = []
    for s in FIT_SHAPES:
        ours = fb[(fb["shape"] == s) & fb["rupture"]].iloc[0]
        for m in METRICS:
            seed = float(full_ref.loc[s, m])
            fit_rows.append({"shape": s, "metric": m, "ours": float(ours[m]), "seed": seed,
                             "relerr": (float(ours[m]) - seed) / seed, "fitted": m in FIT_METRICS})
        t_seed = 1e3 * published.SEED004_MCL_RUPTURE_TIME[s]
        t_ours = float(ours["mcl_rupture_ms"])
        fit_rows.append({"shape": s, "metric": "mcl_rupture_ms", "ours": t_ours, "seed": t_seed,
                         "relerr": (t_ours - t_seed) / t_seed, "fitted": True})
        at_rup = mcl_elongation_at_rupture_mm(s)
        fit_rows.append({"shape": s, "metric": "mcl_elongation_at_rupture_mm", "ours": at_rup,
                         "seed": float(full_ref.loc[s, "mcl_elongation_mm"]),
                         "relerr": (at_rup - float(full_ref.loc[s, "mcl_elongation_mm"]))
                         / float(full_ref.loc[s, "mcl_elongation_mm"]), "fitted": False})
    fitdf = pd.DataFrame(fit_rows)
    fitdf.to_csv(out_dir / "fit.csv", index=False)
    defaults = P.default_params("shape1", paramsets.ASSUMED)
    at_bound = on_bound(r.values, BOUNDS)
    pd.DataFrame([{"name": n, "unit": UNITS[n], "start": float(getattr(defaults, n)), "fitted": r.values[n],
                   "lower": BOUNDS[n][0], "upper": BOUNDS[n][1], "scope": SCOPES[n],
                   "at_bound": n in at_bound,
                   "source": BOUND_REASONS[n]} for n in FREE]).to_csv(out_dir / "parameters.csv", index=False)

    # predictions: the isolated limb, 0-7 kg, every shape (rupture on at 25 %, as the fit)
    sc_iso = scenario(quick, "isolated")
    shapes = FIT_SHAPES if quick else ALL_SHAPES
    masses = np.array([0.0, 7.0]) if quick else MASSES
    iso_p = [case_params(s).replace(butt_mass=float(m), **over) for s in shapes for m in masses]
    iso = _rows(sc_iso, iso_p)
    iso.insert(0, "shape", [s for s in shapes for _ in masses])
    iso.to_csv(out_dir / "isolated.csv", index=False)
    pred = predictions(iso, fb, tab)
    pred.to_csv(out_dir / "predictions.csv", index=False)
    _plot(fitdf, iso, tab, out_dir / "fit_vs_seed.png")
    _print(r, fitdf, pred, fb, time.perf_counter() - t0)
    return fitdf


def mcl_elongation_at_rupture_mm(shape: str = "shape1") -> float:
    """Our MCL's elongation when it reaches the rupture strain, as seed 004 reads its own (Sec. 4.1: at rupture):
    from its length in the knee at t = 0 (the settled knee of the full body's initial state) to
    ``1 + lig_rupture_strain`` of its rest length.  Until issue 35's second pass this took seed 002's 5 %
    pre-elongation (``constants.LIG_PRESTRAIN``) for the initial strain and gave 17.5 mm; the ``vivaplus`` MCL
    starts at 2.7 % in the settled knee (its pretension is 3.3 %), which gives 19.5 mm, what the rollout's
    elongation at rupture reads."""
    sc = scenario()
    lm = sc.model()
    p = case_params(shape)
    m0 = rollout.base_model(lm, sc)
    c0 = rollout.initial_carry(lm, sc, rollout.variant_model(lm, m0, p), p)
    i = list(lm.ligaments.names).index("AMCL")
    rest = float(lm.ligaments.rest_length[i])
    return 1e3 * (rest * (1.0 + float(p.lig_rupture_strain)) - float(np.asarray(c0.lig_l_init)[i]))


def predictions(iso: pd.DataFrame, fb: pd.DataFrame, tab: pd.DataFrame) -> pd.DataFrame:
    """Tidy rows ``kind, shape, butt_mass_kg, metric, ours, seed, relerr`` (relerr signed, a fraction):

    * ``isolated``: every metric of the isolated limb at 0-7 kg on Shapes 1 and 2 against the
      isolated columns of Tables A1/A2;
    * ``isolated_mean``: per shape and mass (and ``butt_mass_kg`` NaN: over all masses), the mean
      |relerr| over the 10 metrics (metric ``all_10``) and over the 7 moments (``moments_7``);
    * ``optimal_mass``: the grid-optimal buttock mass of each shape (smallest mean Eq. (1) error against
      our own calibrated full body) against seed 004 Fig. 14.
    """
    rows = []
    moments = [m for m in METRICS if m.endswith("_Nm")]
    for s in FIT_SHAPES:
        ref = tab[(tab["shape"] == s) & (tab["model"] == "isolated")].set_index("butt_mass_kg")
        per_metric = []
        for _, row in iso[iso["shape"] == s].iterrows():
            m = float(row["butt_mass_kg"])
            if m in ref.index:
                per_metric += [{"kind": "isolated", "shape": s, "butt_mass_kg": m, "metric": c, "ours": float(row[c]),
                                "seed": float(ref.loc[m, c]),
                                "relerr": (float(row[c]) - float(ref.loc[m, c])) / float(ref.loc[m, c])}
                               for c in METRICS]
        rows += per_metric
        d = pd.DataFrame(per_metric)
        if d.empty:
            continue
        for mass in [*sorted(d["butt_mass_kg"].unique()), np.nan]:
            at = d if np.isnan(mass) else d[d["butt_mass_kg"] == mass]
            for name, cols in (("all_10", METRICS), ("moments_7", moments)):
                rows.append({"kind": "isolated_mean", "shape": s, "butt_mass_kg": mass, "metric": name,
                             "ours": float(at.loc[at["metric"].isin(cols), "relerr"].abs().mean()),
                             "seed": np.nan, "relerr": np.nan})
    pub = published.seed004_optimal_mass().set_index("shape")["optimal_mass_kg"]
    parts = []
    for s in sorted(set(iso["shape"])):
        full = fb[(fb["shape"] == s) & fb["rupture"]]
        if not full.empty:
            parts.append(buttock.relative_errors(iso[iso["shape"] == s].reset_index(drop=True),
                                                 full[list(METRICS)].iloc[0]))
    if parts:
        for o in buttock.optimal_by_shape(pd.concat(parts, ignore_index=True)).itertuples():
            seed = float(pub.get(o.shape, np.nan))
            rows.append({"kind": "optimal_mass", "shape": o.shape, "butt_mass_kg": np.nan, "metric": "butt_mass_kg",
                         "ours": float(o.grid_optimal_kg), "seed": seed,
                         "relerr": (float(o.grid_optimal_kg) - seed) / seed})
    return pd.DataFrame(rows)


def _plot(fitdf: pd.DataFrame, iso: pd.DataFrame, tab: pd.DataFrame, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 5.5))
    axes = fig.subplots(1, 2)
    for ax, kind in zip(axes, ("moment", "elongation")):
        sel = fitdf[fitdf["metric"].str.contains(kind)]
        for fitted, marker, label in ((True, "o", "full body, fitted"), (False, "x", "full body, not fitted")):
            d = sel[sel["fitted"] == fitted]
            ax.scatter(d["seed"], d["ours"], marker=marker, s=50, label=label, color="C0" if fitted else "C3")
        cols = [m for m in METRICS if kind in m]
        xs, ys = [], []
        for s in FIT_SHAPES:
            ref = tab[(tab["shape"] == s) & (tab["model"] == "isolated")].set_index("butt_mass_kg")
            for _, row in iso[iso["shape"] == s].iterrows():
                if float(row["butt_mass_kg"]) in ref.index:
                    xs += [float(ref.loc[float(row["butt_mass_kg"]), c]) for c in cols]
                    ys += [float(row[c]) for c in cols]
        ax.scatter(xs, ys, marker="^", s=18, alpha=0.5, color="C2", label="isolated 0-7 kg, predicted")
        hi = max([1.0, *fitdf.loc[fitdf["metric"].str.contains(kind), ["ours", "seed"]].to_numpy().ravel(), *ys, *xs])
        ax.plot([0, hi], [0, hi], "k-", lw=0.8)
        ax.fill_between([0, hi], [0, 0.8 * hi], [0, 1.2 * hi], color="k", alpha=0.07, label="within 20 %")
        ax.set_xlabel(f"seed 004 FE [{'N m' if kind == 'moment' else 'mm'}]")
        ax.set_ylabel(f"mjxleg [{'N m' if kind == 'moment' else 'mm'}]")
        ax.set_title("bone moments" if kind == "moment" else "ligament elongations")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Calibrated set seed004_fullbody against seed 004 Tables A1/A2 (Shapes 1 and 2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _print(r, fitdf: pd.DataFrame, pred: pd.DataFrame, fb: pd.DataFrame, wall: float) -> None:
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print("Fitted parameters (seed004_fullbody):")
        for n in FREE:
            lo, hi = BOUNDS[n]
            print(f"  {n:24s} {r.values[n]:.4g}   bounds [{lo:g}, {hi:g}]")
        print(f"fit: {r.n_evaluations} batched evaluations ({r.n_simulations} simulations, batch {r.batch_size}), "
              f"compile {r.compile_s:.0f} s, fit wall {r.wall_s:.0f} s")
        print("Full body vs seed 004 Tables A1/A2, full rows (rupture on, 25 %); * = fitted metric:")
        show = fitdf.assign(metric=[m + (" *" if f else "") for m, f in zip(fitdf["metric"], fitdf["fitted"])],
                            relerr_pct=(100 * fitdf["relerr"]).round(1)).drop(columns=["relerr", "fitted"])
        print(show.round(1).to_string(index=False))
        for s in FIT_SHAPES:
            d = fitdf[fitdf["shape"] == s]
            e = d.relerr.abs()
            moments = d["metric"].isin(FIT_METRICS)
            print(f"  {s}: mean |relerr| over the {int(moments.sum())} bone moments {100 * e[moments].mean():.1f} %, "
                  f"over the {int(d.fitted.sum())} fitted numbers (moments and MCL rupture time) "
                  f"{100 * e[d.fitted].mean():.1f} %, over all {len(d)} rows {100 * e.mean():.1f} %, "
                  f"max (fitted) {100 * e[d.fitted].max():.1f} %")
        print("Predictions (never fitted): isolated limb, mean |relerr| against Tables A1/A2 isolated columns")
        means = pred[pred["kind"] == "isolated_mean"].pivot_table(index=["shape", "butt_mass_kg"], columns="metric",
                                                                  values="ours", dropna=False)
        print((100 * means).round(1).to_string())
        print("Predictions (never fitted): grid-optimal buttock mass [kg] against seed 004 Fig. 14")
        print(pred[pred["kind"] == "optimal_mass"][["shape", "ours", "seed"]].to_string(index=False))
        rup = fb[fb["rupture"]]
        cols = [c for c in rup.columns if c.endswith("_rupture_ms")]
        print("Injury outcome with rupture on (25 %), first rupture time per ligament [ms]:")
        print(rup[["shape", *cols, "bumper_force_kN", "ble_force_kN", "lbs_force_kN", "max_frontend_penetration_mm"]]
              .round(1).to_string(index=False))
    print(f"seed004_fit: {wall:.0f} s")


def render_plan(quick: bool = False):
    """``mjxleg render seed004_fit --variant N``: the full body on Shapes 1 and 2 with the calibrated set."""
    sc = Scenario(anthropometry=ANTHROPOMETRY, setup=Setup.FULL_BODY, frontend=FrontendName.SHAPE1,
                  duration=0.010 if quick else float(C.DEFAULT_DURATION))
    return sc, pd.DataFrame([shape_fields(s) for s in FIT_SHAPES]), P.default_params("shape1")

