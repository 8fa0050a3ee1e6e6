"""Study ``components``: our bones and knee in virtual PMHS component tests, beside the published numbers.

The component level of a human body model's validation (VIVA+, SAFER HBM, GHBMC), before the subsystem
(Kajzer's rigs, study ``kajzer``) and the full body (``seed004_fit``):

1. **Ivarsson et al. 2009** femoral-shaft tests (Stapp 53), the 23 male tests as SAFER HBM v11 runs them
   (per-test free length between the potting cups, the measured impactor displacement prescribed from
   contact, the measured axial preload, SAFER's foam pad; ``rigs.components.three_point_bending``).  The
   5 pure-bending tests fit the bone flexural-rigidity scale (``bone_stiffness_scale``, a human input,
   through ``calibration.lsq.calibrate_function``) to their force-time histories; the 18 combined-loading
   tests are never fitted: their peak force and time to failure are predictions.  Every test's force-time
   history is rated with ISO/TS 18571 (the ``objective-rating-metrics`` library), over SAFER's window.
2. **Femur and tibia 3-point bending to failure** (Funk et al. 2004; Kerrigan et al. 2003).  Our fracture
   criterion *is* Kerrigan's failure moments, so those rows are ``sourced``: a check of the criterion, not a
   validation.
3. **Knee 4-point valgus bending to the first ligament failure** (Kerrigan et al. 2003: 134 +/- 7 N m;
   Bose et al. 2004: the MCL was the only major structure injured), for the knee as it ships (``vivaplus``)
   and, for comparison, seed 002's (``wittek2000``) and Lenhart's own (``lenhart2015``), muscle tone off.

Writes ``components.csv`` (test, metric, ours, published mean / SD / range, n, source, and whether the row
is fitted, sourced or predicted), ``parameters.csv`` (the human inputs with their sourced ranges), the curves
(``curves_*.csv``) and figures, ``summary.csv`` and ``pmhs_components.json``: the human parameter set the fit
makes, with its provenance (copy it to ``mjxleg/model/data/paramsets/`` to install it).
"""

from __future__ import annotations

import datetime
import math
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.calibration.lsq import calibrate_function
from mjxleg.constants import AnthropometryName
from mjxleg.model import params as P
from mjxleg.model import paramsets, published
from mjxleg.model.build import build
from mjxleg.model.vocabulary import LigamentSet
from mjxleg.rigs import components as R
from mjxleg.sweeps import store
from mjxleg.viz import plots

DESCRIPTION = ("PMHS component tests: Ivarsson 2009 femur (bending fits the bone EI, combined loading predicted, "
               "ISO/TS 18571), femur/tibia 3-point bending, knee valgus bending to ligament failure")
ANTHROPOMETRY = AnthropometryName.US50M   # the PMHS of these tests are male adults (Ivarsson: aged 39-65)
SAMPLE_S = 1e-4                            # the rigs' and ISO/TS 18571's sampling (10 kHz)
FIT_SAMPLE_S = 5e-4                        # definition: the fit compares force-time histories every 0.5 ms
EXTRA_S = 0.030                            # definition: each Ivarsson rig runs 30 ms past its test's force peak
FIT_BOUNDS = (0.1, 4.0)                    # x FEMUR_EI: see EI_SOURCED; wide, so a fit on a bound is a finding
MIN_RATING_SAMPLES = 20                    # definition: a rating window shorter than 2 ms is not rated
MCL = ("AMCL", "PMCL")                     # the MCL of the references: our anterior and posterior bundles
KNEE_SETS = (LigamentSet.VIVAPLUS, LigamentSet.WITTEK2000, LigamentSet.LENHART2015)   # the first ships
KNEE_NOTES = {
    LigamentSet.VIVAPLUS: "the knee as it ships (VIVA+ ACL, PCL, LCL and MCL: sMCL 87.5 mm, 3.3 % pretension, "
                          "120 N/mm; Lenhart 2015 sites and other bundles)",
    LigamentSet.WITTEK2000: "seed 002's knee (Table 1 lengths, 1000 N per 10 %), the default until issue 34",
    LigamentSet.LENHART2015: "Lenhart 2015's own lengths and stiffnesses (sMCL 88 mm, 3000 N per unit strain), "
                             "not the default",
}
SAFER_V11_ISO = {("combined", "PA"): 0.79, ("combined", "AP"): 0.74, ("bending", "PA"): 0.39, ("bending", "AP"): 0.54}
SAFER_SOURCE = ("SAFER HBM v11 validation notebook (github.com/saferhbm/validation, build_jupyter_book, "
                "Ivarsson-2009-femur-shaft/SAFER_11.0/Ivarsson-2009.ipynb): mean ISO/TS 18571 rating")
