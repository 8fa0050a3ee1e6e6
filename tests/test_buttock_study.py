"""The buttock-mass study's plan: shapes as Params rows of one compiled scenario.

The study itself runs for tens of minutes (``mjxleg run buttock_mass``); its numbers are in the
README. These tests check its plan without simulating: every shape's front-end heights come from
``constants.FRONTENDS`` (seed 004 BLE heights), rows map back to their shape, and the three
scenarios share one structure across shapes.
"""

import numpy as np
import pytest

from mjxleg import constants as C
from mjxleg.model import params as P
from mjxleg.studies import STUDIES
from mjxleg.studies import buttock_mass as bm


def test_plan_is_seed004s_grid():
    """The plan against the seed 004 tables in the package data, read here straight from the CSV files:
    the masses are the isolated rows of Tables A1/A2 (0-7 kg, every mass in both shapes), the shapes and their
    order are Fig. 14's, every published optimal mass lies within the calibration bounds, and the study is
    registered under its name."""
    import pandas as pd

    from mjxleg.model import data
    tab = pd.read_csv(data.path("seed004_tables_A1_A2.csv"), comment="#")
    iso = tab[tab["model"] == "isolated"]
    for shape in ("shape1", "shape2"):
        assert iso.loc[iso["shape"] == shape, "butt_mass_kg"].tolist() == bm.MASSES.tolist()
    fig14 = pd.read_csv(data.path("seed004_fig14_optimal_mass.csv"), comment="#")
    assert list(bm.SHAPES) == fig14["shape"].tolist()
    lo, hi = bm.MASS_BOUNDS
    assert ((fig14["optimal_mass_kg"] >= lo) & (fig14["optimal_mass_kg"] <= hi)).all()
    assert STUDIES["buttock_mass"] is bm


def test_grid_rows_carry_each_shapes_front_end():
    g = bm._grid(bm.SHAPES, bm.MASSES)
    assert len(g) == 4 * 8
    assert sorted(set(g["butt_mass"])) == list(np.arange(8.0))   # seed 004: 0-7 kg at 1 kg
    for s in bm.SHAPES:
        rows = g[np.isclose(g["ble_height"], C.FRONTENDS[s].ble_height)]
        assert len(rows) == 8
        assert np.allclose(rows["bumper_height"], C.FRONTENDS[s].bumper_height)
        # the shape's default Params and the grid agree on every front-end field
        base = P.default_params(s)
        for f in bm.SHAPE_FIELDS:
            assert float(getattr(base, f)) == pytest.approx(rows[f].iloc[0])
    # seed 004 Sec. 4.2: BLE heights 609, 664, 754, 869 mm
    assert sorted(round(C.FRONTENDS[s].ble_height * 1e3) for s in bm.SHAPES) == [609, 664, 754, 869]


def test_rows_map_back_to_their_shape():
    import pandas as pd
    df = pd.DataFrame({"ble_height_mm": [C.FRONTENDS[s].ble_height * 1e3 for s in bm.SHAPES]})
    assert bm._shape_of(df, bm.SHAPES) == list(bm.SHAPES)


def test_one_structure_for_all_shapes():
    sc = bm.scenarios(quick=False)
    assert sc["full"].setup == "full_body" and sc["isolated"].setup == "isolated"
    assert sc["full"].anthropometry == sc["isolated"].anthropometry == "cn50m"   # seed 004
    assert sc["full"].duration == sc["isolated"].duration == pytest.approx(0.05)
    # the contact radii, the only front-end geometry the model compiles in, are the same for every shape
    radii = {(f.bumper_radius, f.ble_radius, f.lbs_radius) for f in C.FRONTENDS.values()}
    assert len(radii) == 1


def test_seed004_comparison_puts_published_values_beside_ours():
    """Reference: seed 004 Tables A1/A2 (assets CSV); ours = 2 x published, so every ratio is 2 exactly."""
    import pandas as pd

    from mjxleg.model import published
    tab = published.seed004_tables()
    full = tab[tab["model"] == "full"][["shape", *bm.METRICS]].copy()
    full[bm.METRICS] *= 2.0
    iso = tab[tab["model"] == "isolated"][["shape", "butt_mass_kg", *bm.METRICS]].copy()
    iso[bm.METRICS] *= 2.0
    c = bm.seed004_comparison(full, pd.concat([iso], ignore_index=True))
    assert len(c) == len(tab) == 18
    ratios = c[[f"{m}_ratio" for m in bm.METRICS]].to_numpy()
    assert np.allclose(ratios, 2.0, rtol=1e-12)
    row = c[(c["shape"] == "shape1") & (c["model"] == "full")].iloc[0]
    assert row["femur_mid_moment_Nm_seed004"] == pytest.approx(139.51)   # Table A1, full body
