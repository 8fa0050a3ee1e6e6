"""Write ``crashmetrics_reference.csv``: the legform sliding scale, aPLI point scores, SAE J211 CFC filter and
g conversion of the ``crashmetrics`` package, on inputs that ``tests/test_crashmetrics_reference.py`` also gives
the project's own functions.

``crashmetrics`` (PyPI, MIT) is kept out of the project's venv; run this script with a venv of its own:

    python3.11 -m venv /tmp/cm && /tmp/cm/bin/pip install crashmetrics==0.6.0
    /tmp/cm/bin/python tests/data/make_crashmetrics_reference.py

It writes ``crashmetrics_reference.csv`` beside itself.  Row kinds and the package's functions used:

* ``kind=limit``: ``crashmetrics.pedestrian.LEGFORM_LIMITS`` (aPLI and upper legform higher / lower limits).
* ``kind=sliding_scale``: ``crashmetrics.pedestrian.sliding_scale(value, higher, lower)`` on a grid of values for
  several limit pairs (below, on, just around and above both limits, inside the scale).
* ``kind=apli_point``: ``crashmetrics.pedestrian.apli_point_score(femur, [T1, T2, T3, T4], mcl, round_to)``: the
  tibia, MCL, femur and knee/tibia scores (``round_to`` empty: None, unrounded).
* ``kind=cfc``: ``crashmetrics.signals.cfc_filter(time, signal, cfc, pad_ms)``, one row per sample ``i`` of a
  signal ``x`` sampled every ``dt`` seconds.
* ``kind=to_g``: ``crashmetrics.signals.to_g(value, "m/s^2")`` and ``STANDARD_GRAVITY``.

Units: bending moment N m, MCL elongation mm, sum of forces N (the package's units), time s, acceleration m/s^2
in and g out.
"""

from __future__ import annotations

import datetime
import os
import sys
from importlib import metadata

import numpy as np
from crashmetrics import signals
from crashmetrics.pedestrian import LEGFORM_LIMITS, apli_point_score, sliding_scale
from reference_table import write_table  # beside this script (sys.path[0] when run)

PACKAGE = "crashmetrics"
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "crashmetrics_reference.csv")

COLUMNS = ["kind", "case", "function", "higher", "lower", "value", "t1", "t2", "t3", "t4", "femur", "mcl",
           "round_to", "cfc", "dt", "pad_ms", "i", "x", "out", "out_tibia", "out_mcl", "out_femur", "out_knee_tibia"]

# (case, higher, lower): the project's Euro NCAP Flex-PLI limits (tibia N m, MCL mm), the package's aPLI and upper
# legform limits, and one pair of small numbers
SCALES = [("flexpli_tibia", 282.0, 340.0), ("flexpli_mcl", 19.0, 22.0)]
SCALES += [(k, *v) for k, v in LEGFORM_LIMITS.items()]
SCALES += [("unit", 0.25, 1.75)]

DT = 1e-4            # s: 10 kHz sampling
N_SAMPLES = 600      # 60 ms
CFCS = (60, 180, 600, 1000)


def value_grid(h: float, lo: float) -> list[float]:
    d = lo - h
    vals = [0.0, h / 2, h * (1 - 1e-9), h, h * (1 + 1e-9)] + [h + k * d / 12 for k in range(1, 12)]
    vals += [lo * (1 - 1e-9), lo, lo * (1 + 1e-9), 2 * lo]
    return sorted(set(vals))


def pulse() -> np.ndarray:
    """A 5 ms half-sine from 2 ms, with a 3 kHz ripple during the pulse, zero before and after (amplitude 1)."""
    t = np.arange(N_SAMPLES) * DT
    s = np.clip((t - 0.002) / 0.005, 0.0, 1.0)
    on = (s > 0.0) & (s < 1.0)
    return np.where(on, np.sin(np.pi * s) + 0.2 * np.sin(2 * np.pi * 3000.0 * t) * np.sin(np.pi * s), 0.0)


def rows_limits() -> list[dict]:
    return [dict(kind="limit", case=k, function="crashmetrics.pedestrian.LEGFORM_LIMITS", higher=h, lower=lo)
            for k, (h, lo) in LEGFORM_LIMITS.items()]


def rows_sliding_scale() -> list[dict]:
    return [dict(kind="sliding_scale", case=f"{case}/{i:02d}", function="crashmetrics.pedestrian.sliding_scale",
                 higher=h, lower=lo, value=v, out=sliding_scale(v, h, lo))
            for case, h, lo in SCALES for i, v in enumerate(value_grid(h, lo))]


