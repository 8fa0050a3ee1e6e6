"""The same sweep on a dask LocalCluster (2 worker processes, 1 thread each) and in-process: equal
results; each worker compiles once; a variant forced to NaN is flagged on both paths and its chunk
goes on."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mjxleg
from mjxleg.model import params as P
from mjxleg.sweeps import distributed, results, runner
from mjxleg.sweeps.config import load_config

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "studies" / "configs" / "smoke.toml"   # 12 variants, 3 chunks of 4, 5 ms
RTOL = 1e-5
NAN_VARIANT = 5
NAN_TIMESTEP = 2e-4   # s: the step at which NAN_VARIANT's x10 bone diverges (measured), the others do not
# How the diverging variant is flagged: with rigid flesh it reached NaN within the 5 ms; with the wobbling flesh
# (the default since issue 34) the runner's velocity guard catches it first and flags it "exploded" (measured).
# Either flag is the runner's verdict on a run that diverged; what this module checks is that the row is
# flagged the same way locally and on dask and that the rest of its chunk goes on.
DIVERGED = ("nan", "exploded")


def assert_same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a.columns) == list(b.columns)
    assert a["variant"].tolist() == b["variant"].tolist() == list(range(len(a)))
    assert a["status"].tolist() == b["status"].tolist()
    for col in a.columns:
        if col != "status":
            np.testing.assert_allclose(a[col].to_numpy(dtype=float), b[col].to_numpy(dtype=float), rtol=RTOL,
                                       atol=1e-9, err_msg=col)


@pytest.mark.slow
def test_local_cluster_equals_in_process(tmp_path):
    cfg = load_config(CONFIG)
    # a plan with one valid variant that goes NaN: bone_stiffness_scale 10 (the top of its allowed range) is
    # unstable within the 5 ms at a 200 us step (stable at the default 100 us since issue 35 narrowed the range);
    # the other variants keep the base's value and stay ok at that step
    poisoned = cfg.plan.assign(bone_stiffness_scale=float(cfg.base_params().bone_stiffness_scale))
    poisoned.loc[NAN_VARIANT, "bone_stiffness_scale"] = P.RANGES["bone_stiffness_scale"][1]
    nan_sc = dataclasses.replace(cfg.scenario, timestep=NAN_TIMESTEP)
    kw = dict(chunk_size=cfg.chunk_size, base=cfg.base_params(), progress=False)

    local = runner.sweep_config(cfg, tmp_path / "local", progress=False)
    local_nan = runner.sweep(nan_sc, poisoned, out_dir=tmp_path / "local_nan", **kw)

    with distributed.client_for(workers=2) as client:
        nthreads = client.nthreads()
        assert len(nthreads) == 2 and set(nthreads.values()) == {1}
        remote = runner.sweep_config(cfg, tmp_path / "dask", client=client, progress=False)
        programs = distributed.worker_program_counts(client)   # before the poisoned sweep (another Scenario)
        remote_nan = runner.sweep(nan_sc, poisoned, out_dir=tmp_path / "dask_nan", client=client, **kw)
    # 3 chunks over 2 workers: each worker traced (compiled) the rollout at most once; a worker
    # that found the program in the trace cache (the in-process sweep above wrote it) loaded it
    assert all(p["traced"] + p["loaded"] <= 1 for p in programs.values()), programs
    assert sum(p["traced"] + p["loaded"] for p in programs.values()) >= 1, programs

    assert_same(local, remote)
    assert_same(mjxleg.load(tmp_path / "dask"), local)
    pd.testing.assert_frame_equal(results.load_histories(tmp_path / "dask"),
                                  results.load_histories(tmp_path / "local"), rtol=RTOL)
    assert results.run_info(tmp_path / "dask")["started"]["executor"].startswith("dask tcp://")

    assert_same(local_nan, remote_nan)
    for df in (local_nan, remote_nan, mjxleg.load(tmp_path / "dask_nan")):
        assert df["status"].iloc[NAN_VARIANT].startswith(DIVERGED), df["status"].iloc[NAN_VARIANT]
        assert (df["status"].drop(index=NAN_VARIANT) == "ok").all()      # the rest of its chunk went on
    ok = local_nan.drop(index=NAN_VARIANT).reset_index(drop=True)
    ref = runner.sweep(nan_sc, cfg.plan, **kw).drop(index=NAN_VARIANT).reset_index(drop=True)   # the same step
    assert_same(ok.assign(variant=range(len(ok))), ref.assign(variant=range(len(ref))))
