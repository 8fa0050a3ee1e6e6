"""Study ``bunketorp1983``: the Bunketorp (1983) / Aldman et al. (1985) car-front tests of seed 000, at 31 km/h.

A leg specimen with part of the pelvis and a concentrated body mass on top, the knee extended, stands
free on the ground and is struck by a car front (bumper, hood edge at 800 mm) in the four
configurations of seed 000 Table 2 (``mjxleg.rigs.bunketorp``).  The bones are seed 000's breakable leg:
every bending section is a fracturable joint under the force-duration criterion
(``Scenario.fracture = "force_duration"``, ``mjxleg.physics.fracture``), in the calibration and the study.

Steps:

1. Calibrate the three bumper structures (rigid, less rigid, soft) through ``mjxleg.calibrate``
   (Levenberg-Marquardt from two starts, the hard peaks, ``bunketorp.calibration_transform``) to the
   test-mean peak bumper forces of seed 000 Table 3, and nothing else: the rigid bumper's force scale
   on rigid-high (7.4 kN), the soft one's on soft-high (2.6 kN), and the less-rigid bumper's force and
   stroke scales on both of its configurations at once, less-rigid-high (2.4 kN) and less-rigid-lower
   (2.2 kN).  The 10 mm leg-tissue layer is put in series after scaling; it is not fitted.
2. Run the four configurations as one batch of one compiled rollout with the fitted characteristics.
3. Report ``summary.csv`` (one row per configuration: ours, the tests and the seed's simulation side
   by side), the calibration (``calibration.csv``, ``calibration_history.csv``,
   ``fitted_characteristics.csv``: the record kept in ``mjxleg/model/data/seed000_bunketorp_fit.csv``), the fitted
   curves, the bumper-force and leg-acceleration histories (seed 000 Figs. 8 and 9) and a printed
   list of where ours and the published values agree or disagree.  Accelerations, condyle forces,
   ligament strains and AIS are predictions.

``--quick`` (the tests) skips the calibrations, uses the recorded fit of ``mjxleg/model/data/`` (the start
characteristics when there is none) and simulates 10 ms.

The measured results (peak forces against Table 3, the predictions against Tables 4-6) are in the
README's Bunketorp section and in the study's printed comparison; the fit record is
``mjxleg/model/data/seed000_bunketorp_fit.csv``.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import time
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.errors import ParamError
from mjxleg.injury import metrics as M
from mjxleg.model import params as P
from mjxleg.model import published
from mjxleg.rigs import bunketorp
from mjxleg.sweeps import store
from mjxleg.viz import plots

DESCRIPTION = ("Bunketorp leg-specimen car-front tests at 31 km/h, 4 configurations, bumper characteristics "
               "fitted to seed 000 Table 3, breakable leg (seed 000 Tables 3-6, Figs. 8-9)")
NAMES = tuple(bunketorp.CONFIGURATIONS)
REQUIRED_COLUMNS = ["configuration", "peak_force_kN", "peak_force_test_kN", "peak_accel_g", "peak_accel_test_g",
                    "condyle_medial_force_kN", "condyle_lateral_force_kN", "mcl_strain_pct", "acl_strain_pct",
                    "pcl_strain_pct", "mcl_ais", "acl_ais", "pcl_ais", "tibia_fractured", "fracture_time_ms"]
SEED_COLUMNS = ["peak_force_seed_kN", "peak_accel_seed_g", "condyle_medial_force_seed_kN",
                "condyle_lateral_force_seed_kN", "mcl_strain_seed_pct", "acl_strain_seed_pct", "pcl_strain_seed_pct",
                "mcl_ais_seed", "acl_ais_seed", "pcl_ais_seed", "mcl_ais_tests", "acl_ais_tests", "pcl_ais_tests",
                "condyle_lateral_ais_tests", "bone_damage_tests"]
EXTRA_COLUMNS = ["bumper_type", "bumper_level_mm", bunketorp.FORCE_SCALE, bunketorp.STROKE_SCALE, "bumper_fit",
                 "peak_force_err_pct",
                 "peak_force_primary_kN", "peak_accel_cfc180_g", "peak_accel_abs_g", "peak_accel_primary_g",
                 "hood_edge_force_kN", "femur_fractured", "femur_fracture_time_ms", "fracture_section",
                 "first_rupture", "first_rupture_ms", "status"]
COLUMNS = REQUIRED_COLUMNS + SEED_COLUMNS + EXTRA_COLUMNS
LIGAMENTS = ("mcl", "acl", "pcl")   # seed 000 Table 6 (our MCL is its superficial bundle, results.LIGAMENT_COLUMNS)
NAMED_LIGAMENTS = ("acl", "pcl", "lcl", "mcl", "pmcl")   # the *_rupture_ms columns of a results row
RECORD = ("part_force", "tibia_accel")
DURATION = 0.050                    # s: seed 000 Figs. 8-9 and the Table 3-6 peaks
QUICK_DURATION = 0.010
FORCE_TOLERANCE = 0.10              # acceptance of the fit: peak force within 10 % of the Table 3 test mean
# a prediction "agrees" with a published number within this relative difference: seed 004's validity criterion
AGREE_TOLERANCE = published.SEED004_TOLERANCE
TIE_TOLERANCE = 0.02    # values within 2 % of each other (e.g. strains at rupture) are not ranked


def render_plan(quick: bool = False):
    """``mjxleg render bunketorp1983 --variant N``: configuration ``NAMES[N]`` with the recorded fit.

    The configurations differ in a curve leaf, which a plan row (scalars) cannot carry, so the base is a
    :class:`mjxleg.rigs.bunketorp.PlanBase` that picks the configuration's curve by ``configuration_index``."""
    sc = bunketorp.scenario(duration=QUICK_DURATION if quick else DURATION)
    plan = bunketorp.grid(NAMES)
    plan.insert(0, "configuration_index", np.arange(len(NAMES), dtype=float))
    return sc, plan, bunketorp.plan_base(NAMES, bunketorp.fitted_characteristics())


