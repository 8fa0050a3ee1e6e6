"""A sweep killed with SIGKILL in the middle of a chunk, then re-run, equals an uninterrupted sweep:
no variant lost or duplicated, finished chunks untouched, stale temporary files dropped."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mjxleg
from mjxleg import rollout
from mjxleg.sweeps import results, runner
from mjxleg.sweeps.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "studies" / "configs" / "smoke.toml"   # 12 variants, 3 chunks of 4, 5 ms, two channels recorded
N_VARIANTS, N_CHUNKS = 12, 3
START_TIMEOUT_S = 300      # a fresh process imports and compiles (about 40 s cold, ~10 s from the JAX cache)


WRITE_HOLD_S = 3.0         # the killed run holds each chunk this long between its temporary file and its rename

# The killed run: ``mjxleg sweep`` with the rename of each chunk file held back, so the kill lands mid-chunk.
# The hold is this test's own: it wraps the ``os`` the sweep store renames with, in the child process only.
SLOW_SWEEP = f"""
import os, sys, time
from mjxleg import cli
from mjxleg.sweeps import store

class _SlowRename:
    def __getattr__(self, name):
        return getattr(os, name)

    def replace(self, src, dst):
        if str(dst).endswith(".parquet") and os.path.basename(os.path.dirname(dst)) == "chunks":
            time.sleep({WRITE_HOLD_S})
        os.replace(src, dst)

store.os = _SlowRename()
sys.exit(cli.main(sys.argv[1:]))
"""


def sweep_cmd(out: Path, slow: bool = False) -> list[str]:
    head = [sys.executable, "-c", SLOW_SWEEP] if slow else [sys.executable, "-m", "mjxleg.cli"]
    return [*head, "sweep", str(CONFIG), "--out", str(out)]


@pytest.mark.slow
def test_sigkill_mid_chunk_then_resume_equals_uninterrupted(tmp_path, programs):
    killed = tmp_path / "killed"
    chunks = killed / "chunks"
    proc = subprocess.Popen(sweep_cmd(killed, slow=True), stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    try:
        deadline = time.time() + START_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                pytest.fail(f"the sweep ended before it could be killed: rc {proc.returncode}\n"
                            f"{proc.stderr.read().decode()[-3000:]}")
            if time.time() > deadline:
                pytest.fail("no chunk written in time")
            if (chunks / "chunk-00000.parquet").exists() and list(chunks.glob("chunk-00001.parquet.*.tmp")):
                break
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL

    # what a kill -9 leaves: one finished chunk, a half-made one, the lock of a dead process
    assert sorted(p.name for p in chunks.glob("chunk-*.parquet")) == ["chunk-00000.parquet"]
    assert list(chunks.glob("*.tmp"))
    assert (killed / ".lock").exists()
    partial = mjxleg.load(killed)
    assert partial["variant"].tolist() == [0, 1, 2, 3]
    # and a temporary file torn in the middle of a write, as a kill during to_parquet would leave
    (chunks / "chunk-00002.parquet.999999.tmp").write_bytes(b"PAR1\x00\x00torn")
    stamp = (chunks / "chunk-00000.parquet").stat().st_mtime_ns

    t0 = time.time()
    rerun = subprocess.run(sweep_cmd(killed), capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    resume_s = time.time() - t0
    assert (chunks / "chunk-00000.parquet").stat().st_mtime_ns == stamp    # the finished chunk is not rewritten
    assert not list(killed.rglob("*.tmp")) and not (killed / ".lock").exists()
    assert "done: 12 variants" in rerun.stderr

    # an uninterrupted run of the same config, in this process
    full_dir = tmp_path / "full"
    with programs() as n:
        full = runner.sweep_config(CONFIG, full_dir, progress=False)
    assert n.programs <= 1

    got = mjxleg.load(killed)
    assert got["variant"].tolist() == list(range(N_VARIANTS))           # none lost, none duplicated
    assert len(list(chunks.glob("chunk-*.parquet"))) == N_CHUNKS
    pd.testing.assert_frame_equal(got, mjxleg.load(full_dir))
    pd.testing.assert_frame_equal(got, full)
    assert (got["status"] == "ok").all()

    h_got, h_full = results.load_histories(killed), results.load_histories(full_dir)
    pd.testing.assert_frame_equal(h_got, h_full)
    assert set(h_got["channel"]) == {"part_force", "knee_shear"}
    assert sorted(h_got["variant"].unique()) == list(range(N_VARIANTS))
    nrec = 5                                                           # 50 steps, every 10th
    assert len(h_got) == N_VARIANTS * nrec * (3 + 1)                   # part_force has 3 components
    assert set(results.HISTORY_COLUMNS) == set(h_got.columns)
    assert not set(h_got.columns) & {"part_force", "knee_shear"} and "time_s" not in got.columns
    wide = results.load_history(killed, 7, "part_force")
    assert wide.shape == (nrec, 3) and np.all(np.isfinite(wide.to_numpy()))

    info = json.loads((killed / "run.json").read_text())
    assert info["sweep"]["n_variants"] == N_VARIANTS and info["sweep"]["chunk_size"] == 4
    assert info["config"]["file"] == str(CONFIG) and "smoke" in info["config"]["text"]
    for pkg in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "mjxleg"):
        assert info["started"]["versions"][pkg]
    assert "git_revision" in info["started"]
    assert len(info["resumes"]) == 1 and info["finished"]["status_counts"] == {"ok": N_VARIANTS}
    print(f"resume run (fresh process) took {resume_s:.0f} s")

    # resuming with a different plan is refused before anything runs
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.read_text().replace("butt_mass = [0.0, 2.0, 4.0]", "butt_mass = [0.0, 2.0, 5.0]"))
    with programs() as n:
        with pytest.raises(ConfigError, match="holds a different sweep"):
            runner.sweep_config(other, killed, progress=False)
        with pytest.raises(ConfigError, match=r"(chunk_size|batch_size) changed: there 4, now 6"):
            changed = mjxleg.sweeps.config.parse_config(CONFIG.read_text().replace("chunk_size = 4", "chunk_size = 6"))
            runner.sweep_config(changed, killed, progress=False)
    assert n.programs == 0
    pd.testing.assert_frame_equal(mjxleg.load(killed), got)            # and the directory is left as it was


def test_a_live_sweep_holds_its_directory(tmp_path, monkeypatch):
    """A second sweep into a directory that a live process is writing is refused before it runs."""
    import socket

    monkeypatch.setattr(rollout, "compiled_rollout", lambda *a, **k: pytest.fail("the sweep ran"))
    out = tmp_path / "busy"
    out.mkdir()
    lock = {"host": socket.gethostname(), "pid": os.getppid(), "since": "now"}   # a live process, not us
    (out / ".lock").write_text(json.dumps(lock))
    with pytest.raises(mjxleg.ParamError, match=f"being written by another sweep \\(pid {os.getppid()}"):
        runner.sweep_config(CONFIG, out, progress=False)
    assert json.loads((out / ".lock").read_text()) == lock                    # its lock is left alone
    assert not (out / "chunks").exists()