KERRIGAN = "Kerrigan et al. 2003, SAE 2003-01-0895"
FUNK = "Funk, Kerrigan & Crandall 2004, AAAM 48:215"
IVARSSON = "Ivarsson et al. 2009, Stapp 53 (SAFER's digitisation, mjxleg/model/data/ivarsson2009_femur)"


SET_NAME = "pmhs_components"


def start_params() -> P.Params:
    """The fit's start: the ``assumed`` set, so a fit never starts from an earlier fit."""
    return P.default_params(param_set=paramsets.ASSUMED)


def param_set_of(fit, fitted_tests, quick: bool) -> paramsets.ParamSet:
    """The human parameter set the fit makes (``mjxleg/model/data/paramsets/pmhs_components.json`` once copied
    there), with its provenance: reference, columns, loss, bounds, the tests kept out, the revision."""
    rev, dirty = store.git_revision()
    lo, hi = FIT_BOUNDS
    src_lo, src_hi = ei_sourced_range()
    entry = paramsets.Entry(
        name="bone_stiffness_scale", value=round(fit.values["bone_stiffness_scale"], 6), unit="1", scope="human",
        start=fit.start["bone_stiffness_scale"], lower=lo, upper=hi,
        source=(f"fitted by mjxleg run components to the Ivarsson et al. 2009 pure-bending PMHS femur tests "
                f"{', '.join(fitted_tests)} (impactor force-time, contact to peak); bounds x{lo:g}-x{hi:g} of "
                f"FEMUR_EI, wider than the sourced x{src_lo:.2f}-x{src_hi:.2f} "
                f"(cortical E and area, parameters.csv), so that a fit on a bound shows"))
    prov = {
        "reference": f"{IVARSSON}: tests {', '.join(fitted_tests)} (mode bending)",
        "columns": ["impactor force vs time, contact onset to the test's force peak, every 0.5 ms"],
        "kept_out": "the 18 combined-loading tests (predictions), the femur/tibia 3-point and knee tests",
        "loss": "mean squared residual of the force relative to each test's peak force",
        "method": "mjxleg.calibration.lsq.calibrate_function: scipy.optimize.least_squares (trf) in log "
                  "coordinates, jax.jacfwd Jacobian of rigs.components.three_point_bending",
        "rig": "SAFER HBM v11's set-up (free length per test, measured displacement from contact, foam pad); "
               "pivot at mid-depth of each cup (constants.IVARSSON_PIVOT_IN_CUP)",
        "anthropometry": ANTHROPOMETRY,
        "final_loss": float(fit.loss), "n_evaluations": int(fit.n_evaluations), "wall_s": round(fit.wall_s, 1),
        "on_bound": list(fit.on_bound), "git_revision": rev, "git_dirty": dirty,
        "date": datetime.date.today().isoformat(), "quick": bool(quick),
    }
    return paramsets.ParamSet(SET_NAME, "the human's bone flexural rigidity fitted to PMHS femur tests "
                              "(Ivarsson 2009, pure bending)", (entry,), prov)


def pad() -> R.Pad:
    """SAFER's foam pad of the Ivarsson tests (``constants.IVARSSON_*``)."""
    foam = published.ivarsson2009_foam()
    return R.Pad(float(C.IVARSSON_FOAM_THICKNESS), float(C.IVARSSON_PAD_AREA), foam["strain"].to_numpy(),
                 foam["stress_MPa"].to_numpy() * 1e6)


