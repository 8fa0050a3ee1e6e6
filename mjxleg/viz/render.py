"""Offscreen pictures of a simulated impact with ``mujoco.Renderer``.

The rollout records ``qpos`` (every body's pose) and ``vehicle_x`` (the bumper face); each frame
puts them into a MuJoCo C ``MjData`` of the same model, moves the front-end geoms to the variant's
``Params`` heights and set-backs, and renders it from a camera behind the pedestrian (looking
along +y: the vehicle comes from the left and travels in +x, as in the seeds' kinematics
figures).  The bones are drawn as their segments, so the bending at the seed-004 measuring
sections shows as kinks between segments.

Headless Linux needs an OpenGL backend without a display: ``MUJOCO_GL=egl`` (Mesa's EGL, which an
entry point's ``mjxleg.entry.setup_process()`` picks when no ``DISPLAY`` is present; Debian packages
``libegl1 libegl-mesa0 libgl1-mesa-dri``) or ``MUJOCO_GL=osmesa`` (``libosmesa6``).  The variable must be set before
MuJoCo's rendering module is first imported.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.build import FRONTEND_PARTS
from mjxleg.model.scenario import Scenario
from mjxleg.model.vocabulary import Setup
from mjxleg.sweeps import single

STRIP_TIMES_MS = (0.0, 10.0, 20.0, 30.0, 40.0, 50.0)  # the frame strip
FRAME_INTERVAL = 1e-3          # s between recorded poses (a 1000 frame/s film)
FRAME_WIDTH, FRAME_HEIGHT = 320, 480  # px: portrait, the limb is tall and narrow
GIF_FRAME_MS = 40              # ms of display per GIF frame (25 frame/s; slow motion ~40x)
GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")
# the camera: orthographic, behind the pedestrian, looking along +y, a little from above (degrees)
CAMERA_AZIMUTH = 90.0
CAMERA_ELEVATION = -1.5
CAMERA_MARGIN = 1.12           # the view spans this many times the scene (m)
BACKGROUND = (255, 255, 255)   # RGB where no geom is drawn


@dataclasses.dataclass
class Trajectory:
    """One simulated variant with its recorded poses (SI).

    Attributes:
      scenario: the scenario it ran (``record`` includes ``qpos`` and ``vehicle_x``).
      params: its ``Params``.
      time_s: ``(n,)`` record times.   qpos: ``(n, nq)``.   vehicle_x: ``(n,)`` bumper face position.
      row: its results row (pandas Series: parameters, metrics, ``status``).
      records: every recorded channel, as ``SimResult.records``.
    """

    scenario: Scenario
    params: P.Params
    time_s: np.ndarray
    qpos: np.ndarray
    vehicle_x: np.ndarray
    row: object
    records: dict

    def index_at(self, t_s: float) -> int:
        """The recorded frame nearest ``t_s``."""
        return int(np.argmin(np.abs(self.time_s - t_s)))


def trajectory(scenario: Scenario | None = None, params=None, *, frame_interval: float = FRAME_INTERVAL,
               **overrides) -> Trajectory:
    """Simulate one variant, recording its poses every ``frame_interval`` seconds.

    Args:
      scenario: the static structure (default ``Scenario()``); ``qpos`` and ``vehicle_x`` are added to
        its ``record`` and ``record_every`` is set from ``frame_interval``, so other channels come at
        the same times (one simulation gives the pictures and the time histories).
      params: a ``Params``, a mapping of overrides, or None (the defaults), as for ``simulate``.
      frame_interval: s between recorded poses (rounded to whole timesteps, at least one).
      **overrides: parameter overrides (SI), e.g. ``butt_mass=3.0``.
    """
    scenario = scenario or Scenario()
    if not (isinstance(frame_interval, (int, float)) and scenario.timestep <= frame_interval <= scenario.duration):
        raise ParamError(f"frame_interval must be in [timestep {scenario.timestep:g} s, duration "
                         f"{scenario.duration:g} s], got {frame_interval!r}")
    every = max(1, int(round(frame_interval / scenario.timestep)))
    record = tuple(dict.fromkeys((*scenario.record, "qpos", "vehicle_x")))
    sc = dataclasses.replace(scenario, record=record, record_every=every)
    p = single.params_from(sc, params, overrides)
    r = single.simulate(sc, p)
    return Trajectory(sc, p, np.asarray(r.records["time"], float), np.asarray(r.records["qpos"], float),
                      np.asarray(r.records["vehicle_x"], float), r.row, r.records)


def _check_gl() -> None:
    gl = os.environ.get("MUJOCO_GL", "").lower()
    if gl and gl not in GL_BACKENDS:
        raise ParamError(f"MUJOCO_GL must be one of {', '.join(GL_BACKENDS)} for rendering, got {gl!r}")


# Debian/Ubuntu packages for each headless backend (what `mjxleg setup-render` installs).
GL_PACKAGES = {"egl": ("libegl1", "libegl-mesa0", "libgl1-mesa-dri"), "osmesa": ("libosmesa6",)}
_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"


def gl_available(backend: str | None = None) -> tuple[bool, str]:
    """Whether an offscreen OpenGL context opens with ``MUJOCO_GL=backend`` (default: the current
    setting), probed in a child process (a failed backend cannot be swapped in this one).
    Returns (ok, the error's last line)."""
    import subprocess
    import sys

    env = dict(os.environ)
    if backend:
        env["MUJOCO_GL"] = backend
    r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True)
    lines = r.stderr.split("Exception ignored")[0].strip().splitlines()  # the cause, not __del__'s noise
    return r.returncode == 0, (lines or [""])[-1][:240]


