"""Write ``euroncap_reference.csv``: Euro NCAP 2026 legform scoring computed by Euro NCAP's own rating code.

The reference is the ``euroncap-rating-2026`` package (Euro NCAP IVZW, made by IVEX NV, Apache-2.0, on PyPI).
It pins ``pandas<3``, so it cannot share the project's venv (pandas 3); run this script with a venv of its own:

    python3.11 -m venv /tmp/encap && /tmp/encap/bin/pip install euroncap-rating-2026==5.4.9 numpy
    /tmp/encap/bin/python tests/data/make_euroncap_reference.py

It writes ``euroncap_reference.csv`` beside itself; ``tests/test_euroncap_reference.py`` reads that table (and
never imports the package).  The package's functions used, and what each row kind holds:

* ``kind=limit``: the limits that ``crash_protection.vru_processing.process_legform_vru_loadcases`` gives the
  aPLI and upper legform criteria (``limits=apli``), one row per criterion.
* ``kind=criterion``: one criterion on a grid of values.  ``crash_protection.criteria.Criteria.get_criteria_from_row``
  (the function that reads a criterion row of the sheet) gives the value as the package rounds it
  (``value_rounded``), the colour thresholds (its ``*_threshold`` properties) and the colour; ``score`` (0-100) is
  the body-region score that the sheet pipeline below gives one test in which this criterion has that value and
  every other criterion of the region is 0 (the VRU pipeline scores a colour with ``VruScore.COLOR_WEIGHTS``, not
  with the ``Criteria.score`` of the frontal rule).  ``limits=apli`` uses the package's own limits;
  ``limits=flexpli`` feeds it the project's Euro NCAP Flex-PLI limits (tibia 282-340 N m, MCL 19-22 mm), so that
  the rule is compared at the same limits.
* ``kind=region``: the package's sheet pipeline for the lower legform "Knee & Tibia" body region:
  ``process_legform_vru_loadcases`` -> ``generate_vru_pelvis_leg_impact_df`` (the sheet, whose ``Value`` column
  is filled here; for ``limits=flexpli`` its ``HPL``/``LPL`` columns are overwritten with the Flex-PLI limits)
  -> ``crash_protection.data_loader.get_loadcases_from_df`` -> ``VruTestData.from_sheet_dict`` ->
  ``VruTestData.compute_vru_bodyregion_score``; ``score`` is its ``legform_scores`` entry (0-100) of the region
  (``Knee & Tibia``; ``Femur`` and ``Pelvis`` for the femur and sum-of-forces criterion rows).  One row per test
  point of a case; a case's rows share its score.

Units: the package stores bare numbers in the sheet's units; ``unit`` names them (bending moments N m, MCL
elongation mm, upper legform sum of forces kN: the sheet's limits 5.00 and 6.00 are the 5000 and 6000 N of
``crashmetrics.pedestrian.LEGFORM_LIMITS``).
"""

from __future__ import annotations

import datetime
import logging
import os
import sys
from importlib import metadata

import pandas as pd
from euroncap_rating_2026.crash_protection import vru_processing as V
from euroncap_rating_2026.crash_protection.criteria import Criteria
from euroncap_rating_2026.crash_protection.data_loader import get_loadcases_from_df
from reference_table import write_table  # beside this script (sys.path[0] when run)

PACKAGE = "euroncap-rating-2026"
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "euroncap_reference.csv")

COLUMNS = ["kind", "case", "limits", "criterion", "unit", "hpl", "lpl", "value", "point", "t1", "t2", "t3", "t4",
           "mcl", "value_rounded", "thr_green_yellow", "thr_yellow_orange", "thr_orange_brown", "thr_brown_red",
           "color", "score"]

# The project's Euro NCAP Flex-PLI limits (mjxleg.constants EURONCAP_FLEXPLI_*), in the sheet's units
FLEXPLI = {"tibia": (282.0, 340.0, "N m"), "mcl": (19.0, 22.0, "mm")}
TIBIA = [f"Bending moment, T{i}" for i in range(1, 5)]
MCL = "MCL elongation"
UNITS = {"Sum of forces": "kN", MCL: "mm"}   # every other legform criterion is a bending moment, N m


def _unit(name: str) -> str:
    return UNITS.get(name, "N m")


def limit_rows() -> list[dict]:
    """The limits that the package's legform load cases carry, one row per criterion name."""
    points = [V.LegformTestPoint(row=0, col=5, loadcase_name="Upper Leg"),
              V.LegformTestPoint(row=1, col=5, loadcase_name="Lower Leg"),
              V.LegformTestPoint(row=2, col=5, loadcase_name="Lower Leg")]
    rows, seen = [], set()
    for load_case in V.process_legform_vru_loadcases(points):
        for seat in load_case.seats:
            for region in seat.dummy.body_region_list:
                for c in region._criteria:
                    key = (region.name, c.name)
                    if key in seen:
                        continue
                    seen.add(key)
                    rows.append(dict(kind="limit", case=f"{seat.dummy.name}/{region.name}", limits="apli",
                                     criterion=c.name, unit=_unit(c.name), hpl=c.hpl, lpl=c.lpl))
    return rows