# ----------------------------------------------------------------------------------------------
# The fit of the bumper characteristics (mjxleg.calibrate)
# ----------------------------------------------------------------------------------------------
# s: the calibration rollouts.  The window covers the primary loading of all four configurations and stops
# before the less-rigid impact's second loading (the knee snapping over the eminence), whose peak is a jagged
# function of the scales (docs/studies/bunketorp.md); the study reports the 50 ms peaks beside it.
CALIBRATION_DURATION = 0.025
CALIBRATION_STEPS = 12
# Levenberg-Marquardt damping (calibrate's gauss_newton, x the mean eigenvalue of G): the less-rigid bumper's
# force and stroke scales are nearly collinear, and the default damping let the step along the weak direction
# oscillate (docs/studies/bunketorp.md).
CALIBRATION_DAMPING = 0.1
# start values (SI, bunketorp.FIT_FREE order): the start characteristic and a tenth of its force; for the less-rigid
# bumper also a longer stroke (a spread of starts for a 2-parameter least-squares fit)
CALIBRATION_STARTS = MappingProxyType({"rigid": ((0.1,), (1.0,)), "less-rigid": ((0.3, 1.0), (0.6, 2.5)),
                                       "soft": ((0.1,), (1.0,))})


def target_forces(bumper_type: str) -> tuple[float, ...]:
    """The Table-3 test-mean peak bumper forces (N) that bumper ``bumper_type`` is fitted to, in the order of
    ``bunketorp.CALIBRATION_CONFIGURATION[bumper_type]``."""
    tab = published.seed000_table().set_index("configuration")
    names = bunketorp.CALIBRATION_CONFIGURATION[bunketorp.check_bumper_type(bumper_type)]
    return tuple(1e3 * float(tab.loc[n, "peak_force_test_kN"]) for n in names)


