"""The EEVC WG17 lower legform impactor, free-flying at 40 km/h into a three-part front-end.

The legform (EEVC WG17 report 1998/2002; values and sources in ``mjxleg.constants``, ``LEGFORM_*``):

* two rigid segments, femur (8.6 kg) and tibia (4.8 kg, the foot lumped in, no ankle), 13.4 kg in all,
  each a 35 mm radius tube under 31 mm of flesh (25 mm foam + 6 mm neoprene), so a capsule of 66 mm
  outer radius for the contact;
* a knee of two degrees of freedom at the knee centre: ``knee_shear``, a slide along +x (the impact
  direction), and ``knee_bending``, a hinge about +y (the anterior axis), each with an odd, piecewise-linear
  elastic characteristic (force-displacement, moment-angle) and a viscous damper;
* no ground contact and no gravity: the legform flies freely (EEVC's free-flight test).  Over the 20-30 ms
  of an impact gravity would move the whole legform ~3 mm down and changes nothing at the knee, so the
  model leaves it out.

World frame as ``mjxleg.model.build``: z up, ground at z = 0, the vehicle travels in +x.  As in the repository's
isolated set-up (``rollout.initial_carry``) the front-end stands still and the legform moves at
``-speed`` along x towards it, its flesh ``constants.INITIAL_GAP`` from the nearest front-end part at
t = 0.  The front-end is ``rollout``'s: bumper, BLE and lower bumper stiffener, horizontal cylinders
along y whose heights, set-backs and curves come from a ``Params`` (``params.default_params(frontend)``).
Each part's characteristic acts in series with the legform flesh (``forces.series_curve``), with the
front-end's hysteresis, damping and friction as in ``loads.custom_forces``; the flesh is thus the
contact characteristic of the study brief.

EEVC measures, as this module defines them (``peak_*`` are peaks of the magnitude over the run):

* knee shearing displacement: the relative displacement of femur and tibia at the knee centre, along the
  femur's x axis (the ``knee_shear`` coordinate; + when the tibia moves in +x);
* knee bending angle: the rotation of the tibia relative to the femur about y (``knee_bending``; + in
  valgus, as ``metrics.knee_shear_and_bending``);
* upper-tibia acceleration: of the tibia point ``LEGFORM_ACCEL_OFFSET`` (66 mm) below the knee centre on the
  non-impacted side (+x surface of the tube), along the tibia's x axis; a backward difference of the
  point's velocity, reported raw and CFC 180 filtered (``metrics.cfc_filter``, ``constants.ACCEL_CFC``).
  The EEVC pass flag uses the filtered value.

Usage::

    >>> from mjxleg.rigs import legform
    >>> df = legform.simulate("shape1", [0.479, 0.519], duration=0.02)   # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import functools
import types
from typing import TYPE_CHECKING, Any, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pandas as pd

from mjxleg import constants as C
from mjxleg.constants import FrontendName
from mjxleg.errors import ParamError, check_range
from mjxleg.injury import criteria
from mjxleg.injury import metrics as M
from mjxleg.model import params as P
from mjxleg.physics import forces as F
from mjxleg.physics.loads import Kin, accumulate_wrenches, attached_points, frontend_geometry, kin_from_mjx
from mjxleg.rollout import loop, reference
from mjxleg.rollout.engine import import_mjx
from mjxleg.rollout.step import mjx_step

if TYPE_CHECKING:
    from mujoco import mjx

FEMUR_LENGTH = float(C.LEGFORM_FEMUR_LENGTH)
TIBIA_LENGTH = float(C.LEGFORM_TIBIA_LENGTH)
OUTER_RADIUS = float(C.LEGFORM_BONE_RADIUS) + float(C.LEGFORM_FOAM_THICKNESS) + float(C.LEGFORM_SKIN_THICKNESS)
KNEE_HEIGHT = TIBIA_LENGTH + float(C.LEGFORM_GROUND_CLEARANCE)  # m above the ground, 0.519 m
BENDING_CURVE = np.array([[float(c) for c in C.LEGFORM_KNEE_BENDING_ANGLE],
                          [float(c) for c in C.LEGFORM_KNEE_BENDING_MOMENT]])   # rad -> N m
SHEAR_CURVE = np.array([[float(c) for c in C.LEGFORM_KNEE_SHEAR_DISP],
                        [float(c) for c in C.LEGFORM_KNEE_SHEAR_FORCE]])        # m -> N
FLESH_CURVE = np.array([[float(c) for c in C.LEGFORM_FLESH_PEN],
                        [float(c) for c in C.LEGFORM_FLESH_FORCE]])             # m -> N
PARTS = ("bumper", "ble", "lbs")

# Allowed ranges of the legform's own inputs: name -> (low, high, unit).
DURATION_RANGE = (1e-4, 0.2, "s")
TIMESTEP_RANGE = (1e-6, 5e-4, "s")
KNEE_HEIGHT_RANGE = (TIBIA_LENGTH, 1.5, "m")   # the legform's bottom at or above the ground
BUMPER_HEIGHT_LOW = 0.05                       # m, params.RANGES; high: the top of the legform


@dataclasses.dataclass(frozen=True, eq=False)
class Legform:
    """The compiled legform: MuJoCo model and the static indices and geometry the force laws read."""

    mj: mujoco.MjModel
    femur_body: int
    tibia_body: int
    shear_dof: int
    bend_dof: int
    shear_qadr: int
    bend_qadr: int
    contact_body: np.ndarray   # (2,) femur, tibia
    contact_a: np.ndarray      # (2, 3) segment ends in the body frames
    contact_b: np.ndarray
    contact_radius: np.ndarray  # (2,) outer (flesh) radius
    accel_local: np.ndarray    # (3,) accelerometer in the tibia frame

    @property
    def timestep(self) -> float:
        return float(self.mj.opt.timestep)


def _xml(timestep: float, free: bool = True) -> str:
    fm, tm = float(C.LEGFORM_FEMUR_MASS), float(C.LEGFORM_TIBIA_MASS)
    fi, ti = float(C.LEGFORM_FEMUR_INERTIA), float(C.LEGFORM_TIBIA_INERTIA)
    ra = float(C.LEGFORM_AXIAL_RADIUS)
    fa, ta = 0.5 * fm * ra**2, 0.5 * tm * ra**2
    r = OUTER_RADIUS
    return f"""<mujoco model="eevc_wg17_legform">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep:.6g}" gravity="0 0 0" integrator="Euler">
    <flag contact="disable" constraint="disable" eulerdamp="disable"/>
  </option>
  <worldbody>
    <body name="femur" pos="0 0 {KNEE_HEIGHT:.6g}">
      {'<freejoint name="root"/>' if free else ''}
      <inertial pos="0 0 {float(C.LEGFORM_FEMUR_COG):.6g}" mass="{fm:.6g}" diaginertia="{fi:.6g} {fi:.6g} {fa:.6g}"/>
      <geom name="femur" type="capsule" fromto="0 0 {r:.6g} 0 0 {FEMUR_LENGTH - r:.6g}" size="{r:.6g}"
            mass="0" rgba="0.8 0.8 0.2 1"/>
      <body name="tibia" pos="0 0 0">
        <joint name="knee_shear" type="slide" axis="1 0 0"/>
        <joint name="knee_bending" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 {-float(C.LEGFORM_TIBIA_COG):.6g}" mass="{tm:.6g}" diaginertia="{ti:.6g} {ti:.6g} {ta:.6g}"/>
        <geom name="tibia" type="capsule" fromto="0 0 {-r:.6g} 0 0 {-(TIBIA_LENGTH - r):.6g}" size="{r:.6g}"
              mass="0" rgba="0.2 0.6 0.8 1"/>
        <site name="accelerometer" pos="{float(C.LEGFORM_BONE_RADIUS):.6g} 0 {-float(C.LEGFORM_ACCEL_OFFSET):.6g}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@functools.lru_cache(maxsize=8)