def _criterion(name: str, hpl: float, lpl: float, value: float) -> Criteria:
    return Criteria.get_criteria_from_row(pd.Series({"Criteria": name, "HPL": hpl, "LPL": lpl, "Value": value}))


def value_grid(hpl: float, lpl: float, thresholds: tuple[float, float]) -> list[float]:
    """Values below, on, just around and above both limits, inside the scale, and on and around the package's
    rounded colour thresholds (the package rounds a value to 0.01 half up, so 0.004-0.006 steps straddle it)."""
    d = lpl - hpl
    vals = [0.0, hpl / 2, hpl - d / 4, hpl - 0.01, hpl - 0.006, hpl - 0.005, hpl - 0.004, hpl, hpl + 0.004,
            hpl + 0.006, hpl + 0.01]
    vals += [hpl + k * d / 12 for k in range(1, 12)]
    for t in thresholds:
        vals += [t - 0.01, t, t + 0.01]
    vals += [lpl - 0.01, lpl - 0.006, lpl - 0.005, lpl - 0.004, lpl, lpl + 0.004, lpl + 0.01, 1.5 * lpl, 3 * lpl]
    return sorted(set(round(v, 12) for v in vals))


def criterion_rows(limits: list[dict]) -> list[dict]:
    specs = [("apli", r["criterion"], r["hpl"], r["lpl"]) for r in limits
             if r["criterion"] in ("Sum of forces", "Bending moment, F1", MCL, "Bending moment, T1")]
    specs += [("flexpli", "Bending moment, T1", *FLEXPLI["tibia"][:2]), ("flexpli", MCL, *FLEXPLI["mcl"][:2])]
    rows = []
    for limit_set, name, hpl, lpl in specs:
        probe = _criterion(name, hpl, lpl, hpl)
        for i, v in enumerate(value_grid(hpl, lpl, (probe.yellow_orange_threshold, probe.orange_brown_threshold))):
            c = _criterion(name, hpl, lpl, v)
            rows.append(dict(kind="criterion", case=f"{limit_set}/{name}/{i:02d}", limits=limit_set, criterion=name,
                             unit=_unit(name), hpl=hpl, lpl=lpl, value=v, value_rounded=c.value,
                             thr_green_yellow=c.green_yellow_threshold, thr_yellow_orange=c.yellow_orange_threshold,
                             thr_orange_brown=c.orange_brown_threshold, thr_brown_red=c.brown_red_threshold,
                             color=c.color, score=single_criterion_score(limit_set, name, v)))
    return rows


def legform_scores(limit_set: str, lower=(), femur=(), upper=()) -> tuple[dict, dict]:
    """The package's legform body-region scores (0-100) of lower legform tests ``(T1, T2, T3, T4, MCL)`` (Knee &
    Tibia), femur tests ``(F1, F2, F3)`` and upper legform tests ``(sum of forces,)``, through its sheet pipeline;
    also the test point names given to the lower legform tests."""
    groups = [(lower, 2, "Lower Leg", TIBIA + [MCL]), (femur, 1, "Lower Leg", [f"Bending moment, F{i}" for i in
                                                                             (1, 2, 3)]),
              (upper, 0, "Upper Leg", ["Sum of forces"])]
    tps, values, names = [], {}, {}
    for tests, row, load_case, crits in groups:
        for j, p in enumerate(tests):
            tp = V.LegformTestPoint(row=row, col=3 + j, loadcase_name=load_case)
            name = V.common.format_test_point(tp.row, tp.col)
            tps.append(tp)
            values.update({(name, c): v for c, v in zip(crits, p)})
            names.setdefault(row, []).append(name)
    df = V.generate_vru_pelvis_leg_impact_df(V.process_legform_vru_loadcases(tps))
    df["Value"] = [values[(tp, crit)] for tp, crit in zip(df["Test point"], df["Criteria"])]
    if limit_set == "flexpli":
        for crit, key in [(MCL, "mcl")] + [(t, "tibia") for t in TIBIA]:
            df.loc[df["Criteria"] == crit, ["HPL", "LPL"]] = FLEXPLI[key][:2]
    data = V.VruTestData.from_sheet_dict({"CP - VRU Pelvis & Leg Impact": get_loadcases_from_df(df)})
    data.compute_vru_bodyregion_score()
    return data.legform_scores, names.get(2, [])


def single_criterion_score(limit_set: str, name: str, value: float) -> float:
    """The package's body-region score of one test in which ``name`` is ``value`` and every other criterion 0."""
    if name == "Sum of forces":
        return legform_scores(limit_set, upper=[(value,)])[0]["Pelvis"]
    if name.startswith("Bending moment, F"):
        return legform_scores(limit_set, femur=[(value, 0.0, 0.0)])[0]["Femur"]
    lower = [value if c == name else 0.0 for c in TIBIA + [MCL]]
    return legform_scores(limit_set, lower=[tuple(lower)])[0]["Knee & Tibia"]


