"""``sweep`` against a Python loop over ``simulate``; no recompilation between chunks, nor between ``simulate``
and ``sweep`` on one Scenario.

The sweep runs chunks of 32 as blocks of the scenario's ``batch_size`` (32 by default) on the fenced, batched path
(``loop.run_batch``: per-body barriers, one Cholesky solve per variant); ``simulate`` runs its variant as a
block of the same program, so the rows must agree to float32 rounding of the same program."""

import numpy as np
import pandas as pd
import pytest

import mjxleg
from mjxleg import rollout

RTOL = 1e-3   # sweep row vs simulate row: float32; measured 0 since simulate runs a block of the sweep's program
              # (5.1e-5, the unfiltered tibia acceleration, when simulate ran unbatched); kept as it was
ATOL = 1e-3   # in each column's unit (mm, N m, kN, g, deg, %): float32 noise on near-zero values
LOOP_EVERY = 4  # the rows compared with a loop over simulate(): 16 of the 64, 8 in each chunk


@pytest.fixture(scope="module")
def grid():
    rng = np.random.default_rng(0)
    return pd.DataFrame({
        "butt_mass": rng.uniform(0.0, 7.0, 64),
        "lig_stiffness_scale": rng.uniform(0.5, 2.0, 64),
        "bumper_height": rng.uniform(0.40, 0.55, 64),
    })


def test_sweep_equals_loop_and_does_not_recompile(short_scenario, grid, programs):
    sc = short_scenario
    with programs() as n:
        df = mjxleg.sweep(sc, grid, chunk_size=32, progress=False)
    assert n.programs <= 1, f"2 chunks of one scenario traced or loaded {n.programs} programs"
    assert len(df) == 64 and (df["status"] == "ok").all()
    np.testing.assert_allclose(df["butt_mass_kg"], grid["butt_mass"], rtol=1e-6)

    cols = [c for c in df.columns if c.endswith(("_Nm", "_mm", "_kN", "_g", "_deg", "_pct"))]
    # every 4th row of both chunks through simulate(), which runs each as a padded block of the sweep's program
    rows = np.arange(0, len(grid), LOOP_EVERY)
    with programs() as n:   # simulate after a sweep (chunks of 32) on the same Scenario: its program, nothing new
        loop = pd.DataFrame([mjxleg.simulate(sc, grid.iloc[i].to_dict()).row for i in rows])
    assert (n.programs, n.executables) == (0, 0), "simulate after sweep obtained a program"
    for col in cols:
        np.testing.assert_allclose(df[col].to_numpy()[rows], loop[col].to_numpy(dtype=float), rtol=RTOL,
                                   atol=ATOL, err_msg=col)

    # a third chunk, new values, same scenario and chunk size: no program and no executable, from a cache or not
    with programs() as n:
        mjxleg.sweep(sc, grid.iloc[:5].assign(butt_mass=1.5), chunk_size=32, progress=False)
    assert (n.programs, n.executables) == (0, 0)


def test_simulate_then_sweeps_of_any_chunk_size_share_one_program(short_scenario, grid, programs):
    """Issue 35: one compiled program per Scenario.  ``simulate`` first, then sweeps of 5 and of 20 variants in
    chunks of 3 and of 40 (below and above the batch size): one program and one executable in all."""
    sc = short_scenario.batched(8)   # a Scenario of its own: nothing of it is compiled yet in this process
    with programs() as n:
        r = mjxleg.simulate(sc, butt_mass=2.0)
    assert (n.programs, n.executables) == (1, 1)
    with programs() as n:
        a = mjxleg.sweep(sc, grid.iloc[:5], chunk_size=3, progress=False)
        b = mjxleg.sweep(sc, grid.iloc[:20], chunk_size=40, progress=False)
        again = mjxleg.simulate(sc, butt_mass=2.0)
    assert (n.programs, n.executables) == (0, 0), "a sweep or simulate after simulate obtained a program"
    assert len(a) == 5 and len(b) == 20 and (b["status"] == "ok").all()
    pd.testing.assert_frame_equal(a, b.iloc[:5])          # chunks of 3 and of 40, the same blocks: the same rows
    assert r.row.equals(again.row)


def test_the_recompile_guard_sees_a_program_from_the_cache(short_scenario, grid, programs, monkeypatch):
    """Negative control of the guard above: force a fresh program for every chunk (the compiled rollout is
    no longer kept per Scenario, as a cache key that changed between chunks would do).  Each chunk's program
    then comes from the warm trace cache, not from a trace, so a count of traces stays at 0; the guard's
    count must see every one."""
    sc = short_scenario
    mjxleg.sweep(sc, grid.iloc[:32], chunk_size=32, progress=False)     # the entry is on disk now (the shape
                                                                        # of the test above: no new compile)
    fresh = rollout.compiled_rollout.__wrapped__                        # without the per-Scenario lru_cache
    monkeypatch.setattr(rollout, "compiled_rollout", lambda scenario: fresh(scenario))
    with programs() as n:
        mjxleg.sweep(sc, grid, chunk_size=32, progress=False)           # 2 chunks
    assert n.programs == 2 and n.executables >= 2


def test_nan_variant_is_flagged_and_chunk_goes_on(short_scenario):
    sc = short_scenario
    # a NaN rest state cannot be requested through validated params, so poison the batch directly
    grid = {"butt_mass": np.linspace(0.0, 7.0, 32)}
    batch, n = mjxleg.sweeps.chunks.grid_to_params(sc, grid)
    damping = np.full(32, 250.0)
    damping[5] = np.nan
    batch = batch.replace(lig_damping=damping)
    metrics, _ = rollout.compiled_rollout(sc)(batch)
    df = mjxleg.sweeps.results.rows(batch, metrics)
    assert df["status"].iloc[5].startswith("nan")
    assert (df["status"].drop(index=5) == "ok").all()


def test_resume_skips_finished_chunks(short_scenario, grid, tmp_path):
    sc = short_scenario
    g = grid.iloc[:40]
    full = mjxleg.sweep(sc, g, chunk_size=32, out_dir=tmp_path, progress=False)
    chunks = sorted((tmp_path / "chunks").glob("chunk-*.parquet"))
    assert len(chunks) == 2
    chunks[1].unlink()                       # as if killed during the second chunk
    stamp = chunks[0].stat().st_mtime_ns
    again = mjxleg.sweep(sc, g, chunk_size=32, out_dir=tmp_path, progress=False)
    assert chunks[0].stat().st_mtime_ns == stamp        # finished chunk not rewritten
    pd.testing.assert_frame_equal(full, again)
    pd.testing.assert_frame_equal(mjxleg.load(tmp_path), again)