def rows_apli_point() -> list[dict]:
    # (case, femur N m, tibia gauges T1-T4 N m, MCL mm): each criterion below, inside and above its scale, the
    # worst tibia gauge in turn at each position, negative (opposite bending) gauges
    tests = [("all_below", 300.0, (100.0, 150.0, 200.0, 250.0), 20.0),
             ("tibia_inside", 300.0, (100.0, 290.0, 200.0, 250.0), 20.0),
             ("tibia_worst_first", 300.0, (310.0, 290.0, 200.0, 250.0), 20.0),
             ("tibia_worst_last", 300.0, (100.0, 150.0, 200.0, 301.0), 20.0),
             ("tibia_negative", 300.0, (100.0, -305.0, 200.0, 250.0), 20.0),
             ("mcl_inside", 300.0, (100.0, 150.0, 200.0, 250.0), 29.5),
             ("mcl_lower_than_tibia", 300.0, (100.0, 290.0, 200.0, 250.0), 31.0),
             ("femur_inside", 415.0, (100.0, 150.0, 200.0, 250.0), 20.0),
             ("all_above", 450.0, (330.0, 340.0, 350.0, 360.0), 33.0),
             ("thirds", 406.6666666666667, (290.0, 10.0, 20.0, 30.0), 28.666666666666668)]
    out = []
    for case, femur, tibia, mcl in tests:
        for round_to in (None, 3):
            s = apli_point_score(femur, list(tibia), mcl, round_to=round_to)
            out.append(dict(kind="apli_point", case=f"{case}/{round_to}", function="crashmetrics.pedestrian."
                            "apli_point_score", t1=tibia[0], t2=tibia[1], t3=tibia[2], t4=tibia[3], femur=femur,
                            mcl=mcl, round_to=round_to, out_tibia=s.tibia, out_mcl=s.mcl, out_femur=s.femur,
                            out_knee_tibia=s.knee_tibia))
    return out


def rows_cfc() -> list[dict]:
    """The pulse (zero at both ends) unpadded for every class; the pulse on a constant offset of 1 with the
    package's default padding (10 ms) for CFC 180."""
    t = np.arange(N_SAMPLES) * DT
    cases = [(f"pulse/cfc{c}", c, 0.0, pulse()) for c in CFCS]
    cases += [("offset_padded/cfc180", 180, 10.0, 1.0 + pulse())]
    out = []
    for case, cfc, pad_ms, x in cases:
        y = signals.cfc_filter(t, x, cfc, pad_ms=pad_ms)
        out += [dict(kind="cfc", case=case, function="crashmetrics.signals.cfc_filter", cfc=cfc, dt=DT,
                     pad_ms=pad_ms, i=i, x=x[i], out=y[i]) for i in range(N_SAMPLES)]
    return out


def rows_to_g() -> list[dict]:
    out = [dict(kind="to_g", case="STANDARD_GRAVITY", function="crashmetrics.signals.STANDARD_GRAVITY",
                out=signals.STANDARD_GRAVITY)]
    for v in (0.0, 9.80665, 1000.0, 150.0 * 9.80665, 2000.0):
        out.append(dict(kind="to_g", case=f"to_g/{v!r}", function="crashmetrics.signals.to_g", value=v,
                        out=float(signals.to_g(np.array([v]), "m/s^2")[0])))
    return out


def main() -> None:
    version = metadata.version(PACKAGE)
    rows = rows_limits() + rows_sliding_scale() + rows_apli_point() + rows_cfc() + rows_to_g()
    header = [
        f"# Reference: {PACKAGE} {version} (PyPI; MIT), Python tools for automotive crash engineering metrics",
        "# Functions: crashmetrics.pedestrian.LEGFORM_LIMITS (kind=limit), crashmetrics.pedestrian.sliding_scale "
        "(kind=sliding_scale), crashmetrics.pedestrian.apli_point_score (kind=apli_point),",
        "#   crashmetrics.signals.cfc_filter (kind=cfc), crashmetrics.signals.to_g and STANDARD_GRAVITY (kind=to_g)",
        "# Units: bending moment N m, MCL mm, sum of forces N, time s, acceleration m/s^2 in and g out; round_to "
        "empty = None (unrounded)",
        f"# Made by: {sys.executable} tests/data/make_crashmetrics_reference.py (a venv with {PACKAGE}=={version}; "
        "see the script's docstring)",
        f"# Date: {datetime.date.today().isoformat()}; Python {sys.version.split()[0]}, numpy {np.__version__}",
    ]
    write_table(OUT, header, COLUMNS, rows)


if __name__ == "__main__":
    main()
