"""Write ``mjxleg/model/data/ivarsson2009_corridors.csv``: arc-length response corridors of the Ivarsson 2009 tests.

The corridors come from ARCGen (Hartlen & Cronin 2022, Front Bioeng Biotechnol 10:843148; the ``arcgen-python``
package, GPL-3.0).  It stays out of mjxleg's dependencies: run this script in a venv of its own,

    python3.11 -m venv /tmp/arcvenv && /tmp/arcvenv/bin/pip install arcgen-python==2026.1.0 pandas
    /tmp/arcvenv/bin/python tests/data/make_ivarsson_corridors.py

and the study ``components`` reads the table it writes (never the package).  The signals are the package data's
force-time histories (``mjxleg/model/data/ivarsson2009_femur``) of the 23 male tests of
``ivarsson2009_setup.csv``, from each test's contact onset to its force peak (the traces stop there), time in ms
from the onset and force in kN.  The onset is the study's (``constants.COMPONENT_ONSET_FRACTION``, 2 % of the
peak; written here again because this venv has no mjxleg).  One corridor per loading mode: ``bending`` (5 tests)
and ``combined`` (18 tests).  ARCGen's defaults, but ``nWarpCtrlPts=0`` (no signal registration: the tests are
aligned at their onsets) and ``EllipseKFact=1`` (one standard deviation).

Columns: ``mode``, ``curve`` (``average``, ``inner``, ``outer``), ``point``, ``time_ms``, ``force_kN``.
"""

from __future__ import annotations

import datetime
from pathlib import Path

import numpy as np
import pandas as pd
from arcgen import arcgen

DATA = Path(__file__).resolve().parents[2] / "mjxleg" / "model" / "data"
OUT = DATA / "ivarsson2009_corridors.csv"
ONSET_FRACTION = 0.02       # constants.COMPONENT_ONSET_FRACTION
ARCGEN = dict(nResamplePoints=250, CorridorRes=250, NormalizeSignals="on", EllipseKFact=1, MinCorridorWidth=0,
              nWarpCtrlPts=0)


def signals(mode: str) -> list[dict]:
    setup = pd.read_csv(DATA / "ivarsson2009_setup.csv", comment="#", dtype={"test": str})
    force = pd.read_csv(DATA / "ivarsson2009_femur" / "Ivarsson_et_al_2009_impactor_force.csv", sep=";", skiprows=1)
    out = []
    for tid in setup.loc[setup["mode"] == mode, "test"]:
        f = force[["Time", tid]].dropna()
        t, fv = f["Time"].to_numpy(), f[tid].to_numpy()
        ip = int(np.argmax(fv))
        i0 = np.nonzero(fv[:ip] < ONSET_FRACTION * fv[ip])[0][-1]
        out.append({"data": np.column_stack([t[i0:ip + 1] - t[i0], fv[i0:ip + 1]]), "specId": tid})
    return out


def main() -> None:
    rows = []
    for mode in ("bending", "combined"):
        avg, inner, outer, _, _ = arcgen(signals(mode), **ARCGEN)
        for name, c in (("average", avg), ("inner", inner), ("outer", outer)):
            for i, (x, y) in enumerate(np.asarray(c)):
                rows.append(dict(mode=mode, curve=name, point=i, time_ms=float(x), force_kN=float(y)))
    head = (f"# Arc-length response corridors (ARCGen, arcgen-python 2026.1.0, GPL-3.0, run in a venv of its own) "
            f"of the Ivarsson et al. 2009 male tests, written by tests/data/make_ivarsson_corridors.py on "
            f"{datetime.date.today().isoformat()}: force (kN) vs time from contact onset (ms), mean +/- 1 SD ellipses; "
            f"settings {ARCGEN}\n")
    OUT.write_text(head + pd.DataFrame(rows).to_csv(index=False))
    print(f"wrote {OUT} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