def calibrate_bumper(bumper_type: str, *, steps: int = CALIBRATION_STEPS, starts=None,
                     duration: float = CALIBRATION_DURATION, verbose: bool = False):
    """Fit bumper ``bumper_type``'s structure scales (``bunketorp.FIT_FREE[bumper_type]``) so that the peak bumper
    forces of its configurations (``bunketorp.CALIBRATION_CONFIGURATION[bumper_type]``) match the Table-3 test means.

    The hard peaks are fitted (``smooth=False``: the references are measured peaks) by Levenberg-Marquardt
    (``CALIBRATION_DAMPING``) on
    ``mse_rel`` from ``starts`` (default ``CALIBRATION_STARTS[bumper_type]``) in one compiled step, through
    ``bunketorp.calibration_transform``; the less-rigid bumper is a multi-case calibration of its two configurations.
    No rupture is fitted, so the rupture mask is not annealed (``damage_width=(sharp, sharp)``).
    Returns the :class:`mjxleg.calibration.CalibrationResult`.
    """
    from mjxleg.calibration import GAUSS_NEWTON_OPTIMIZER, calibrate

    names = bunketorp.CALIBRATION_CONFIGURATION[bunketorp.check_bumper_type(bumper_type)]
    free = bunketorp.FIT_FREE[bumper_type]
    targets = target_forces(bumper_type)
    if len(names) == 1:
        p0, reference = bunketorp.calibration_params(names[0]), {"bumper_force": targets[0]}
    else:
        p0 = P.stack([bunketorp.calibration_params(n) for n in names])
        reference = [{"bumper_force": t} for t in targets]
    sharp = float(np.asarray(p0.damage_width).reshape(-1)[0])  # as calibrate reads it, so wide == sharp exactly
    st = np.asarray(CALIBRATION_STARTS[bumper_type] if starts is None else starts, float).reshape(-1, len(free))
    return calibrate(bunketorp.scenario(duration=duration), p0, free=list(free), reference=reference, steps=steps,
                     starts=st, bounds={n: bunketorp.FIT_BOUNDS[n] for n in free}, smooth=False, loss="mse_rel",
                     optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=CALIBRATION_DAMPING,
                     damage_width=(sharp, sharp), verbose=verbose, print_every=1 if verbose else None,
                     transform=bunketorp.calibration_transform)


# ----------------------------------------------------------------------------------------------
# 1. calibration
# ----------------------------------------------------------------------------------------------
def _key(bumper_type: str) -> dict:
    """What a stored calibration depends on (resume only when all of it is unchanged)."""
    names = bunketorp.CALIBRATION_CONFIGURATION[bumper_type]
    h = hashlib.sha256()
    for name in names:
        p = bunketorp.calibration_params(name)
        for f in P.FIELDS:
            h.update(f.encode())
            h.update(np.ascontiguousarray(np.asarray(getattr(p, f)), dtype=np.float64).tobytes())
    return {"bumper_type": bumper_type, "fitted_to": list(names),
            "target_N": list(target_forces(bumper_type)), "free": list(bunketorp.FIT_FREE[bumper_type]),
            "params_sha256": h.hexdigest(), "steps": CALIBRATION_STEPS,
            "starts": [list(x) for x in CALIBRATION_STARTS[bumper_type]],
            "damping": CALIBRATION_DAMPING, "duration_s": CALIBRATION_DURATION}


def _joined(values, fmt: str = "{:g}") -> str:
    return " ".join(fmt.format(float(v)) for v in np.atleast_1d(values))


def _calibrate(bumper_type: str, store: Path) -> dict:
    """Fit one bumper type (or reuse the fit stored in ``store`` for the same key)."""
    key = _key(bumper_type)
    done = json.loads(store.read_text()) if store.exists() else {}
    if done.get(bumper_type, {}).get("key") == key:
        print(f"[bunketorp1983] {bumper_type}: calibration reused from {store}")
        return done[bumper_type]["result"]
    r = calibrate_bumper(bumper_type, verbose=True)
    rows = lambda a: "; ".join(_joined(x, "{:.5g}") for x in a)  # noqa: E731  (one start per ';')
    res = dict(bumper_type=bumper_type, fitted_to=" ".join(key["fitted_to"]),
               target_peak_force_kN=_joined(np.asarray(key["target_N"]) / 1e3),
               model_peak_force_kN=_joined(np.asarray(r.metrics["bumper_force"]) / 1e3, "{:.4f}"),
               **{n: float(r.values.get(n, 1.0)) for n in bunketorp.FIT_BOUNDS},
               free=" ".join(r.free), start_values=rows(r.start_values), start_fits=rows(r.final_values),
               final_loss=float(r.loss), steps=len(r.loss_history), n_simulations=int(r.n_simulations),
               calibration_duration_ms=1e3 * key["duration_s"], wall_s=float(r.wall_s), compile_s=float(r.compile_s),
               loss_history=r.loss_history_all.tolist(), values_history=r.values_history.tolist())
    done[bumper_type] = {"key": key, "result": res}
    store.write_text(json.dumps(done, indent=1))
    return res