def ivarsson_cases() -> list[dict]:
    """Each Ivarsson test as the rig's inputs and the test's own curve (SI).

    The impactor displacement is the test's, from its contact onset (``COMPONENT_ONSET_FRACTION``), extended
    past the end of its trace (the traces stop before the force peak) at the slope of its last millisecond.
    """
    setup = published.ivarsson2009_setup()
    force, disp, axial = (published.ivarsson2009_channel(c) for c in ("force", "displacement", "axial_force"))
    cases = []
    for _, row in setup.iterrows():
        tid = row["test"]
        f = force[["time_s", tid]].dropna()
        t, fv = f["time_s"].to_numpy(), f[tid].to_numpy()
        ip = int(np.argmax(fv))
        onset = t[np.nonzero(fv[:ip] < float(C.COMPONENT_ONSET_FRACTION) * fv[ip])[0][-1]]
        d = disp[["time_s", tid]].dropna()
        td, dv = d["time_s"].to_numpy(), d[tid].to_numpy()
        tt = np.arange(onset, t[ip] + EXTRA_S, SAMPLE_S)
        last = td > td[-1] - 1e-3
        slope = np.polyfit(td[last], dv[last], 1)[0]
        u = np.where(tt <= td[-1], np.interp(tt, td, dv), dv[-1] + slope * (tt - td[-1])) - np.interp(onset, td, dv)
        a = axial[["time_s", tid]].dropna()
        cases.append(dict(
            test=tid, mode=row["mode"], direction=row["direction"], onset=onset, time=tt,
            displacement=np.maximum(u, 0.0), axial_force=np.interp(tt, a["time_s"], a[tid]),
            span=row["free_length_mm"] * 1e-3 + 2 * float(C.IVARSSON_PIVOT_IN_CUP) * float(C.IVARSSON_CUP_DEPTH),
            test_time=t, test_force=fv, peak_force=fv[ip], peak_time=t[ip], rating_start=row["rating_start_ms"] * 1e-3))
    return cases


def run_ivarsson(case: dict, p: P.Params, beam: R.Beam, foam: R.Pad) -> dict:
    return R.three_point_bending(beam, p, span=case["span"], time=case["time"], displacement=case["displacement"],
                                 axial_force=case["axial_force"], pad=foam)


def fit_bone_stiffness(cases: list[dict], p0: P.Params, beam: R.Beam, foam: R.Pad):
    """``bone_stiffness_scale`` fitted to the pure-bending tests' force-time histories, contact to peak,
    residuals relative to each test's peak force (``calibrate_function``: jax Jacobian, log coordinates)."""
    fit_cases = [c for c in cases if c["mode"] == "bending"]
    sel = []
    for c in fit_cases:
        tq = np.arange(c["onset"], c["peak_time"], FIT_SAMPLE_S)
        sel.append((np.searchsorted(c["time"], tq - 1e-9), np.interp(tq, c["test_time"], c["test_force"])))

    def residuals(p):
        out = []
        for c, (idx, ref) in zip(fit_cases, sel):
            f = run_ivarsson(c, p, beam, foam)["force"][idx]
            out.append((f - ref) / c["peak_force"])
        return jnp.concatenate(out)

    fit = calibrate_function(residuals, p0, free=["bone_stiffness_scale"],
                             bounds={"bone_stiffness_scale": FIT_BOUNDS}, starts={"bone_stiffness_scale": 1.0})
    return fit, [c["test"] for c in fit_cases]


def iso_rating(ref_t, ref_f, t, f, start, end) -> dict:
    """ISO/TS 18571 rating of ours (``t``, ``f``) against the test over ``[start, end)`` at 10 kHz, as SAFER
    rates it; NaN scores where the window is too short or ``objective-rating-metrics`` is not installed."""
    names = ("overall", "corridor", "phase", "magnitude", "slope")
    grid = np.arange(start, end, SAMPLE_S)
    if len(grid) < MIN_RATING_SAMPLES:
        return {f"iso_{n}": math.nan for n in names}
    try:
        from objective_rating_metrics.rating import ISO18571
    except ImportError:
        return {f"iso_{n}": math.nan for n in names}
    ref = np.column_stack([grid, np.interp(grid, ref_t, ref_f)])
    cmp_ = np.column_stack([grid, np.interp(grid, t, f)])
    r = ISO18571(reference_curve=ref, comparison_curve=cmp_)
    return {"iso_overall": float(r.overall_rating()), "iso_corridor": float(r.corridor_rating()),
            "iso_phase": float(r.phase_rating()), "iso_magnitude": float(r.magnitude_rating()),
            "iso_slope": float(r.slope_rating())}