def build(timestep: float = 1e-4, free: bool = True) -> Legform:
    """Compile the legform MJCF (knee centre at ``KNEE_HEIGHT``; ``simulate`` places it at run time).

    Args:
      timestep: integrator step (s).
      free: the femur on a free joint (the impact); False clamps the femur to the world (the static
        knee certification set-up of ``tests/test_legform.py``).

    Returns:
      A ``Legform``.
    """
    mj = mujoco.MjModel.from_xml_string(_xml(timestep, free))
    fb, tb = mj.body("femur").id, mj.body("tibia").id
    js, jb = mj.joint("knee_shear").id, mj.joint("knee_bending").id
    # contact segments: femur from the knee centre up, tibia from the knee centre down (the capsule
    # geoms are for rendering; the contact is the segment swept by the flesh radius)
    a = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.0, 0.0, FEMUR_LENGTH], [0.0, 0.0, -TIBIA_LENGTH]])
    return Legform(mj=mj, femur_body=fb, tibia_body=tb,
                   shear_dof=int(mj.jnt_dofadr[js]), bend_dof=int(mj.jnt_dofadr[jb]),
                   shear_qadr=int(mj.jnt_qposadr[js]), bend_qadr=int(mj.jnt_qposadr[jb]),
                   contact_body=np.array([fb, tb]), contact_a=a, contact_b=b,
                   contact_radius=np.full(2, OUTER_RADIUS),
                   accel_local=np.array(mj.site("accelerometer").pos, dtype=float))