def _provenance_header(cal: pd.DataFrame) -> str:
    rev, dirty = store.git_revision()
    v = store.package_versions()
    when = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    lines = [
        "Fitted bumper characteristics of the Bunketorp rig (mjxleg.rigs.bunketorp), seed 000 Table 3 test means only.",
        f"Written by `mjxleg run bunketorp1983` on {when} (mjxleg {v.get('mjxleg')}, jax {v.get('jax')}, mujoco-mjx "
        f"{v.get('mujoco-mjx')}, git {rev or 'n/a'}{' + uncommitted changes' if dirty else ''}).",
        f"Each row: mjxleg.calibrate of the free scales (column free) of the bumper structure, {bunketorp.FORCE_SCALE} "
        f"on its forces and {bunketorp.STROKE_SCALE} on its penetrations (1 = not fitted), then in series with the "
        "10 mm leg tissue (bunketorp.calibration_transform), on the configurations fitted_to,",
        f"Levenberg-Marquardt (mjxleg.calibration.GAUSS_NEWTON_OPTIMIZER, damping {CALIBRATION_DAMPING:g}), loss "
        f"mse_rel of the hard peak bumper forces, {int(cal['steps'].iloc[0])} steps from the starts listed "
        f"(start_values, one start per ';'), the best start kept; rollouts of "
        f"{cal['calibration_duration_ms'].iloc[0]:g} ms.",
        "The less-rigid bumper is fitted to both of its configurations at once (a multi-case calibration).",
    ]
    return "".join(f"# {s}\n" for s in lines)


def _start_rows(fit: dict, source: str) -> pd.DataFrame:
    return pd.DataFrame([{"bumper_type": t, "fitted_to": " ".join(bunketorp.CALIBRATION_CONFIGURATION[t]),
                          "target_peak_force_kN": _joined(np.asarray(target_forces(t)) / 1e3),
                          **{n: fit.get(t, {}).get(n, 1.0) for n in bunketorp.FIT_BOUNDS}, "source": source}
                         for t in bunketorp.BUMPER_TYPES])


# ----------------------------------------------------------------------------------------------
# 3. the summary
# ----------------------------------------------------------------------------------------------
def _codes(tests: pd.DataFrame, name: str, col: str) -> str:
    return " ".join(tests.loc[tests["configuration"] == name, f"{col}_code"])


def impact_accel_peaks(t_s: np.ndarray, accel: np.ndarray,
                       window_s: float = CALIBRATION_DURATION) -> tuple[float, float, float]:
    """Peak leg acceleration at impact level in the impact direction (+x, the direction the car pushes): unfiltered,
    SAE J211 CFC 180 filtered (``metrics.cfc_filter``), and unfiltered within the first ``window_s`` (the primary
    bumper loading), in m/s^2, from a history sampled every step.

    Seed 000's accelerometer sat on the leg opposite the impact and read the push; the rollout's
    ``tibia_accel`` peak is of ``|a|`` and also catches the rebounds of knee events."""
    t, a = np.asarray(t_s, float), np.asarray(accel, float)
    dt = float(np.median(np.diff(t)))
    return (float(np.max(a)), float(np.max(np.asarray(M.cfc_filter(a, C.ACCEL_CFC, dt)))),
            float(np.max(a[t <= window_s + 1e-9])))


def _first_rupture(r: pd.Series) -> tuple[str, float]:
    times = {lig: float(r[f"{lig}_rupture_ms"]) for lig in NAMED_LIGAMENTS if f"{lig}_rupture_ms" in r.index}
    hit = {k: v for k, v in times.items() if np.isfinite(v)}
    if not hit:
        return "none", math.nan
    k = min(hit, key=hit.get)
    return k.upper(), hit[k]


def primary_peak(t_s: np.ndarray, force: np.ndarray, window_s: float = CALIBRATION_DURATION) -> float:
    """Peak of a bumper-force history within its first ``window_s`` (the primary bumper loading, the window the
    calibration fits), in the unit of ``force``."""
    t, f = np.asarray(t_s, float), np.asarray(force, float)
    return float(np.max(f[t <= window_s + 1e-9]))