def corridor_fraction(corridors: pd.DataFrame, mode: str, t_ms, f_kn) -> float:
    """Share of the points ``(t_ms, f_kn)`` (ours, from contact onset) inside the mode's ARCGen corridor, the polygon
    of its inner curve and its outer curve reversed (``matplotlib.path``)."""
    from matplotlib.path import Path as Polygon

    c = corridors[corridors["mode"] == mode]
    inner = c[c["curve"] == "inner"].sort_values("point")[["time_ms", "force_kN"]].to_numpy()
    outer = c[c["curve"] == "outer"].sort_values("point")[["time_ms", "force_kN"]].to_numpy()
    poly = Polygon(np.vstack([inner, outer[::-1]]))
    pts = np.column_stack([t_ms, f_kn])
    return float(np.mean(poly.contains_points(pts))) if len(pts) else math.nan


def _row(test, metric, ours, unit, status, source, *, mean=math.nan, sd=math.nan, low=math.nan, high=math.nan,
         n=0, counted=False, note=""):
    if not math.isnan(mean) and not math.isnan(sd):
        low, high = mean - 2 * sd, mean + 2 * sd
    inside = (low <= ours <= high) if counted and not (math.isnan(low) or math.isnan(ours)) else math.nan
    return dict(test=test, metric=metric, ours=ours, unit=unit, published_mean=mean, published_sd=sd,
                published_low=low, published_high=high, n=n, status=status, counted=counted, inside=inside,
                source=source, note=note)


def ivarsson_rows(table: pd.DataFrame) -> list[dict]:
    rows = []
    for mode, status in (("bending", "fitted"), ("combined", "predicted")):
        d = table[table["mode"] == mode]
        n = len(d)
        note = f"bone_stiffness_scale fitted to these {n} force-time histories" if status == "fitted" else (
            "never fitted: the bone EI comes from the bending tests")
        rows.append(_row(f"ivarsson2009_{mode}", "peak_force", d["ours_peak_force_N"].mean() / 1e3, "kN",
                         "sourced" if mode == "bending" else "predicted", IVARSSON,
                         mean=d["test_peak_force_N"].mean() / 1e3, sd=d["test_peak_force_N"].std() / 1e3, n=n,
                         counted=mode == "combined",
                         note="pure bending fails at 4 M_fail / span: it reads the criterion back" if mode == "bending"
                         else "failure by the moment criterion with the preload's second-order moment"))
        rows.append(_row(f"ivarsson2009_{mode}", "time_to_failure", d["ours_time_to_failure_ms"].mean(), "ms", status,
                         IVARSSON, mean=d["test_time_to_peak_ms"].mean(), sd=d["test_time_to_peak_ms"].std(), n=n,
                         counted=status == "predicted", note=note))
        rows.append(_row(f"ivarsson2009_{mode}", "inside_corridor_fraction", d["inside_corridor"].mean(), "1", status,
                         "ARCGen corridor (mean +/- 1 SD) of the tests' force vs time from contact onset "
                         "(mjxleg/model/data/ivarsson2009_corridors.csv)", n=n,
                         note="share of our force-time points, contact to our failure, inside the corridor"))
        for direction in ("PA", "AP"):
            dd = d[d["direction"] == direction]
            rows.append(_row(f"ivarsson2009_{mode}_{direction}", "iso18571_overall", dd["iso_overall"].mean(), "1",
                             status, f"ours vs each test's force-time history, ISO/TS 18571 over SAFER's window; "
                             f"SAFER v11 scores {SAFER_V11_ISO[(mode, direction)]:.2f}", n=len(dd),
                             note=f"SAFER HBM v11: {SAFER_V11_ISO[(mode, direction)]:.2f} ({SAFER_SOURCE})"))
    return rows