def _odd(x, curve):
    """``sign(x) f(|x|)`` of a piecewise-linear curve through the origin (linear beyond its last point)."""
    xs, ys = jnp.asarray(curve[0], x.dtype), jnp.asarray(curve[1], x.dtype)
    return jnp.sign(x) * F.piecewise_linear(jnp.abs(x), xs, ys)


def knee_loads(shear, bending, shear_rate, bending_rate, *,
               shear_damping=float(C.LEGFORM_KNEE_SHEAR_DAMPING),
               bending_damping=float(C.LEGFORM_KNEE_BENDING_DAMPING)):
    """Knee restoring force (N) and moment (N m) on the tibia, in the joint coordinates.

    ``f = -sign(s) F(|s|) - c_s ds/dt`` and ``m = -sign(b) M(|b|) - c_b db/dt`` with the certification-like
    characteristics ``SHEAR_CURVE`` (``F``) and ``BENDING_CURVE`` (``M``) of ``constants.LEGFORM_KNEE_*``.
    """
    f = -_odd(shear, SHEAR_CURVE) - shear_damping * shear_rate
    m = -_odd(bending, BENDING_CURVE) - bending_damping * bending_rate
    return f, m


def knee_qfrc(lf: Legform, qpos, qvel, **damping):
    """``qfrc_applied`` (nv,) of the knee elements alone (keyword ``shear_damping``/``bending_damping``)."""
    f, m = knee_loads(qpos[lf.shear_qadr], qpos[lf.bend_qadr], qvel[lf.shear_dof], qvel[lf.bend_dof], **damping)
    return jnp.zeros(lf.mj.nv, jnp.asarray(qpos).dtype).at[lf.shear_dof].set(f).at[lf.bend_dof].set(m)


def contact_curves(p: P.Params):
    """The three front-end characteristics (stiffness-scaled) in series with the flesh, (3, 2, n)."""
    _, _, curves, scale = frontend_geometry(types.SimpleNamespace(frontend_radius=jnp.zeros(3)), p, 0.0)
    flesh = jnp.asarray(FLESH_CURVE, curves.dtype)
    return jax.vmap(lambda cv, s: F.series_curve(jnp.stack([cv[0], cv[1] * s]), flesh))(curves, scale)


def _contact(lf: Legform, k: Kin, p: P.Params, veh_x, fe_radius):
    """Penetration (3, 2) of each front-end part into each legform segment, with contact data.

    ``forces.part_penetration``: the part's cylinder in front of its axis, a slab behind it (the cylinder
    alone let the rigid 13.4 kg legform pass through the Shape-1 bumper at 40 km/h; the force vanished at
    116 mm).  Returns (pen, points, normals (3, 2, 2)).
    """
    a, _ = attached_points(lf, k, lf.contact_body, lf.contact_a)
    b, _ = attached_points(lf, k, lf.contact_body, lf.contact_b)
    centre, fe_r, _, _ = frontend_geometry(types.SimpleNamespace(frontend_radius=fe_radius), p, veh_x)
    t, q, sep = jax.vmap(lambda c: jax.vmap(F.closest_point_xz, in_axes=(0, 0, None))(a, b, c))(centre)
    pen, normal = F.part_penetration(sep, jnp.asarray(lf.contact_radius)[None, :] + fe_r[:, None])
    return pen, q, normal