def setup_gl(install: bool = True, log=print) -> bool:
    """Make offscreen rendering work: probe the backend, and on Debian/Ubuntu ``apt-get install`` its
    packages (``GL_PACKAGES``) when it fails.  Returns whether rendering works; never raises, since
    everything but rendering works without OpenGL."""
    import shutil
    import subprocess

    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    ok, err = gl_available(backend)
    if not ok and install and backend in GL_PACKAGES and shutil.which("apt-get"):
        sudo = [] if os.geteuid() == 0 or not shutil.which("sudo") else ["sudo"]
        cmd = [*sudo, "apt-get", "install", "-y", "-q", "--no-install-recommends", *GL_PACKAGES[backend]]
        log(f"mjxleg: installing {' '.join(GL_PACKAGES[backend])} for MUJOCO_GL={backend}")
        if subprocess.run(cmd, capture_output=True).returncode != 0:
            subprocess.run([*sudo, "apt-get", "update", "-q"], capture_output=True)
            subprocess.run(cmd, capture_output=True)
        ok, err = gl_available(backend)
    if ok:
        log(f"mjxleg: offscreen rendering works (MUJOCO_GL={backend})")
    else:
        other = "osmesa" if backend == "egl" else "egl"
        log(f"mjxleg: offscreen rendering unavailable with MUJOCO_GL={backend} ({err}); everything else works. "
            f"Debian/Ubuntu: apt-get install {' '.join(GL_PACKAGES.get(backend, GL_PACKAGES['egl']))}, "
            f"or MUJOCO_GL={other} with {' '.join(GL_PACKAGES[other])}")
    return ok


def check_frame_size(mj, width: int, height: int) -> None:
    """ParamError unless ``width`` and ``height`` are integers in [16, the model's offscreen buffer] px."""
    for name, v, hi in (("width", width, mj.vis.global_.offwidth), ("height", height, mj.vis.global_.offheight)):
        if not (isinstance(v, (int, np.integer)) and 16 <= v <= hi):
            raise ParamError(f"{name} must be an integer in [16, {hi}] px, got {v!r}")