def run_bone_3pt(p: P.Params, lm) -> tuple[list[dict], pd.DataFrame]:
    """Femur and tibia in 3-point bending to failure (Funk 2004, Kerrigan 2003): rigid impactor at
    ``KERRIGAN_IMPACTOR_SPEED`` over ``KERRIGAN_SPAN_FRACTION`` of the bone, no preload."""
    rows, curves = [], []
    refs = {"femur": [(FUNK, 458.0, 95.0, 15), (KERRIGAN, 382.0, 103.0, 8)], "tibia": [(KERRIGAN, 291.0, 69.0, 8)]}
    for bone in R.BONES:
        beam = R.bone_beam(lm, bone)
        t = np.arange(0.0, 0.030, SAMPLE_S)
        o = R.three_point_bending(beam, p, span=float(C.KERRIGAN_SPAN_FRACTION) * beam.length, time=t,
                                  displacement=float(C.KERRIGAN_IMPACTOR_SPEED) * t)
        intact = np.asarray(o["failed"]) == 0
        m_peak = float(np.abs(np.asarray(o["moment"]))[intact].max(initial=0.0))
        m_fail = float(o["failure_moment"])
        for src, mean, sd, n in refs[bone]:
            rows.append(_row(f"{bone}_3pt_bending", "failure_moment", m_fail, "N m", "sourced", src, mean=mean, sd=sd,
                             n=n, note=f"our criterion is {KERRIGAN}'s {bone} moment: a check, not a validation "
                             f"(largest moment before failure {m_peak:.0f} N m)"))
        for metric, key, scale, unit in (("failure_deflection", "failure_deflection", 1e3, "mm"),
                                         ("time_to_failure", "failure_time", 1e3, "ms"),
                                         ("failure_force", "failure_force", 1e-3, "kN")):
            rows.append(_row(f"{bone}_3pt_bending", metric, float(o[key]) * scale, unit, "predicted",
                             "no published value readable here (the abstracts give the moments only)",
                             note="ASSUMPTION span and speed (constants.KERRIGAN_*)"))
        curves.append(pd.DataFrame({"bone": bone, "time_s": t, "displacement_m": np.asarray(o["deflection"]),
                                    "force_N": np.asarray(o["force"]), "failed": np.asarray(o["failed"])}))
    return rows, pd.concat(curves, ignore_index=True)


def run_knee(p: P.Params) -> tuple[list[dict], pd.DataFrame]:
    rows, curves = [], []
    for lig_set in KNEE_SETS:
        lm = build(ANTHROPOMETRY, lig_set)
        o = R.knee_valgus_bending(lm, p, max_angle=float(C.COMPONENT_KNEE_MAX_ANGLE))
        names = o["ligaments"]
        idx = int(o["failure_index"])
        first = names[idx] if idx >= 0 else "none"
        ships = lig_set == KNEE_SETS[0]
        tag = f"knee_valgus_{lig_set}"
        note = KNEE_NOTES[lig_set]
        rows.append(_row(tag, "failure_moment", float(o["failure_moment"]), "N m", "predicted", KERRIGAN, mean=134.0,
                         sd=7.0, n=3, counted=ships, note=f"{note}; muscle tone off; earlier studies 284-351 N m"))
        rows.append(_row(tag, "first_failure_is_mcl", float(first in MCL), "1", "predicted",
                         "Bose et al. 2004, SAE 2004-01-1608: the MCL was the only major structure injured",
                         low=1.0, high=1.0, n=16, counted=ships, note=f"first failure: {first}"))
        rows.append(_row(tag, "failure_angle", math.degrees(float(o["failure_angle"])), "deg", "predicted",
                         "Bose et al. 2008 (J Biomech Eng 130:031008): in its full text only, not readable here",
                         note=note))
        strain = np.asarray(o["strain"])
        before = np.asarray(o["angle"]) <= float(o["failure_angle"]) if idx >= 0 else np.ones(len(strain), bool)
        df = pd.DataFrame({"ligament_set": lig_set, "angle_deg": np.degrees(np.asarray(o["angle"])),
                           "moment_Nm": np.asarray(o["moment"]), "elastic_moment_Nm": np.asarray(o["elastic_moment"])})
        for j, n in enumerate(names):
            df[f"{n}_strain"] = strain[:, j]
        curves.append(df[before])
    return rows, pd.concat(curves, ignore_index=True)


def ei_sourced_range() -> tuple[float, float]:
    """The femur's bone_stiffness_scale range the sources allow: E of 16.4-17 GPa (VIVA+; Reilly & Burstein 1975)
    x I of a tube of outer radius ``FEMUR_SHAFT_OUTER_RADIUS`` with 193-372 mm^2 of cortex, over FEMUR_EI."""
    ro = float(C.FEMUR_SHAFT_OUTER_RADIUS)

    def inertia(area):
        ri2 = ro**2 - area / math.pi
        return math.pi / 4 * (ro**4 - ri2**2)

    lo = float(C.FEMUR_CORTICAL_E_VIVA) * inertia(float(C.FEMUR_CORTICAL_AREA[0]))
    hi = float(C.FEMUR_CORTICAL_E_REILLY) * inertia(float(C.FEMUR_CORTICAL_AREA[1]))
    return lo / float(C.FEMUR_EI), hi / float(C.FEMUR_EI)