def _summary(df: pd.DataFrame, fit: dict, roles: dict, accel: dict | None = None,
             primary: dict | None = None) -> pd.DataFrame:
    """One row per configuration (``COLUMNS``); ``accel``: variant -> (unfiltered, CFC 180) impact-direction peaks
    in m/s^2 (:func:`impact_accel_peaks`), default the row's ``|a|`` peaks; ``primary``: variant -> peak bumper
    force in the calibration window (N, :func:`primary_peak`), default NaN."""
    tab = published.seed000_table().set_index("configuration")
    g0 = float(C.G0)
    tests = published.seed000_tests()
    out = []
    for i, (_, r) in enumerate(df.iterrows()):
        name = r["configuration"]
        c, t = bunketorp.configuration(name), tab.loc[name]
        a_raw, a_cfc, a_prim = (v / g0 for v in accel[i]) if accel else (r["tibia_accel_g"],
                                                                         r["tibia_accel_cfc180_g"], math.nan)
        row = {"configuration": name, "peak_force_kN": r["bumper_force_kN"],
               "peak_force_test_kN": t["peak_force_test_kN"], "peak_accel_g": a_raw,
               "peak_accel_test_g": t["peak_accel_test_g"], "condyle_medial_force_kN": r["condyle_medial_force_kN"],
               "condyle_lateral_force_kN": r["condyle_lateral_force_kN"]}
        for lig in LIGAMENTS:
            row[f"{lig}_strain_pct"] = r[f"{lig}_strain_pct"]
        for lig in LIGAMENTS:
            row[f"{lig}_ais"] = _ais(r[f"{lig}_strain_pct"])
        # the fracture columns come from the rollout's fracturable joints (absent with fracture "none")
        row["tibia_fractured"] = bool(r["tibia_fractured"]) if "tibia_fractured" in r.index else False
        row["fracture_time_ms"] = float(r["tibia_fracture_time_ms"]) if "tibia_fracture_time_ms" in r.index \
            else math.nan
        row["femur_fractured"] = bool(r["femur_fractured"]) if "femur_fractured" in r.index else False
        row["femur_fracture_time_ms"] = float(r["femur_fracture_time_ms"]) if "femur_fracture_time_ms" in r.index \
            else math.nan
        sec = r["fracture_section"] if "fracture_section" in r.index else ""
        row["fracture_section"] = sec if isinstance(sec, str) else ""
        row.update(peak_force_seed_kN=t["peak_force_seed_kN"], peak_accel_seed_g=t["peak_accel_seed_g"],
                   condyle_medial_force_seed_kN=t["condyle_medial_force_seed_kN"],
                   condyle_lateral_force_seed_kN=t["condyle_lateral_force_seed_kN"])
        for lig in LIGAMENTS:
            row[f"{lig}_strain_seed_pct"] = t[f"{lig}_strain_seed_pct"]
        for lig in LIGAMENTS:
            row[f"{lig}_ais_seed"] = _ais(t[f"{lig}_strain_seed_pct"])
        for lig in LIGAMENTS:
            row[f"{lig}_ais_tests"] = _codes(tests, name, f"{lig}_ais")
        row["condyle_lateral_ais_tests"] = _codes(tests, name, "condyle_lateral_ais")
        dmg = tests.loc[tests["configuration"] == name, "bone_damage"]
        row["bone_damage_tests"] = " ".join(d if d else "-" for d in dmg)
        row.update(bumper_type=c.bumper_type, bumper_level_mm=1e3 * c.bumper_height,
                   **{n: fit.get(c.bumper_type, {}).get(n, 1.0) for n in bunketorp.FIT_BOUNDS},
                   bumper_fit=roles[name],
                   peak_force_err_pct=100.0 * (r["bumper_force_kN"] / t["peak_force_test_kN"] - 1.0),
                   peak_force_primary_kN=1e-3 * primary[i] if primary else math.nan,
                   peak_accel_cfc180_g=a_cfc, peak_accel_abs_g=r["tibia_accel_g"], peak_accel_primary_g=a_prim,
                   hood_edge_force_kN=r["ble_force_kN"], status=r["status"])
        row["first_rupture"], row["first_rupture_ms"] = _first_rupture(r)
        out.append(row)
    return pd.DataFrame(out)[COLUMNS]


def _roles(quick: bool, recorded: bool) -> dict:
    fitted = {n for names in bunketorp.CALIBRATION_CONFIGURATION.values() for n in names}
    if quick:
        tag = "recorded fit" if recorded else "start (no recorded fit)"
        return {n: f"{tag}, {'fitted' if n in fitted else 'predicted'}" for n in NAMES}
    return {n: "fitted" if n in fitted else "predicted" for n in NAMES}