def _renderer(mj, width: int, height: int):
    import mujoco

    _check_gl()
    check_frame_size(mj, width, height)
    try:
        return mujoco.Renderer(mj, height=int(height), width=int(width))
    except Exception as e:  # no OpenGL context: say how to get one
        raise RuntimeError(
            f"mujoco.Renderer could not create an OpenGL context ({type(e).__name__}: {e}). On a machine "
            "without a display set MUJOCO_GL=egl (Debian: apt-get install libegl1 libegl-mesa0 "
            "libgl1-mesa-dri) or MUJOCO_GL=osmesa (apt-get install libosmesa6) before starting Python."
        ) from e


def _dress(mj, lm, p: P.Params, ground: bool) -> None:
    """Move the drawn front-end geoms to the variant's heights and set-backs (they are Params leaves);
    hide the ground where the set-up has none (the isolated limb flies free); no shadows."""
    import mujoco

    def gid(name):
        return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name)

    val = {f: float(np.asarray(getattr(p, f))) for f in ("bumper_height", "ble_height", "lbs_height",
                                                          "ble_setback", "lbs_setback")}
    radius = dict(zip(FRONTEND_PARTS, (float(r) for r in lm.frontend_radius)))
    for part in FRONTEND_PARTS:
        g = gid(part)
        if g >= 0:
            sb = 0.0 if part == "bumper" else val[f"{part}_setback"]
            mj.geom_pos[g, 0] = -sb - radius[part]
            mj.geom_pos[g, 2] = val[f"{part}_height"]
    g = gid("ground")
    if g >= 0 and not ground:
        mj.geom_rgba[g, 3] = 0.0
    mj.light_castshadow[:] = 0
    g = gid("impactor")
    if g >= 0:
        mj.geom_pos[g, 2] = val["bumper_height"]
    g = gid("bonnet")
    if g >= 0:
        mj.geom_pos[g, 0] = -val["ble_setback"] - radius["ble"] - mj.geom_size[g, 0]
        mj.geom_pos[g, 2] = val["ble_height"] + radius["ble"] - mj.geom_size[g, 2]