def run(out_dir: Path, *, quick: bool = False) -> pd.DataFrame:
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    lm = build(ANTHROPOMETRY)
    beam, foam = R.bone_beam(lm, "femur"), pad()
    p0 = start_params()
    cases = ivarsson_cases()
    corridors = published.ivarsson2009_corridors()
    if quick:   # one test of each mode
        cases = [c for c in cases if c["test"] in ("1_34", "1_05")]
    fit, fitted_tests = fit_bone_stiffness(cases, p0, beam, foam)
    p = fit.params
    print(f"bone_stiffness_scale fitted to Ivarsson 2009 bending tests {fitted_tests}: "
          f"{fit.values['bone_stiffness_scale']:.4f} (loss {fit.loss:.4g}, {fit.n_evaluations} evaluations, "
          f"{fit.wall_s:.1f} s){'  ON ITS BOUND' if fit.on_bound else ''}", flush=True)
    table, curves = [], []
    for c in cases:
        o = run_ivarsson(c, p, beam, foam)
        tt, ff = np.asarray(o["time"]), np.asarray(o["force"])
        t_fail = float(o["failure_time"])
        end = min(t_fail if not math.isnan(t_fail) else tt[-1], c["peak_time"])
        table.append(dict(test=c["test"], mode=c["mode"], direction=c["direction"], span_m=c["span"],
                          max_axial_force_N=float(np.max(c["axial_force"])), test_peak_force_N=c["peak_force"],
                          test_time_to_peak_ms=1e3 * (c["peak_time"] - c["onset"]),
                          ours_peak_force_N=float(o["failure_force"]),
                          ours_time_to_failure_ms=1e3 * (t_fail - c["onset"]),
                          ours_deflection_at_failure_mm=1e3 * float(o["failure_deflection"]),
                          **iso_rating(c["test_time"], c["test_force"], tt, ff, c["rating_start"], end)))
        keep = np.asarray(o["failed"]) == 0
        table[-1]["inside_corridor"] = corridor_fraction(corridors, c["mode"], 1e3 * (tt[keep] - c["onset"]),
                                                         ff[keep] / 1e3)
        curves.append(pd.DataFrame({"test": c["test"], "time_s": tt[keep], "force_ours_N": ff[keep],
                                    "force_test_N": np.interp(tt[keep], c["test_time"], c["test_force"],
                                                              right=np.nan)}))
    ivar = pd.DataFrame(table)
    rows = ivarsson_rows(ivar)
    bone_rows, bone_curves = run_bone_3pt(p, lm)
    knee_rows, knee_curves = run_knee(p)
    comp = pd.DataFrame(rows + bone_rows + knee_rows)
    out_dir.mkdir(parents=True, exist_ok=True)
    comp.to_csv(out_dir / "components.csv", index=False)
    ivar.to_csv(out_dir / "ivarsson2009_tests.csv", index=False)
    ivar_curves = pd.concat(curves, ignore_index=True)
    ivar_curves.to_csv(out_dir / "curves_ivarsson2009.csv", index=False)
    bone_curves.to_csv(out_dir / "curves_bone_3pt.csv", index=False)
    knee_curves.to_csv(out_dir / "curves_knee_valgus.csv", index=False)
    lo, hi = ei_sourced_range()
    params_table = pd.DataFrame([dict(
        name="bone_stiffness_scale", value=fit.values["bone_stiffness_scale"], unit="1", scope="human",
        status="fitted", fitted_to=f"{IVARSSON}: bending tests {', '.join(fitted_tests)}, force-time contact to peak",
        loss="mean squared residual relative to each test's peak force", bound_low=FIT_BOUNDS[0],
        bound_high=FIT_BOUNDS[1], on_bound=bool(fit.on_bound), sourced_low=lo, sourced_high=hi,
        inside_sourced=bool(lo <= fit.values["bone_stiffness_scale"] <= hi),
        sourced_range=("E 16.4-17 GPa (VIVA+; Reilly & Burstein 1975) x I of a femoral shaft tube, cortical area "
                       "193-372 mm^2 (VIVA+), outer radius ASSUMPTION constants.FEMUR_SHAFT_OUTER_RADIUS"))])
    params_table.to_csv(out_dir / "parameters.csv", index=False)
    (out_dir / f"{SET_NAME}.json").write_text(param_set_of(fit, fitted_tests, quick).to_json())
    _figures(out_dir, ivar_curves, ivar, knee_curves)
    _corridor_figure(out_dir, ivar_curves, ivar, corridors,
                     {c["test"]: c["onset"] for c in cases})
    counted = comp[comp["counted"]]
    summary = pd.DataFrame([dict(
        tests=comp["test"].nunique(), counted_rows=len(counted), inside=int(counted["inside"].astype(float).sum()),
        bone_stiffness_scale=fit.values["bone_stiffness_scale"], wall_s=time.perf_counter() - t_start)])
    summary.to_csv(out_dir / "summary.csv", index=False)
    _print(comp, summary)
    return summary