def custom_forces(lf: Legform, p: P.Params, k: Kin, pen_max, veh_x, fe_radius, curves):
    """All custom forces at one instant: the knee elements and the front-end contact.

    Femur and tibia segments meet at the knee centre, so a part near the knee would touch both; each
    part's force follows its larger penetration (the closest point of the femur-tibia polyline) and is shared
    between the segments with the weights ``sigmoid(+-(pen_femur - pen_tibia) / LEGFORM_CONTACT_BLEND)``.

    Args:
      lf: the legform.  p: unbatched params.  k: kinematics.  pen_max: (3,) running peak penetration of
      each part.  veh_x: front-end position (m).  fe_radius: (3,) part radii.  curves: ``contact_curves(p)``.

    Returns:
      (qfrc_applied (nv,), xfrc_applied (nbody, 6), aux dict: ``pen`` (3,), ``pen_max`` (3,), ``part_force`` (3,)).
    """
    dtype = jnp.asarray(k.qpos).dtype
    qfrc = knee_qfrc(lf, k.qpos, k.qvel)
    pen2, q, n2 = _contact(lf, k, p, veh_x, fe_radius)
    wf = jax.nn.sigmoid((pen2[:, 0] - pen2[:, 1]) / float(C.LEGFORM_CONTACT_BLEND))
    win = jnp.stack([wf, 1.0 - wf], -1).astype(dtype)  # (3, 2) share of each part's force on femur, tibia
    pen = jnp.max(pen2, axis=1)
    seg_body = np.broadcast_to(lf.contact_body, (3, 2))
    R = k.xmat[seg_body]
    local = jnp.einsum("...ji,...j->...i", R, q - k.xpos[seg_body])
    _, vq = attached_points(lf, k, seg_body, local)
    n3 = jnp.stack([n2[..., 0], jnp.zeros_like(n2[..., 0]), n2[..., 1]], -1)
    pen_rate = -jnp.sum(vq * n3, -1)                                   # the front-end stands still
    pen_max_new = jnp.maximum(pen_max, pen)
    f_el = jax.vmap(lambda pe, pm, cv: F.hysteresis_force(pe, pm, cv[0], cv[1], p.frontend_elastic_fraction))(
        pen, pen_max_new, curves)
    fn = F.frontend_normal_force(f_el[:, None], pen2, pen_rate, p.frontend_damping,
                                 float(C.FRONTEND_DAMPING_RAMP)) * win
    vt = vq - jnp.sum(vq * n3, -1, keepdims=True) * n3
    ft = F.regularized_friction(vt, fn, p.car_friction, float(C.FRICTION_VEL_EPS))
    f_leg = fn[..., None] * n3 + ft
    xfrc = accumulate_wrenches(lf.mj.nbody, k, seg_body.reshape(-1), q.reshape(-1, 3), f_leg.reshape(-1, 3))
    aux = dict(pen=pen, pen_max=pen_max_new, part_force=F.safe_norm(jnp.sum(f_leg, axis=1)))
    return qfrc, xfrc, aux


class Carry(NamedTuple):
    """The legform's state between steps."""

    d: Any
    pen_max: Any      # (3,) running peak penetration of each front-end part (m)
    prev_v: Any       # (3,) accelerometer velocity at the previous step (m/s)
    peaks: Any        # dict
    accel_hist: Any   # (nstep,) upper-tibia acceleration (m/s^2), for the CFC-filtered peak
    step_i: Any
    veh_x: Any        # front-end position (m), constant: the front-end stands still


def accelerometer(lf: Legform, k: Kin):
    """World velocity (3,) of the accelerometer and the tibia's x axis (3,) (its sensitive axis)."""
    _, v = attached_points(lf, k, lf.tibia_body, jnp.asarray(lf.accel_local, k.xpos.dtype))
    return v, k.xmat[lf.tibia_body][:, 0]