# ----------------------------------------------------------------------------------------------
# run
# ----------------------------------------------------------------------------------------------
def run(out_dir: Path, *, quick: bool = False) -> pd.DataFrame:
    """Run the study into ``out_dir``; ``quick`` = no calibration (the recorded fit), 10 ms (tests)."""
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    if not isinstance(quick, bool):
        raise ParamError(f"quick must be True or False, got {quick!r}")

    # 1. the bumper characteristics
    if quick:
        rec = bunketorp.fitted_characteristics()
        fit = dict(rec or {})
        cal = _start_rows(fit, f"mjxleg/model/data/{bunketorp.FIT_FILE}" if rec
                          else "start characteristic (no fit recorded)")
        hist_rows = []
    else:
        res = [_calibrate(t, out_dir / "calibration.json") for t in bunketorp.BUMPER_TYPES]
        fit = {r["bumper_type"]: {n: r[n] for n in bunketorp.FIT_BOUNDS} for r in res}
        cal = pd.DataFrame([{k: v for k, v in r.items() if k not in ("loss_history", "values_history")}
                            for r in res])
        hist_rows = [{"bumper_type": r["bumper_type"], "step": i, "start": j, "loss": r["loss_history"][i][j],
                      **dict(zip(r["free"].split(), r["values_history"][i][j]))}
                     for r in res for i in range(len(r["loss_history"])) for j in range(len(r["loss_history"][i]))]
        with open(out_dir / "fitted_characteristics.csv", "w") as f:
            f.write(_provenance_header(cal))
            cal[list(bunketorp.FIT_COLUMNS)].to_csv(f, index=False)
    cal.to_csv(out_dir / "calibration.csv", index=False)
    pd.DataFrame(hist_rows).to_csv(out_dir / "calibration_history.csv", index=False)
    _curves(fit).to_csv(out_dir / "fitted_curves.csv", index=False)

    # 2. the four configurations, one batch of one compiled rollout
    sc = bunketorp.scenario(duration=QUICK_DURATION if quick else DURATION, record=RECORD, record_every=1)
    t0 = time.perf_counter()
    df, hist = bunketorp.simulate(sc, NAMES, fit)
    sim_s = time.perf_counter() - t0
    hist.to_parquet(out_dir / "histories.parquet", index=False)
    df.to_csv(out_dir / "rows.csv", index=False)

    # 3. report
    accel = {i: impact_accel_peaks(*_series(hist, i, "tibia_accel")) for i in range(len(NAMES))}
    primary = {i: primary_peak(*_series(hist, i, "part_force", 0)) for i in range(len(NAMES))}
    summary = _summary(df, fit, _roles(quick, bool(fit)), accel, primary)
    summary.to_csv(out_dir / "summary.csv", index=False)
    summary.to_parquet(out_dir / "summary.parquet", index=False)
    _plot(hist, summary, sc, out_dir)
    _print(summary, cal, quick)
    print(f"[bunketorp1983] batch of {len(NAMES)} configurations, {1e3 * sc.duration:g} ms: {sim_s:.0f} s "
          f"(compile included); study {time.perf_counter() - t_start:.0f} s")
    return summary


def _curves(fit: dict) -> pd.DataFrame:
    """The start and fitted bumper + leg-tissue characteristics, and the hood edge + thigh one (edge units), one
    row per curve point (``curve``: start or fitted; the stroke scale moves the penetrations too)."""
    rows = []
    he = bunketorp.hood_edge_thigh_curve()
    for name, curves in [(f"bumper {t} + leg tissue", (("start", bunketorp.bumper_leg_curve(t)),
                                                        ("fitted", bunketorp.fitted_curve(t, fit))))
                         for t in bunketorp.BUMPER_TYPES] + [("hood edge + thigh tissue (not fitted)",
                                                               (("start", he), ("fitted", he)))]:
        for which, c in curves:
            rows += [{"characteristic": name, "curve": which, "point": i, "penetration_mm": 1e3 * c[0, i],
                      "force_kN": 1e-3 * c[1, i]} for i in range(c.shape[1])]
    return pd.DataFrame(rows)


def _ais(strain_pct) -> int | None:
    """AIS of a ligament strain in %, or None (an empty cell) when the variant gave no strain (NaN: its
    status says why), so one failed variant does not stop the study."""
    return int(M.ligament_ais(strain_pct / 100.0)) if math.isfinite(strain_pct) else None


def _series(hist: pd.DataFrame, variant: int, channel: str, index: int = 0):
    d = hist[(hist["variant"] == variant) & (hist["channel"] == channel) & (hist["index"] == index)]
    d = d.sort_values("time_s")
    return d["time_s"].to_numpy(), d["value"].to_numpy(float)