def _camera(mj, d, traj: Trajectory, aspect: float):
    """An orthographic camera behind the pedestrian framing the body and front-end over the impact."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    xs, zs = [], [float(np.asarray(traj.params.ble_height)) + 0.1]
    for i in (0, len(traj.time_s) // 2, len(traj.time_s) - 1):
        d.qpos[:] = traj.qpos[i]
        mujoco.mj_kinematics(mj, d)
        xs.append(d.xpos[1:, 0])
        zs.append(float(d.xpos[1:, 2].max()) + 0.15)
    xs = np.concatenate(xs + [traj.vehicle_x[[0, -1]] - 0.2])
    top = max(zs)
    span = CAMERA_MARGIN * max(top + 0.06, (xs.max() - xs.min() + 0.3) / aspect)
    cam.lookat[:] = (0.5 * (xs.min() + xs.max()), 0.0, 0.5 * span - 0.06)  # the ground near the bottom edge
    cam.orthographic = 1
    mj.vis.global_.fovy = span  # an orthographic free camera: the vertical extent of the view (m)
    cam.distance = 3.0                          # beyond every drawn geom (the front-end is 0.8 m wide)
    cam.azimuth = CAMERA_AZIMUTH
    cam.elevation = CAMERA_ELEVATION
    return cam


def frames(traj: Trajectory, times_ms: Sequence[float] = STRIP_TIMES_MS, *, width: int = FRAME_WIDTH,
           height: int = FRAME_HEIGHT) -> tuple[list[np.ndarray], np.ndarray]:
    """RGB frames ``(height, width, 3)`` uint8 at the recorded times nearest ``times_ms``.

    Returns:
      (frames, the actual frame times in ms).
    """
    import mujoco

    times = np.atleast_1d(np.asarray(times_ms, float))
    t_max = 1e3 * traj.scenario.duration
    if times.size == 0 or np.any(~np.isfinite(times)) or times.min() < 0 or times.max() > t_max + 1e-9:
        raise ParamError(f"times_ms must be non-empty and within [0, {t_max:g}] ms (the duration), got "
                         f"{list(np.round(times, 3))}")
    lm = traj.scenario.model()
    mj = copy.deepcopy(lm.mj)  # the built model is cached and shared: move the front-end on a copy
    _dress(mj, lm, traj.params, ground=traj.scenario.setup != Setup.ISOLATED)
    d = mujoco.MjData(mj)
    cam = _camera(mj, d, traj, width / height)
    out, actual = [], []
    with _renderer(mj, width, height) as r:
        for tm in times:
            i = traj.index_at(tm * 1e-3)
            d.qpos[:] = traj.qpos[i]
            d.mocap_pos[lm.vehicle_mocap] = (traj.vehicle_x[i], 0.0, 0.0)
            mujoco.mj_forward(mj, d)
            r.update_scene(d, camera=cam)
            img = np.array(r.render())
            r.enable_segmentation_rendering()  # geom ids: -1 where nothing is drawn
            empty = r.render()[..., 0] < 0
            r.disable_segmentation_rendering()
            img[empty] = BACKGROUND
            out.append(img)
            actual.append(1e3 * traj.time_s[i])
    return out, np.asarray(actual)


def _title(traj: Trajectory) -> str:
    sc, row = traj.scenario, traj.row
    bits = [f"{sc.anthropometry} {sc.setup}"]
    if sc.setup != Setup.KAJZER:
        bits.append(sc.frontend)
    bits.append(f"{3.6 * float(np.asarray(traj.params.speed)):.0f} km/h")
    if traj.scenario.model().buttock_body >= 0 and sc.setup != Setup.KAJZER:
        bits.append(f"buttock {float(np.asarray(traj.params.butt_mass)):g} kg")
    bits.append(f"bumper {1e3 * float(np.asarray(traj.params.bumper_height)):.0f} mm")
    status = str(row.get("status", "")) if row is not None else ""
    return ", ".join(bits) + (f" [{status}]" if status and status != "ok" else "")


def strip(traj: Trajectory, path, times_ms: Sequence[float] = STRIP_TIMES_MS, *, width: int = FRAME_WIDTH,
          height: int = FRAME_HEIGHT, title: str | None = None) -> Path:
    """A PNG strip of frames at ``times_ms``, viewed from behind, each labelled with its time."""
    from mjxleg.viz.plots import pyplot

    imgs, actual = frames(traj, times_ms, width=width, height=height)
    plt = pyplot()
    n = len(imgs)
    dpi = 110  # each frame at about its native pixel size
    head = 0.65  # inches above the frames for the title and the frame times
    fig, axes = plt.subplots(1, n, figsize=(max(1.05 * n * width / dpi, 4.0), height / dpi + head), squeeze=False)
    for ax, img, tm in zip(axes[0], imgs, actual):
        ax.imshow(img)
        ax.set_title(f"{tm:.1f} ms", fontsize=9)
        ax.set_axis_off()
    fig.suptitle(title or (_title(traj) + "; viewed from behind"), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.25 / (height / dpi + head)))
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def animation(traj: Trajectory, path, *, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT,
              frame_ms: int = GIF_FRAME_MS) -> Path:
    """A GIF of every recorded frame (Pillow), ``frame_ms`` of display per frame."""
    from PIL import Image

    imgs, _ = frames(traj, 1e3 * traj.time_s, width=width, height=height)
    pics = [Image.fromarray(im).convert("P", palette=Image.ADAPTIVE, colors=128) for im in imgs]
    path = Path(path)
    pics[0].save(path, save_all=True, append_images=pics[1:], duration=int(frame_ms), loop=0, optimize=True)
    return path