def initial_state(lf: Legform, m: mjx.Model, p: P.Params, knee_height, fe_radius, nstep: int) -> Carry:
    """t = 0: the legform upright, knee centre at ``knee_height``, moving at ``-p.speed`` in x, its flesh
    ``INITIAL_GAP`` from the nearest front-end part (the front-end at ``Carry.veh_x``)."""
    mjx = import_mjx()
    d = mjx.make_data(m)
    dtype = d.qpos.dtype
    d = d.replace(qpos=d.qpos.at[2].set(jnp.asarray(knee_height, dtype)), qvel=d.qvel.at[0].set(-p.speed))
    d = mjx.fwd_position(m, d)
    d = mjx.fwd_velocity(m, d)
    k = kin_from_mjx(d)
    pen0, *_ = _contact(lf, k, p, jnp.asarray(0.0, dtype), fe_radius)
    veh_x0 = -(jnp.max(pen0) + float(C.INITIAL_GAP))
    v0, _ = accelerometer(lf, k)
    z = jnp.zeros((), dtype)
    peaks = dict(shear=z, bending=z, accel=z, force=jnp.zeros(3, dtype), pen=jnp.full(3, -jnp.inf, dtype))
    return Carry(d, jnp.zeros(3, dtype), v0, peaks, jnp.zeros(nstep, dtype), jnp.zeros((), jnp.int32), veh_x0)


def physics_step(lf: Legform, m: mjx.Model, p: P.Params, d, pen_max, veh_x, fe_radius, curves):
    """One Euler step with the custom forces (``rollout.step.mjx_step``): (d_new, aux, kin_at_t)."""
    return mjx_step(m, d, lambda k: custom_forces(lf, p, k, pen_max, veh_x, fe_radius, curves))


def make_step(lf: Legform, m: mjx.Model, p: P.Params, fe_radius, curves, record: bool = False):
    """One step ``carry -> (carry, record)`` of one variant: the physics and the EEVC peaks; ``record`` (at the
    start of the step: ``time``, ``qpos``, ``shear``, ``bending``, ``accel``, ``part_force``) or None."""
    dt = lf.timestep

    def step(c: Carry, _):
        d, aux, k = physics_step(lf, m, p, c.d, c.pen_max, c.veh_x, fe_radius, curves)
        v, axis = accelerometer(lf, k)
        acc = jnp.dot(M.acceleration(v, c.prev_v, dt), axis)
        shear, bend = k.qpos[lf.shear_qadr], k.qpos[lf.bend_qadr]
        pk = c.peaks
        peaks = dict(shear=M.update_peak(pk["shear"], shear), bending=M.update_peak(pk["bending"], bend),
                     accel=M.update_peak(pk["accel"], acc), force=jnp.maximum(pk["force"], aux["part_force"]),
                     pen=jnp.maximum(pk["pen"], aux["pen"]))
        hist = jax.lax.dynamic_update_index_in_dim(c.accel_hist, acc, c.step_i, 0)
        rec = (dict(time=c.d.time, qpos=k.qpos, shear=shear, bending=bend, accel=acc, part_force=aux["part_force"])
               if record else None)
        return Carry(d, aux["pen_max"], v, peaks, hist, c.step_i + 1, c.veh_x), rec

    return step


def finalize(c: Carry, dt: float) -> dict:
    """The EEVC peaks of one run from its final carry (SI; ``peak_accel`` CFC 180 filtered)."""
    pk = c.peaks
    return dict(peak_shear=pk["shear"], peak_bending=pk["bending"], peak_accel_raw=pk["accel"],
                peak_accel=jnp.max(jnp.abs(M.cfc_filter(c.accel_hist, C.ACCEL_CFC, dt))),
                peak_force=pk["force"], peak_pen=pk["pen"])


def rig(timestep: float, nstep: int, fe_radius: tuple, record: bool = False) -> loop.Rig:
    """The legform impact as a ``rollout.loop.Rig`` of ``(Params, knee_height)``, named ``"legform"``: the shared
    time loop, batching and compile run it.  ``fe_radius``: the three part radii (m).

    A batch runs as ``vmap`` of the one-variant ``scan`` (``batch_axis=None``), the form the legform's results
    were made with: the ``vmap`` inside the ``scan`` changes them in float32 rounding
    (docs/performance.md#measurements-behind-the-code)."""
    lf = build(timestep)
    m = import_mjx().put_model(lf.mj, impl="jax")
    r = np.asarray(fe_radius)

    def prepare(x):
        p, knee_height = x
        return p, knee_height, contact_curves(p)

    return loop.Rig(name="legform", prepare=prepare,
                    init=lambda ctx: initial_state(lf, m, ctx[0], ctx[1], jnp.asarray(r), nstep),
                    make_step=lambda ctx: make_step(lf, m, ctx[0], jnp.asarray(r), ctx[2], record),
                    finalize=lambda c: finalize(c, lf.timestep), nrec=nstep, record_every=1, batch_axis=None,
                    key=f"{timestep!r}\n{nstep}\n{tuple(fe_radius)!r}\n{record}\n{_xml(timestep)}")