def _plot(hist: pd.DataFrame, summary: pd.DataFrame, sc, out_dir: Path) -> None:
    """Seed 000 Figs. 8 (bumper force) and 9 (leg acceleration at impact level), one panel per configuration,
    with the Table 3/4 peaks of the tests (mean) and of the seed's simulation as horizontal lines."""
    plt = plots.pyplot()
    g0 = float(C.G0)
    specs = (("bumper_force", "bumper impact force [kN]", "fig8_bumper_force.png",
              "peak_force_test_kN", "peak_force_seed_kN"),
             ("tibia_accel", "leg acceleration at impact level [g]", "fig9_leg_acceleration.png",
              "peak_accel_test_g", "peak_accel_seed_g"))  # acceleration: impact direction (+x)
    for what, ylabel, fname, test_col, seed_col in specs:
        fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
        for i, (ax, name) in enumerate(zip(axes.ravel(), NAMES)):
            row = summary.iloc[i]
            if what == "bumper_force":
                t, y = _series(hist, i, "part_force", 0)
                plots.time_history(t, y, ax=ax, scale=1e-3, label="mjxleg", ylabel=ylabel)
                t2, y2 = _series(hist, i, "part_force", 1)
                plots.time_history(t2, y2, ax=ax, scale=1e-3, label="mjxleg, hood edge", ylabel=ylabel, ls=":",
                                   color="0.4")
            else:
                t, y = _series(hist, i, "tibia_accel", 0)
                plots.time_history(t, y / g0, ax=ax, label="mjxleg, unfiltered", ylabel=ylabel, lw=0.8)
                yf = np.asarray(M.cfc_filter(y, C.ACCEL_CFC, sc.timestep * sc.record_every))
                plots.time_history(t, yf / g0, ax=ax, label=f"mjxleg, CFC {C.ACCEL_CFC}", ylabel=ylabel)
            ax.axhline(row[test_col], color="C3", ls="--", lw=1, label="tests, mean peak (N = 5)")
            ax.axhline(row[seed_col], color="C2", ls="-.", lw=1, label="seed 000 simulation, peak")
            ax.set_title(f"({'abcd'[i]}) {bunketorp.CONFIGURATIONS[name].label} ({row['bumper_fit']})", fontsize=9)
            ax.legend(fontsize=7)
        fig.suptitle(f"Bunketorp car front at 31 km/h: {ylabel.split(' [')[0]} (cf. seed 000 Fig. "
                     f"{'8' if what == 'bumper_force' else '9'}); breakable leg", fontsize=10)
        fig.tight_layout()
        plots.save(fig, out_dir / fname, dpi=100)


# ----------------------------------------------------------------------------------------------
# printed comparison
# ----------------------------------------------------------------------------------------------
def _verdict(ours: float, ref: float) -> str:
    if not (np.isfinite(ours) and np.isfinite(ref)) or ref == 0:
        return "n/a"
    d = ours / ref - 1.0
    return f"{'agrees' if abs(d) <= AGREE_TOLERANCE else 'DISAGREES'} ({100 * d:+.0f} %)"


def _rank(x) -> list:
    return list(np.argsort(np.argsort(-np.asarray(x, float))))