# (case, limit set, test points (T1, T2, T3, T4 in N m, MCL in mm)).  Single points: every value below the higher
# limit (green), at or above the lower limit (red), or inside the scale, with the worst criterion varied; then
# grids of several points.
REGION_CASES = [
    ("flexpli/all_green", "flexpli", [(150.0, 200.0, 250.0, 281.0, 18.0)]),
    ("flexpli/one_gauge_red", "flexpli", [(150.0, 200.0, 345.0, 281.0, 18.0)]),
    ("flexpli/gauge_at_lpl", "flexpli", [(340.0, 200.0, 100.0, 50.0, 18.0)]),
    ("flexpli/mcl_red", "flexpli", [(150.0, 200.0, 250.0, 281.0, 22.5)]),
    ("flexpli/all_red", "flexpli", [(341.0, 350.0, 360.0, 400.0, 25.0)]),
    ("flexpli/gauge_mid", "flexpli", [(150.0, 311.0, 250.0, 200.0, 18.0)]),
    ("flexpli/gauge_yellow_mcl_brown", "flexpli", [(290.0, 200.0, 250.0, 100.0, 21.5)]),
    ("flexpli/two_points_green_red", "flexpli", [(150.0, 200.0, 250.0, 281.0, 18.0),
                                                 (341.0, 350.0, 360.0, 400.0, 25.0)]),
    ("flexpli/three_points_green", "flexpli", [(150.0, 200.0, 250.0, 281.0, 18.0), (100.0, 120.0, 130.0, 140.0, 5.0),
                                               (281.9, 281.9, 281.9, 281.9, 18.9)]),
    ("apli/all_green", "apli", [(150.0, 200.0, 250.0, 274.0, 26.0)]),
    ("apli/one_gauge_red", "apli", [(150.0, 200.0, 325.0, 274.0, 26.0)]),
    ("apli/mcl_red", "apli", [(150.0, 200.0, 250.0, 274.0, 32.0)]),
    ("apli/all_red", "apli", [(320.0, 330.0, 340.0, 350.0, 33.0)]),
    ("apli/gauge_mid", "apli", [(150.0, 297.5, 250.0, 200.0, 26.0)]),
    ("apli/two_points_green_red", "apli", [(150.0, 200.0, 250.0, 274.0, 26.0), (320.0, 330.0, 340.0, 350.0, 33.0)]),
]


def region_rows() -> list[dict]:
    rows = []
    for case, limit_set, points in REGION_CASES:
        scores, names = legform_scores(limit_set, lower=points)
        score = scores["Knee & Tibia"]
        for name, (t1, t2, t3, t4, mcl) in zip(names, points):
            rows.append(dict(kind="region", case=case, limits=limit_set, criterion="Knee & Tibia", point=name,
                             t1=t1, t2=t2, t3=t3, t4=t4, mcl=mcl, score=score))
    return rows


def main() -> None:
    logging.disable(logging.CRITICAL)   # the package logs warnings about the (here empty) headform part
    version = metadata.version(PACKAGE)
    limits = limit_rows()
    rows = limits + criterion_rows(limits) + region_rows()
    header = [
        f"# Reference: {PACKAGE} {version} (Euro NCAP IVZW, made by IVEX NV; Apache-2.0), Euro NCAP 2026 "
        "crash protection VRU scoring",
        "# Functions: crash_protection.vru_processing.process_legform_vru_loadcases (kind=limit); "
        "crash_protection.criteria.Criteria.get_criteria_from_row (kind=criterion: value_rounded, thr_*, color);",
        "#   score (kind=criterion and kind=region): process_legform_vru_loadcases, generate_vru_pelvis_leg_impact_df, "
        "crash_protection.data_loader.get_loadcases_from_df,",
        "#   VruTestData.from_sheet_dict, VruTestData.compute_vru_bodyregion_score -> legform_scores[region]",
        "# limits=apli: the package's own limits; limits=flexpli: the project's Euro NCAP Flex-PLI limits "
        "(tibia 282-340 N m, MCL 19-22 mm) fed to the package",
        "# Units: the sheet's (bending moment N m, MCL mm, sum of forces kN); score 0-100 (percent of the "
        "criterion's or region's full score)",
        f"# Made by: {sys.executable} tests/data/make_euroncap_reference.py "
        f"(a venv with {PACKAGE}=={version} and numpy; see the script's docstring)",
        f"# Date: {datetime.date.today().isoformat()}; Python {sys.version.split()[0]}, "
        f"pandas {pd.__version__}",
    ]
    write_table(OUT, header, COLUMNS, rows)


if __name__ == "__main__":
    main()