@functools.lru_cache(maxsize=16)
def _program(timestep: float, nstep: int, fe_radius: tuple, record: bool = False):
    """The shared compile (``rollout.loop.compiled``) of ``rig``, kept per static structure: no recompiling
    between calls of the same timestep, steps, radii and batch size (Params leaves, heights, speeds traced)."""
    return loop.compiled(rig(timestep, nstep, fe_radius, record))


def _checked_1d(name: str, value, lo: float, hi: float, unit: str, low_open: bool = False) -> np.ndarray:
    return np.atleast_1d(check_range(name, value, lo, hi, unit, low_open=low_open, dtype=float))


def _batch(frontend: str, variants, speed) -> P.Params:
    if isinstance(variants, P.Params):
        pb = variants
        if np.ndim(pb.speed) == 0:
            pb = P.broadcast(pb, 1)
    else:
        base = P.default_params(frontend)
        heights = (np.atleast_1d(float(base.bumper_height)) if variants is None
                   else _checked_1d("bumper_height", variants, BUMPER_HEIGHT_LOW, 1.5, "m"))
        pb = P.broadcast(base, len(heights)).replace(bumper_height=heights)
    n = np.shape(pb.speed)[0]
    if speed is not None:
        lo, hi, unit, incl = P.RANGES["speed"]
        s = _checked_1d("speed", speed, lo, hi, unit, low_open=not incl)
        if s.size not in (1, n):
            raise ParamError(f"speed must be a scalar or have one value per variant ({n}), got {s.size}")
        pb = pb.replace(speed=np.broadcast_to(s, (n,)))
    return pb


def simulate(frontend: str = FrontendName.SHAPE1, variants: Sequence[float] | P.Params | None = None, *,
             speed=None, knee_height: float = KNEE_HEIGHT, duration: float = 0.025, timestep: float = 1e-4,
             histories: bool = False):
    """Batched EEVC WG17 legform-to-bumper impacts: one compiled rollout of ``rig`` over the variants (the
    shared ``rollout.loop``: the one-variant ``scan`` over time, ``vmap``-ed; a batch of one unbatched).

    Args:
      frontend: a front-end of ``constants.FRONTENDS`` (``"shape0"`` ... ``"shape3"``): the defaults and the
        part radii.
      variants: bumper heights (m, a sequence: one variant each, the other parts from ``frontend``), or a
        ``Params`` with a leading batch axis (or unbatched: one variant), or None (the front-end as it is).
      speed: impact speed (m/s), a scalar or one per variant; default ``Params.speed`` (40 km/h).
      knee_height: knee centre above the ground (m), default ``KNEE_HEIGHT`` (0.519 m).
      duration: simulated time (s).  timestep: integrator step (s).
      histories: also return the time histories (dict of ``(nbatch, nstep, ...)`` numpy arrays, at the start
        of each step: ``time``, ``qpos``, ``shear`` [m], ``bending`` [rad], ``accel`` [m/s^2, raw], ``part_force`` [N]).

    Returns:
      A DataFrame, one row per variant: ``bumper_height_m``, ``speed_kmh``, ``knee_height_m``,
      ``peak_shear_mm``, ``peak_bending_deg``, ``peak_tibia_accel_g`` (CFC 180), ``peak_tibia_accel_raw_g``,
      ``peak_{bumper,ble,lbs}_force_kN``, ``eevc_pass`` (``criteria.eevc_pass`` on the first three peaks;
      False where a run is not finite) and ``status`` (``"ok"`` or ``"non-finite"``).  With ``histories``,
      ``(df, histories)``.

    Raises:
      ParamError: an unknown front-end, or a bumper height, speed, knee height, duration, timestep or Params
        leaf that is not finite or out of its allowed range (the message names the field and the range).
    """
    if frontend not in C.FRONTENDS:
        raise ParamError(f"frontend must be one of {sorted(C.FRONTENDS)}, got {frontend!r}")
    dur = float(_checked_1d("duration", duration, *DURATION_RANGE)[0])
    dt = float(_checked_1d("timestep", timestep, *TIMESTEP_RANGE)[0])
    kh = _checked_1d("knee_height", knee_height, *KNEE_HEIGHT_RANGE)
    if kh.size != 1:
        raise ParamError(f"knee_height must be a scalar, got {kh.size} values")
    kh = float(kh[0])
    pb = _batch(frontend, variants, speed)
    top = kh + FEMUR_LENGTH
    _checked_1d("bumper_height", pb.bumper_height, BUMPER_HEIGHT_LOW, top, "m (the top of the legform)")
    _checked_1d("lbs_height", pb.lbs_height, P.RANGES["lbs_height"][0], top, "m (the top of the legform)")
    P.validate(pb)
    n = int(np.shape(pb.speed)[0])
    nstep = max(int(round(dur / dt)), 1)
    fe = C.FRONTENDS[frontend]
    fn = _program(dt, nstep, (fe.bumper_radius, fe.ble_radius, fe.lbs_radius), histories)
    out, recs = fn((pb, jnp.full((n,), kh)))
    out = jax.tree_util.tree_map(np.asarray, out)
    shear, bend, acc = out["peak_shear"], out["peak_bending"], out["peak_accel"]
    finite = np.isfinite(shear) & np.isfinite(bend) & np.isfinite(acc)
    ok = np.zeros(n, bool)
    if np.any(finite):
        ok[finite] = np.asarray(criteria.eevc_pass(shear[finite], bend[finite], acc[finite]))
    g = float(C.G0)
    df = pd.DataFrame({
        "bumper_height_m": np.asarray(pb.bumper_height, float),
        "speed_kmh": np.asarray(pb.speed, float) * 3.6,
        "knee_height_m": np.full(n, kh),
        "peak_shear_mm": shear * 1e3,
        "peak_bending_deg": np.degrees(bend),
        "peak_tibia_accel_g": acc / g,
        "peak_tibia_accel_raw_g": out["peak_accel_raw"] / g,
        **{f"peak_{part}_force_kN": out["peak_force"][:, i] / 1e3 for i, part in enumerate(PARTS)},
        "eevc_pass": ok,
        "status": np.where(finite, "ok", "non-finite"),
    })
    if histories:
        return df, jax.tree_util.tree_map(np.asarray, recs)
    return df


