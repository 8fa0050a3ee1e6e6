"""The transcription of seed 004 Tables A1/A2 in assets/ (checked against the seed text)."""

import pytest

from mjxleg import published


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