def _print(comp: pd.DataFrame, summary: pd.DataFrame) -> None:
    show = comp[["test", "metric", "ours", "published_mean", "published_sd", "published_low", "published_high",
                 "unit", "status", "inside"]]
    with pd.option_context("display.width", 200, "display.max_columns", 12, "display.max_colwidth", 40):
        print(show.round(3).to_string(index=False))
    s = summary.iloc[0]
    print(f"counted rows (predicted, with a published mean +/- 2 SD or range): {int(s['counted_rows'])}; "
          f"inside: {int(s['inside'])}  ({s['wall_s']:.0f} s)")


def _corridor_figure(out_dir: Path, curves: pd.DataFrame, ivar: pd.DataFrame, corridors: pd.DataFrame,
                     onset: dict) -> None:
    plt = plots.pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(11.0, 4.2), sharey=True)
    for ax, mode in zip(axs, ("bending", "combined")):
        c = corridors[corridors["mode"] == mode]
        for name, style in (("inner", "k:"), ("outer", "k:"), ("average", "k-")):
            d = c[c["curve"] == name].sort_values("point")
            ax.plot(d["time_ms"], d["force_kN"], style, lw=1.5 if name == "average" else 1.0,
                    label="tests: ARCGen average and corridor" if name == "average" else None)
        for i, tid in enumerate(ivar.loc[ivar["mode"] == mode, "test"]):
            d = curves[curves["test"] == tid]
            ax.plot(1e3 * (d["time_s"] - onset[tid]), d["force_ours_N"] / 1e3, "b-", lw=0.8, alpha=0.5,
                    label="ours, each test" if i == 0 else None)
        ax.set_title(f"Ivarsson 2009, {mode} ({'fitted' if mode == 'bending' else 'predicted'})")
        ax.set_xlabel("time from contact (ms)")
        ax.legend(fontsize=7)
    axs[0].set_ylabel("impactor force (kN)")
    fig.tight_layout()
    plots.save(fig, out_dir / "ivarsson2009_corridors.png")


def _figures(out_dir: Path, curves: pd.DataFrame, ivar: pd.DataFrame, knee: pd.DataFrame) -> None:
    plt = plots.pyplot()
    tests = list(ivar["test"])
    ncol = 6
    nrow = math.ceil(len(tests) / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(2.4 * ncol, 1.9 * nrow), squeeze=False, sharey=True)
    for ax, tid in zip(axs.flat, tests):
        d = curves[curves["test"] == tid]
        r = ivar[ivar["test"] == tid].iloc[0]
        ax.plot(1e3 * d["time_s"], d["force_test_N"] / 1e3, "k--", lw=1, label="test")
        ax.plot(1e3 * d["time_s"], d["force_ours_N"] / 1e3, "b-", lw=1.5, label="ours")
        ax.set_title(f"{tid} {r['mode'][:4]} {r['direction']} ISO {r['iso_overall']:.2f}", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in list(axs.flat)[len(tests):]:
        ax.axis("off")
    axs[0, 0].legend(fontsize=6)
    fig.supxlabel("time (ms)")
    fig.supylabel("impactor force (kN)")
    fig.tight_layout()
    plots.save(fig, out_dir / "ivarsson2009_force_time.png")
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for lig_set, d in knee.groupby("ligament_set"):
        ax.plot(d["angle_deg"], d["moment_Nm"], label=f"ours, {lig_set}")
    ax.axhspan(134 - 14, 134 + 14, color="0.8", label="Kerrigan 2003 failure, mean +/- 2 SD")
    ax.set_xlabel("valgus angle (deg)")
    ax.set_ylabel("valgus moment (N m)")
    ax.legend(fontsize=8)
    plots.save(fig, out_dir / "knee_valgus.png")