def simulate_c(p: P.Params, *, frontend: str = FrontendName.SHAPE1, knee_height: float = KNEE_HEIGHT, nstep: int = 100,
               timestep: float = 1e-4):
    """The same impact in MuJoCo C (``rollout.reference.run_c``: ``mj_step1`` -> ``custom_forces`` fed from
    ``MjData`` -> ``mj_step2``, the order of ``physics_step``), one unbatched variant, for the MJX-against-C test.

    Returns:
      dict of ``qpos`` (nstep, nq) and ``qvel`` (nstep, nv) at the start of each step (as ``simulate``'s
      histories).
    """
    fe = C.FRONTENDS[frontend]
    r = (fe.bumper_radius, fe.ble_radius, fe.lbs_radius)
    rg = rig(float(timestep), 1, r)
    lf = build(float(timestep))
    x = (p, jnp.asarray(float(knee_height)))

    def forces(k, state):
        return custom_forces(lf, state["p"], k, state["pen_max"], state["veh_x"], jnp.asarray(r),
                             contact_curves(state["p"]))

    def advance(state, aux, t0):
        return dict(state, pen_max=aux["pen_max"])

    return reference.run_c(rg, x, lf.mj, mujoco.MjData(lf.mj),
                           lambda c: (c.d.qpos, c.d.qvel, dict(p=p, pen_max=c.pen_max, veh_x=c.veh_x)),
                           forces, advance, lambda d, aux: dict(qpos=d.qpos.copy(), qvel=d.qvel.copy()), nstep)


def total_mass(lf: Legform | None = None) -> float:
    """Total mass of the compiled legform (kg)."""
    lf = lf or build()
    return float(np.sum(lf.mj.body_mass))


__all__ = ["Legform", "build", "knee_loads", "knee_qfrc", "contact_curves", "custom_forces", "physics_step",
           "make_step", "finalize", "rig", "simulate", "simulate_c", "total_mass", "KNEE_HEIGHT", "BENDING_CURVE",
           "SHEAR_CURVE", "FLESH_CURVE"]