def comparison(summary: pd.DataFrame) -> list[str]:
    """Where ours and the published values agree or disagree, one line each (``AGREE_TOLERANCE``)."""
    lines = []
    for _, r in summary.iterrows():
        n = r["configuration"]
        ok = abs(r["peak_force_err_pct"]) <= 100 * FORCE_TOLERANCE
        lines.append(f"{n}: peak bumper force {r['peak_force_kN']:.2f} kN vs tests {r['peak_force_test_kN']:.1f} kN "
                     f"({r['peak_force_err_pct']:+.1f} %, {r['bumper_fit']}: {'within' if ok else 'OUTSIDE'} "
                     f"{100 * FORCE_TOLERANCE:.0f} %; first {1e3 * CALIBRATION_DURATION:g} ms: "
                     f"{r['peak_force_primary_kN']:.2f} kN); seed simulation {r['peak_force_seed_kN']:.1f} kN")
        lines.append(f"{n}: peak leg acceleration (impact direction) {r['peak_accel_g']:.0f} g (CFC {C.ACCEL_CFC}: "
                     f"{r['peak_accel_cfc180_g']:.0f} g; peak |a| {r['peak_accel_abs_g']:.0f} g; first "
                     f"{1e3 * CALIBRATION_DURATION:g} ms {r['peak_accel_primary_g']:.0f} g) vs seed "
                     f"simulation {r['peak_accel_seed_g']:.0f} g "
                     f"{_verdict(r['peak_accel_g'], r['peak_accel_seed_g'])}, tests {r['peak_accel_test_g']:.0f} g "
                     f"{_verdict(r['peak_accel_g'], r['peak_accel_test_g'])}")
        lines.append(f"{n}: condyle force lateral {r['condyle_lateral_force_kN']:.1f} kN vs seed "
                     f"{r['condyle_lateral_force_seed_kN']:.1f} kN "
                     f"{_verdict(r['condyle_lateral_force_kN'], r['condyle_lateral_force_seed_kN'])}; medial "
                     f"{r['condyle_medial_force_kN']:.2f} kN vs seed {r['condyle_medial_force_seed_kN']:.2f} kN "
                     f"{_verdict(r['condyle_medial_force_kN'], r['condyle_medial_force_seed_kN'])}")
        for lig in LIGAMENTS:
            same = "agrees" if r[f"{lig}_ais"] == r[f"{lig}_ais_seed"] else "DISAGREES"
            lines.append(f"{n}: {lig.upper()} strain {r[f'{lig}_strain_pct']:.1f} % (AIS {r[f'{lig}_ais']}) vs seed "
                         f"{r[f'{lig}_strain_seed_pct']:g} % (AIS {r[f'{lig}_ais_seed']}): AIS {same}; tests' AIS "
                         f"{r[f'{lig}_ais_tests']}")
        tib = "[3]" in r["bone_damage_tests"]
        when = f" at {r['fracture_time_ms']:.1f} ms" if r["tibia_fractured"] else ""
        fem = f"; femur fractured at {r['femur_fracture_time_ms']:.1f} ms ({r['fracture_section']}; the tests report " \
              "no femur fracture)" if r["femur_fractured"] else ""
        lines.append(f"{n}: tibia fractured: ours {r['tibia_fractured']}{when} (force-duration criterion), tests "
                     f"{'yes, ' + r['bone_damage_tests'] if tib else 'no'}{fem}")
    # trends across the configurations (the seed: 'a similar tendency ... for all configurations')
    for col, seed_col, what in (("peak_accel_g", "peak_accel_seed_g", "peak acceleration"),
                                ("condyle_lateral_force_kN", "condyle_lateral_force_seed_kN", "lateral condyle force"),
                                ("mcl_strain_pct", "mcl_strain_seed_pct", "MCL strain")):
        x = summary[col].to_numpy(float)
        if np.ptp(x) <= TIE_TOLERANCE * np.max(np.abs(x)):
            lines.append(f"trend of {what} over the configurations: ours all equal ({np.mean(x):.3g}), no ranking; "
                         f"the seed's simulation ranks them")
            continue
        ours, seed = _rank(x), _rank(summary[seed_col])
        order = " > ".join(summary["configuration"].iloc[np.argsort(-x)])
        lines.append(f"trend of {what} over the configurations: ours {order}; ranking "
                     f"{'agrees' if ours == seed else 'DISAGREES'} with the seed's simulation")
    return lines


def _print(summary: pd.DataFrame, cal: pd.DataFrame, quick: bool) -> None:
    with pd.option_context("display.width", 250, "display.max_columns", 60):
        print("\nBunketorp car front, 31 km/h (seed 000 Tables 3-6): ours | tests | seed simulation")
        show = ["configuration", "bumper_fit", bunketorp.FORCE_SCALE, bunketorp.STROKE_SCALE, "peak_force_kN",
                "peak_force_test_kN",
                "peak_force_seed_kN", "peak_accel_g", "peak_accel_test_g", "peak_accel_seed_g",
                "condyle_medial_force_kN", "condyle_medial_force_seed_kN", "condyle_lateral_force_kN",
                "condyle_lateral_force_seed_kN"]
        print(summary[show].round(3).to_string(index=False))
        show = ["configuration"] + [f"{lig}_{k}" for lig in LIGAMENTS for k in ("strain_pct", "strain_seed_pct")] + \
               [f"{lig}_{k}" for lig in LIGAMENTS for k in ("ais", "ais_seed", "ais_tests")] + \
               ["tibia_fractured", "fracture_time_ms", "bone_damage_tests", "status"]
        print(summary[show].round(1).to_string(index=False))
        print("\nBumper calibration (mjxleg.calibrate, seed 000 Table 3 test means only):")
        print(cal.round(4).to_string(index=False))
    print("\nAgreement with seed 000 (tolerance for predictions "
          f"{100 * AGREE_TOLERANCE:.0f} %{'; quick run: 10 ms, not the study' if quick else ''}):")
    for line in comparison(summary):
        print("  " + line)

