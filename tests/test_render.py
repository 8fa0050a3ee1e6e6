"""mjxleg.viz.render and ``mjxleg render``: offscreen frames with mujoco.Renderer (MUJOCO_GL=egl headless).

Reference: the rendered pixels themselves.  A frame is "not blank" when at least 2 % and at most
60 % of its pixels are drawn geoms (segmentation), the limb's skin colour and the front-end's grey
both appear, and frames 5 ms apart differ (the limb moves at 11 m/s, about 20 px).  One short
rollout (the 5 ms smoke config, one pose per ms) is shared by every test.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from PIL import Image

from mjxleg import cli, studies
from mjxleg.errors import ParamError
from mjxleg.viz import render

SMOKE = str(Path(__file__).resolve().parents[1] / "studies" / "configs" / "smoke.toml")
W, H = 96, 144


@pytest.fixture(scope="module")
def traj():
    sc, plan, base = studies.plan_of(SMOKE)
    return render.trajectory(sc, base.replace(**{k: float(v) for k, v in plan.iloc[0].items()}))


@pytest.fixture(scope="module")
def imgs(traj):
    return render.frames(traj, (0.0, 5.0), width=W, height=H)


def _mask(img, rgb, tol=40):
    return np.all(np.abs(img.astype(int) - np.asarray(rgb)[None, None, :]) <= tol, axis=-1)


@pytest.mark.slow
def test_trajectory_records_poses(traj):
    sc = traj.scenario
    assert "qpos" in sc.record and "vehicle_x" in sc.record and "part_force" in sc.record  # config's channels kept
    assert sc.record_every * sc.timestep == pytest.approx(render.FRAME_INTERVAL)
    assert traj.qpos.shape == (len(traj.time_s), sc.model().mj.nq)
    np.testing.assert_allclose(np.diff(traj.time_s), render.FRAME_INTERVAL, rtol=1e-4)
    assert traj.row["status"] == "ok"


@pytest.mark.slow
def test_frames_not_blank(imgs):
    frames, actual = imgs
    assert len(frames) == 2
    np.testing.assert_allclose(actual, [0.0, 4.0], atol=1e-3)  # the recorded poses nearest 0 and 5 ms
    for img in frames:
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        drawn = ~np.all(img == render.BACKGROUND, axis=-1)
        assert 0.02 < drawn.mean() < 0.60, drawn.mean()
        skin = _mask(img, (220, 170, 140), tol=60)    # limb flesh (model rgba ~ 0.9 0.7 0.6)
        grey = _mask(img, (60, 60, 70), tol=45)       # front-end capsules (rgba 0.3 0.3 0.35)
        assert skin.sum() > 50 and grey.sum() > 20, (skin.sum(), grey.sum())
    diff = np.abs(frames[1].astype(int) - frames[0].astype(int)).sum(axis=-1) > 30
    assert diff.sum() > 100, diff.sum()  # the limb has moved towards the front-end


def test_frontend_follows_params():
    """The drawn bumper/BLE/LBS are moved to the variant's Params heights and set-backs (a copy)."""
    import copy

    from mjxleg import Scenario, default_params

    lm = Scenario().model()
    p = default_params().replace(bumper_height=0.40, ble_height=0.80, ble_setback=0.20)
    mj = copy.deepcopy(lm.mj)
    render._dress(mj, lm, p, ground=False)

    def gid(n):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, n)

    assert mj.geom_pos[gid("bumper"), 2] == pytest.approx(0.40)
    assert mj.geom_pos[gid("ble"), 2] == pytest.approx(0.80)
    assert mj.geom_pos[gid("ble"), 0] == pytest.approx(-0.20 - lm.frontend_radius[1])
    assert mj.geom_rgba[gid("ground"), 3] == 0.0
    assert lm.mj.geom_pos[gid("bumper"), 2] != pytest.approx(0.40)  # the shared, cached model is untouched


@pytest.mark.slow
def test_strip_and_gif(traj, tmp_path):
    png = render.strip(traj, tmp_path / "s.png", (0.0, 2.0, 4.0), width=W, height=H)
    im = np.asarray(Image.open(png).convert("RGB"))
    assert im.shape[1] >= 3 * W  # three frames side by side at about their native size
    gif = render.animation(traj, tmp_path / "a.gif", width=W, height=H)
    with Image.open(gif) as g:
        assert g.n_frames == len(traj.time_s)


@pytest.mark.slow
def test_cli_render(tmp_path, capsys):
    rc = cli.main(["render", SMOKE, "--variant", "0", "--out", str(tmp_path), "--times", "0,5", "--no-gif"])
    assert rc == 0
    assert (tmp_path / "strip.png").stat().st_size > 5000 and not (tmp_path / "impact.gif").exists()
    assert "variant 0" in capsys.readouterr().err


@pytest.mark.parametrize("args, needle", [
    (["nope"], "unknown study or config 'nope'"),
    ([SMOKE, "--variant", "12"], "variant must be an integer in [0, 11]"),
    ([SMOKE, "--times", "0,a"], "--times must be comma-separated"),
    ([SMOKE, "--times", "900"], "times_ms: none of [900.0] ms lies within the duration 5 ms"),
    ([SMOKE, "--size", "320"], "--size must be WIDTHxHEIGHT"),
    ([SMOKE, "--size", "8x8"], "width must be an integer in [16,"),
])
def test_cli_render_errors(tmp_path, capsys, args, needle):
    assert cli.main(["render", *args, "--out", str(tmp_path)]) == 2
    assert needle in capsys.readouterr().err


@pytest.mark.slow
def test_bad_frame_arguments(traj):
    with pytest.raises(ParamError, match=r"times_ms must be .* within \[0, 5\] ms"):
        render.frames(traj, (-1.0,))
    with pytest.raises(ParamError, match=r"width must be an integer in \[16, 1280\] px"):
        render.frames(traj, (0.0,), width=5000)
    with pytest.raises(ParamError, match="frame_interval must be in"):
        render.trajectory(traj.scenario, frame_interval=1.0)


@pytest.mark.slow
def test_bad_gl_backend(monkeypatch, traj):
    monkeypatch.setenv("MUJOCO_GL", "dx12")
    with pytest.raises(ParamError, match="MUJOCO_GL must be one of egl, osmesa"):
        render.frames(traj, (0.0,), width=W, height=H)


def test_setup_render_probe(monkeypatch, capsys):
    """`mjxleg setup-render` (the README's set-up step): the probe opens a context with this machine's
    backend and reports a backend MuJoCo rejects; a failing probe is reported with the packages to
    install and fails the command only under --strict."""
    assert render.gl_available() == (True, "")
    ok, err = render.gl_available("nonsense")
    assert not ok and "MUJOCO_GL" in err
    monkeypatch.setattr(render, "gl_available", lambda backend=None: (False, "no context"))
    monkeypatch.setenv("MUJOCO_GL", "egl")
    logs = []
    assert render.setup_gl(install=False, log=logs.append) is False
    assert "unavailable with MUJOCO_GL=egl (no context)" in logs[0]
    assert "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri" in logs[0] and "libosmesa6" in logs[0]
    assert cli.main(["setup-render", "--no-install"]) == 0
    assert cli.main(["setup-render", "--no-install", "--strict"]) == 1
    assert "apt-get install" in capsys.readouterr().err
