"""The transcriptions of seed 004 in mjxleg/model/data/ (Tables A1/A2 and Fig. 14), checked against the seed text.

The seed text is the verbatim excerpt ``tests/data/seed004_appendix.txt`` (Secs. 4.1 and 4.2 and the Appendix of
Ma et al. 2020, docs/references.md), which the repository carries, so these checks run on a clean clone.
"""

import re
from pathlib import Path

import numpy as np
import pytest

from mjxleg import constants
from mjxleg.model import published

SEED004_EXCERPT = Path(__file__).resolve().parent / "data" / "seed004_appendix.txt"


def _seed004_text():
    """The excerpt without its '#' header lines, on one line with single spaces."""
    lines = SEED004_EXCERPT.read_text(encoding="utf-8").splitlines()
    return " ".join(" ".join(ln for ln in lines if not ln.startswith("#")).split())


def test_seed004_tables_transcription():
    t = published.seed004_tables()
    assert len(t) == 18  # 2 shapes x (full + 8 isolated masses)
    key = t["model"] + t["butt_mass_kg"].fillna(-1).astype(int).astype(str)
    t = t.assign(key=key)
    a1 = t[t["shape"] == "shape1"].set_index("key")
    # spot values read in seed 004's Appendix, Table A1 (Shape 1)
    assert a1.loc["full-1", "femur_up_moment_Nm"] == pytest.approx(131.01)
    assert a1.loc["isolated0", "femur_up_moment_Nm"] == pytest.approx(64.38)
    assert a1.loc["isolated7", "femur_mid_moment_Nm"] == pytest.approx(295.99)
    assert a1.loc["full-1", "mcl_elongation_mm"] == pytest.approx(29.11)
    assert a1.loc["isolated1", "pcl_elongation_mm"] == pytest.approx(16.01)
    assert a1.loc["isolated4", "tibia_low_moment_Nm"] == pytest.approx(114.27)
    a2 = t[t["shape"] == "shape2"].set_index("key")
    # Table A2 (Shape 2)
    assert a2.loc["full-1", "tibia_midlow_moment_Nm"] == pytest.approx(151.23)
    assert a2.loc["isolated3", "acl_elongation_mm"] == pytest.approx(13.56)
    assert a2.loc["isolated0", "pcl_elongation_mm"] == pytest.approx(0.99)
    assert a2.loc["isolated6", "femur_mid_moment_Nm"] == pytest.approx(228.99)
    assert set(published.SEED004_METRICS) <= set(t.columns)


def test_seed004_optimal_mass_transcription():
    o = published.seed004_optimal_mass()
    assert list(o.columns) == ["shape", "bleh_mm", "optimal_mass_kg"]
    assert list(o["shape"]) == ["shape0", "shape1", "shape2", "shape3"]
    # seed 004 Sec. 4.2 / Fig. 14: BLEH 609, 664, 754, 869 mm; optimal mass 0.5, 1, 3, 6 kg
    assert list(o["bleh_mm"]) == [609, 664, 754, 869]
    assert list(o["optimal_mass_kg"]) == [0.5, 1.0, 3.0, 6.0]
    # the BLE heights of our front-ends are the seed's (constants.FRONTENDS, m -> mm)
    for shape, bleh in zip(o["shape"], o["bleh_mm"]):
        assert constants.FRONTENDS[shape].ble_height * 1000.0 == pytest.approx(bleh, abs=1e-9)
    # Fig. 14's "positive correlation trend"
    assert np.all(np.diff(o["optimal_mass_kg"]) > 0)


_A_ROWS = {"Femur-up moment [Nm]": "femur_up_moment_Nm", "Femur-mid moment [Nm]": "femur_mid_moment_Nm",
           "Femur-low moment [Nm]": "femur_low_moment_Nm", "MCL elongation [mm]": "mcl_elongation_mm",
           "ACL elongation [mm]": "acl_elongation_mm", "PCL elongation [mm]": "pcl_elongation_mm",
           "Tibia-up moment [Nm]": "tibia_up_moment_Nm", "Tibia-midup moment [Nm]": "tibia_midup_moment_Nm",
           "Tibia-midlow moment [Nm]": "tibia_midlow_moment_Nm", "Tibia-low moment [Nm]": "tibia_low_moment_Nm"}


def test_seed004_tables_match_seed_text_every_cell():
    """All 180 cells of mjxleg/model/data/seed004_tables_A1_A2.csv against the Appendix of the seed text."""
    text = _seed004_text()
    appendix = text[text.index("Table A1. Peak values"):]
    blocks = dict(zip(("shape1", "shape2"), appendix.split("Table A2. Peak values")))
    t = published.seed004_tables()
    n = 0
    for shape, block in blocks.items():
        sub = t[t["shape"] == shape]
        full = sub[sub["model"] == "full"]
        iso = sub[sub["model"] == "isolated"].set_index("butt_mass_kg")
        for label, col in _A_ROWS.items():
            m = re.search(re.escape(label) + r"((?: \d+\.\d+){9})", block)
            assert m is not None, (shape, label)
            seed = [float(v) for v in m.group(1).split()]  # Full, m = 0 .. 7 kg
            ours = [float(full[col].item())] + [float(iso.loc[float(k), col]) for k in range(8)]
            assert ours == seed, (shape, col)
            n += len(seed)
    assert n == 180


def test_seed004_optimal_mass_matches_seed_text():
    text = _seed004_text()
    # BLE heights as the text gives them (Sec. 4.2)
    assert "Shape 0 (609 mm)" in text and "Shape 1 (664 mm)" in text
    assert "Shape 3 (BLEH = 869 mm)" in text and "Shape 2 (BLEH = 754 mm)" in text
    # optimal masses stated in the text (Shape 1's 1 kg is inferred from Sec. 4.1, see the CSV header)
    assert re.search(r"optimal but- ?tock mass for Shape 0 and Shape 3 is 0\.5 kg and 6 kg", text)
    assert "optimal buttock mass of 3 kg for the Shape 2" in text
    assert "When m = 1 kg, the predicted femur bending moments" in text
    o = published.seed004_optimal_mass().set_index("shape")
    assert o.loc["shape0", "optimal_mass_kg"] == 0.5 and o.loc["shape3", "optimal_mass_kg"] == 6.0
    assert o.loc["shape2", "optimal_mass_kg"] == 3.0 and o.loc["shape1", "optimal_mass_kg"] == 1.0
