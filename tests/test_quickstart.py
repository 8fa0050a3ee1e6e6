"""The default study end to end through the ``mjxleg`` script, in its reduced form (0 and 7 kg, 10 ms)."""

import subprocess
import sys

import pandas as pd
import pytest

from mjxleg import cli

REQUIRED = ["butt_mass_kg", "femur_up_moment_Nm", "femur_mid_moment_Nm", "femur_low_moment_Nm",
            "tibia_up_moment_Nm", "tibia_midup_moment_Nm", "tibia_midlow_moment_Nm", "tibia_low_moment_Nm",
            "mcl_elongation_mm", "acl_elongation_mm", "pcl_elongation_mm", "status"]


def _script(*args, timeout=600):
    """``mjxleg ARGS`` as the installed script runs it (``cli.console_main``), in a fresh process that inherits
    the test run's cache folder (``MJXLEG_CACHE_DIR``, conftest)."""
    return subprocess.run([sys.executable, "-m", "mjxleg.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_quickstart_cli_quick(tmp_path):
    # `mjxleg run` leaves by os._exit (cli.FAST_EXIT_COMMANDS): its table, files and exit code must all be there
    p = _script("run", "quickstart", "--out", str(tmp_path), "--quick")
    assert p.returncode == 0, p.stderr[-3000:]
    assert "seed 004" in p.stdout and "mean |relative error|" in p.stdout
    assert "quickstart written to" in p.stderr
    df = pd.read_csv(tmp_path / "summary.csv")
    assert list(df["butt_mass_kg"]) == [0.0, 7.0]
    assert set(REQUIRED) <= set(df.columns)
    assert (df["status"] == "ok").all()
    assert df[REQUIRED[1:-1]].notna().all().all()
    assert (tmp_path / "summary.parquet").exists()
    png = tmp_path / "quickstart.png"
    assert png.exists() and png.stat().st_size > 10_000
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "summary.parquet"), df, check_dtype=False)


def test_run_of_an_unknown_study_exits_2_with_the_error(tmp_path):
    p = _script("run", "no_such_study", "--out", str(tmp_path), timeout=120)
    assert p.returncode == 2
    assert "unknown study 'no_such_study'" in p.stderr and "quickstart" in p.stderr


def test_studies_lists_quickstart(capsys):
    assert cli.main(["studies"]) == 0
    assert "quickstart" in capsys.readouterr().out
