"""The default study end to end through the CLI, in its reduced form (0 and 7 kg, 10 ms)."""

import pandas as pd
import pytest

from mjxleg import cli

REQUIRED = ["butt_mass_kg", "femur_up_moment_Nm", "femur_mid_moment_Nm", "femur_low_moment_Nm",
            "tibia_up_moment_Nm", "tibia_midup_moment_Nm", "tibia_midlow_moment_Nm", "tibia_low_moment_Nm",
            "mcl_elongation_mm", "acl_elongation_mm", "pcl_elongation_mm", "status"]


@pytest.mark.slow
def test_quickstart_cli_quick(tmp_path, capsys):
    assert cli.main(["run", "quickstart", "--out", str(tmp_path), "--quick"]) == 0
    out = capsys.readouterr().out
    assert "seed 004" in out
    df = pd.read_csv(tmp_path / "summary.csv")
    assert list(df["butt_mass_kg"]) == [0.0, 7.0]
    assert set(REQUIRED) <= set(df.columns)
    assert (df["status"] == "ok").all()
    assert df[REQUIRED[1:-1]].notna().all().all()
    assert (tmp_path / "summary.parquet").exists()
    png = tmp_path / "quickstart.png"
    assert png.exists() and png.stat().st_size > 10_000
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "summary.parquet"), df, check_dtype=False)


def test_studies_lists_quickstart(capsys):
    assert cli.main(["studies"]) == 0
    assert "quickstart" in capsys.readouterr().out
