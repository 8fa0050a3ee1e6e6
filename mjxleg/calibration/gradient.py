"""Gradient calibration: fit a few ``Params`` leaves to reference injury metrics.

The flow under differentiation: ``Params`` -> rollout -> smooth metrics -> loss
against a reference -> forward-mode gradient (``jax.jacfwd``: few free parameters, any solver
iteration count) -> an ``optax`` update.  One parameter set can be fitted to several cases at once
(a batched ``params0`` and one reference row per case), and free parameters that are not Params fields
reach the model through a ``transform`` (for example scales that rebuild a curve leaf).  Several
starting points advance together in one compiled
step (``lax.map`` over the starts by default, ``vmap`` on request); the rupture masks are annealed
from wide to sharp; bounded parameters are optimised through a sigmoid reparametrisation, so every
iterate stays inside its bounds.

One update step is compiled once per structure (scenario, free names, number of starts, reference
metric names, smooth or hard peaks, loss, optimizer, batch mode, Gauss-Newton damping, leaf shapes)
and cached in this process: a second ``calibrate``
with the same structure but other starting values, bounds, reference values or base parameters
does not recompile (``CalibrationResult.compile_s`` is then 0).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pandas as pd

from mjxleg import rollout
from mjxleg.calibration.resolve import (
    BOUND_EPS,
    first_case_value,
    from_z,
    metric_keys,
    resolve_bounds,
    resolve_free,
    resolve_params0,
    resolve_references,
    resolve_starts,
    to_z,
)
from mjxleg.errors import ParamError
from mjxleg.model import params as P
from mjxleg.model.scenario import Scenario
from mjxleg.rollout import tracecache
from mjxleg.sweeps import results

LOSSES = ("mean_relerr", "mse_rel")
DEFAULT_LEARNING_RATE = 0.1       # adam step in logit units of the bounded parameters
DEFAULT_FINAL_LR_FRACTION = 0.05  # the default optimizer's step decays (cosine) to this fraction
DEFAULT_OPTIMIZER = optax.adam(DEFAULT_LEARNING_RATE)  # one object, so repeated calls share a compile
# Damped Gauss-Newton recipe: calibrate(..., loss="mse_rel", optimizer=GAUSS_NEWTON_OPTIMIZER,
# gauss_newton=GAUSS_NEWTON_DAMPING); the step is capped at 1 logit unit.
GAUSS_NEWTON_OPTIMIZER = optax.chain(optax.clip_by_global_norm(1.0), optax.sgd(1.0))
GAUSS_NEWTON_DAMPING = 1e-4  # x mean eigenvalue of G: well below the weak eigenvalue of a 2-parameter fit
DEFAULT_WIDE_DAMAGE_WIDTH = 0.02  # rupture-mask temperature at step 0 (as mjxleg.gradcheck)
ANNEAL_FRACTION = 0.75            # the temperature reaches its sharp value after this fraction of steps
BATCH_MODES = ("map", "vmap")    # how the starts share the compiled step (see calibrate)
_COMPILED: dict = {}  # structure key -> AOT-compiled update step
@dataclasses.dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate` (SI units).

    Attributes:
      params: ``params0`` with the fitted values of the best start and the sharp ``damage_width``.
      values: free name -> fitted value of the best start.
      loss: final loss of the best start (at the sharp temperature).
      loss_history: ``(steps,)`` loss of the best start before each update.
      grad_norm_history: ``(steps,)`` Euclidean norm of the best start's gradient in the optimised
        (logit) coordinates, before each update.
      free: the free parameter names, in the column order of the arrays below.
      bounds: free name -> (low, high) used by the reparametrisation.
      start_values: ``(nstart, nfree)`` starting values.
      final_values: ``(nstart, nfree)`` fitted values of every start: its best iterate at the sharp temperature.
      final_losses: ``(nstart,)`` loss of each start at its fitted values.
      best_start: index of the start with the lowest final loss.
      loss_history_all: ``(steps, nstart)``.
      grad_norm_history_all: ``(steps, nstart)``.
      values_history: ``(steps + 1, nstart, nfree)`` iterates, the last one the fitted values.
      damage_width_history: ``(steps,)`` rupture-mask temperature at each step.
      reference: the reference in SI units, keyed by ``rollout.finalize`` metric names (a list of such
        dicts, one per case, for a multi-case calibration).
      loss_metrics: reference name -> the metric the built-in losses compare (``soft_`` when it exists).
      metrics: ``loss_metrics`` name -> model value at the best fit (SI; ``(ncase,)`` when multi-case).
      n_simulations: rollouts spent: ``(steps + 1) * nstart``, each one forward pass carrying
        ``nfree`` forward-mode tangents (the gradient costs no further rollouts).
      compile_s: seconds spent compiling (0 when the step came from this process's cache).
      wall_s: total seconds, compile included.
    """

    params: P.Params
    values: dict
    loss: float
    loss_history: np.ndarray
    grad_norm_history: np.ndarray
    free: tuple
    bounds: dict
    start_values: np.ndarray
    final_values: np.ndarray
    final_losses: np.ndarray
    best_start: int
    loss_history_all: np.ndarray
    grad_norm_history_all: np.ndarray
    values_history: np.ndarray
    damage_width_history: np.ndarray
    reference: dict
    loss_metrics: dict
    metrics: dict
    n_simulations: int
    compile_s: float
    wall_s: float

    def per_start(self) -> pd.DataFrame:
        """One row per start: its starting and fitted values, final loss and whether it is the best."""
        data = {}
        for j, name in enumerate(self.free):
            data[f"{name}_start"] = self.start_values[:, j]
            data[f"{name}_fit"] = self.final_values[:, j]
        data["final_loss"] = self.final_losses
        data["best"] = np.arange(len(self.final_losses)) == self.best_start
        return pd.DataFrame(data)




# ----------------------------------------------------------------------------------------------
# Reparametrisation and losses
# ----------------------------------------------------------------------------------------------
def mean_relerr(m: jax.Array, r: jax.Array) -> jax.Array:
    """``mean_i |m_i - r_i| / |r_i|`` over the reference metrics."""
    return jnp.mean(jnp.abs(m - r) / jnp.abs(r))


def mse_rel(m: jax.Array, r: jax.Array) -> jax.Array:
    """``mean_i ((m_i - r_i) / r_i)^2``: smoother at the optimum than ``mean_relerr``."""
    return jnp.mean(((m - r) / r) ** 2)


_BUILTIN = {"mean_relerr": mean_relerr, "mse_rel": mse_rel}


def _loss_metric_names(known: tuple, ref_keys: tuple, smooth: bool) -> tuple:
    if not smooth:
        return ref_keys
    return tuple(k if k.startswith("soft_") or f"soft_{k}" not in known else f"soft_{k}" for k in ref_keys)


def _lr_factor(i: int, steps: int, default_opt: bool) -> float:
    if not default_opt or steps == 1:
        return 1.0
    c = 0.5 * (1.0 + math.cos(math.pi * i / (steps - 1)))
    return DEFAULT_FINAL_LR_FRACTION + (1.0 - DEFAULT_FINAL_LR_FRACTION) * c


def _widths(steps: int, wide: float, sharp: float) -> np.ndarray:
    n = max(1.0, ANNEAL_FRACTION * (steps - 1))
    frac = np.minimum(1.0, np.arange(steps) / n)
    return wide * (sharp / wide) ** frac


# ----------------------------------------------------------------------------------------------
# The compiled update step
# ----------------------------------------------------------------------------------------------
def _apply_free(base: P.Params, free: tuple, x, transform, width=None) -> P.Params:
    """``base`` (one case) with the free values ``x`` (SI, ``free`` order): the Params fields replaced, then
    ``transform(params, values)`` applied when given (``values``: every free name -> its value)."""
    values = {n: x[j] for j, n in enumerate(free)}
    direct = {n: v for n, v in values.items() if n in P.FIELDS}
    if width is not None:
        direct["damage_width"] = width
    p = dataclasses.replace(base, **direct)
    return p if transform is None else transform(p, values)


def _build_update(scenario: Scenario, free: tuple, nstart: int, ref_keys: tuple, names: tuple, loss, optimizer,
                  batch, gauss_newton, transform=None, multi=False):
    lm = scenario.model()
    m0 = rollout.base_model(lm, scenario)

    def run_case(x, b, width):
        return rollout.run_one(lm, scenario, m0, _apply_free(b, free, x, transform, width))[0]

    def loss_of_z(z, base, lo, hi, ref, width):
        x = lo + (hi - lo) * jax.nn.sigmoid(z)
        if multi:   # the cases one after another (lax.map: one batch level, see ``batch``)
            met = jax.lax.map(lambda b: run_case(x, b, width), base)
            mvec = jnp.stack([met[k] for k in names], -1).reshape(-1)  # case-major, as ``ref``
        else:
            met = run_case(x, base, width)
            mvec = jnp.stack([met[k] for k in names])
        if callable(loss):
            rk = ref.reshape(-1, len(ref_keys)).T if multi else ref
            val = loss(met, dict(zip(ref_keys, rk)))
        else:
            val = _BUILTIN[loss](mvec, ref)
        val = jnp.asarray(val, mvec.dtype).reshape(())
        return val, (val, mvec)

    def value_and_grad(z, base, lo, hi, ref, width):
        # jacfwd by hand: one forward pass, the tangents of all free parameters in one vmap.  A single
        # free parameter gets a second (zero) tangent: an all-size-1 batch stalls XLA:CPU (mjxleg.rollout.loop).
        basis = jnp.eye(max(len(free), 2), len(free), dtype=z.dtype)

        def along(t):
            f = lambda zz: loss_of_z(zz, base, lo, hi, ref, width)  # noqa: E731
            (_, (val, mvec)), (dval, (_, dm)) = jax.jvp(f, (z,), (t,))
            return dval, dm, val, mvec

        dval, dm, val, mvec = jax.vmap(along, out_axes=(0, 0, None, None))(basis)
        return val, dval[:len(free)], dm[:len(free)].T, mvec   # jm: (nmetric, nfree) d metric / d z

    def one(z, state, base, lo, hi, ref, width, lr_factor):
        val, g, jm, mvec = value_and_grad(z, base, lo, hi, ref, width)
        d = g
        if gauss_newton is not None:   # Levenberg-Marquardt direction in the metric of relative residuals
            jr = jm / jnp.abs(ref)[:, None]
            G = (2.0 / len(ref)) * jr.T @ jr
            eye = jnp.eye(len(free), dtype=G.dtype)
            d = jnp.linalg.solve(G + (gauss_newton * jnp.trace(G) / len(free) + 1e-12) * eye, g)
        upd, state = optimizer.update(d, state, z)
        z_new = optax.apply_updates(z, jax.tree_util.tree_map(lambda u: lr_factor * u, upd))
        return z_new, state, val, g, mvec, jm

    def update(z, state, base, lo, hi, ref, width, lr_factor):
        if nstart == 1:
            out = one(z[0], jax.tree_util.tree_map(lambda s: s[0], state), base, lo, hi, ref, width, lr_factor)
            return jax.tree_util.tree_map(lambda a: a[None], out)
        if batch == "vmap":
            return jax.vmap(one, in_axes=(0, 0, None, None, None, None, None, None))(
                z, state, base, lo, hi, ref, width, lr_factor)
        return jax.lax.map(lambda zs: one(*zs, base, lo, hi, ref, width, lr_factor), (z, state))

    return tracecache.jit(update)


def _compiled_update(key, args, builder):
    leaves, tree = jax.tree_util.tree_flatten(args)
    full = (key, tree, tracecache.signature(leaves))     # the one signature helper: tracecache's
    if full not in _COMPILED:
        t0 = time.perf_counter()
        _COMPILED[full] = builder().lower(*args).compile()
        return _COMPILED[full], time.perf_counter() - t0
    return _COMPILED[full], 0.0


def clear_cache() -> None:
    """Forget the compiled update steps of this process (the persistent JAX cache stays)."""
    _COMPILED.clear()


# ----------------------------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass
class _Problem:
    scenario: Scenario
    free: tuple
    bounds: dict
    params0: P.Params
    reference: dict
    ref_keys: tuple
    loss_names: tuple
    loss: Any
    optimizer: Any
    starts: np.ndarray
    batch: str
    gauss_newton: float | None
    smooth: bool
    transform: Callable | None = None
    references: list | None = None   # one SI reference dict per case (multi-case), else None

    @property
    def multi(self) -> bool:
        return self.references is not None

    def ref_array(self) -> np.ndarray:
        """The reference values in the order of the model's metric vector (case-major when multi-case)."""
        refs = self.references if self.multi else [self.reference]
        return np.array([[r[k] for k in self.ref_keys] for r in refs], float).reshape(-1)


def _problem(scenario, params0, free, loss, reference, metrics, bounds, starts, optimizer, batch,
             gauss_newton, smooth=True, transform=None) -> _Problem:
    if gauss_newton is not None and not (isinstance(gauss_newton, (int, float)) and gauss_newton >= 0):
        raise ParamError(f"gauss_newton must be None or a damping >= 0, got {gauss_newton!r}")
    if batch not in BATCH_MODES:
        raise ParamError(f"batch must be one of {BATCH_MODES}, got {batch!r}")
    if not isinstance(scenario, Scenario):
        raise ParamError(f"scenario must be a mjxleg.Scenario, got {type(scenario).__name__}")
    if transform is not None and not callable(transform):
        raise ParamError(f"transform must be None or a callable transform(params, values) -> Params, got {transform!r}")
    free = resolve_free(free, transform)
    if not (callable(loss) or loss in LOSSES):
        raise ParamError(f"loss must be one of {LOSSES} or a callable loss(metrics, reference) -> scalar, got {loss!r}")
    refs, multi = resolve_references(scenario, reference, metrics)
    p0 = resolve_params0(scenario, params0, len(refs) if multi else None)
    b = resolve_bounds(scenario, free, bounds)
    ref = refs[0]
    if not callable(loss):
        zero = [k for r in refs for k, v in r.items() if v == 0.0]
        if zero:
            raise ParamError(f"reference value of {zero[0]} is 0; the relative loss {loss!r} needs nonzero values")
    if optimizer is None:
        optimizer = DEFAULT_OPTIMIZER
    if not isinstance(optimizer, optax.GradientTransformation):
        raise ParamError(f"optimizer must be an optax.GradientTransformation, got {type(optimizer).__name__}")
    st = resolve_starts(starts, p0, free, b)
    keys = tuple(ref)
    names = _loss_metric_names(metric_keys(scenario), keys, bool(smooth))
    return _Problem(scenario, free, b, p0, ref, keys, names, loss, optimizer, st, batch,
                    None if gauss_newton is None else float(gauss_newton), bool(smooth), transform,
                    refs if multi else None)


def _setup(pr: _Problem):
    """(compiled update, compile seconds, initial z (nstart, nfree), opt state, shared args)."""
    lo = np.array([pr.bounds[n][0] for n in pr.free])
    hi = np.array([pr.bounds[n][1] for n in pr.free])
    span = hi - lo
    z0 = to_z(np.clip(pr.starts, lo + BOUND_EPS * span, hi - BOUND_EPS * span), lo, hi)
    dtype = jnp.asarray(pr.params0.butt_mass).dtype
    z0 = jnp.asarray(z0, dtype)
    state0 = jax.vmap(pr.optimizer.init)(z0)
    shared = (pr.params0, jnp.asarray(lo, dtype), jnp.asarray(hi, dtype), jnp.asarray(pr.ref_array(), dtype))
    key = (pr.scenario, pr.free, len(pr.starts), pr.ref_keys, pr.loss_names, pr.loss, pr.optimizer, pr.batch,
           pr.gauss_newton, pr.transform, pr.multi)
    args = (z0, state0, *shared, jnp.asarray(0.0, dtype), jnp.asarray(1.0, dtype))
    builder = functools.partial(_build_update, pr.scenario, pr.free, len(pr.starts), pr.ref_keys, pr.loss_names,
                                pr.loss, pr.optimizer, pr.batch, pr.gauss_newton, pr.transform, pr.multi)
    fn, compile_s = _compiled_update(key, args, builder)
    return fn, compile_s, z0, state0, shared, dtype


def fitted_params(params0: P.Params, values: Mapping[str, float], damage_width: float, transform=None,
                  multi: bool = False) -> P.Params:
    """``params0`` with the fitted ``values`` (free name -> SI value) and ``damage_width``, through
    ``transform`` when given; with ``multi`` every case of the batched ``params0`` (as :func:`calibrate`)."""
    free = tuple(values)
    x = jnp.asarray([values[n] for n in free], jnp.asarray(params0.butt_mass).dtype)
    one = functools.partial(_apply_free, free=free, x=x, transform=transform, width=damage_width)
    return jax.vmap(lambda b: one(b))(params0) if multi else one(params0)


class LossEval(NamedTuple):
    """What :func:`loss_and_grad` returns (SI)."""

    loss: np.ndarray      # (nstart,)
    grad: np.ndarray      # (nstart, nfree) d loss / d x, x the SI values of the free parameters
    grad_z: np.ndarray    # (nstart, nfree) d loss / d z, z the optimised logit coordinates
    metrics: dict         # loss metric name -> (nstart,) model values (``soft_`` where it exists)
    metrics_jac: np.ndarray  # (nstart, nmetric, nfree) d metric / d x, metrics in ``metrics`` order


def loss_and_grad(scenario: Scenario, params0=None, *, free: Sequence[str], reference, at, loss="mean_relerr",
                  metrics: Sequence[str] | None = None, bounds: Mapping | None = None,
                  damage_width: float | None = None, optimizer=None, batch: str = "map",
                  gauss_newton: float | None = None, smooth: bool = True, transform=None) -> LossEval:
    """The calibration loss, its gradient and the model metrics at given points, with the step
    :func:`calibrate` compiles.

    ``at`` plays the role of ``starts`` (an array ``(nstart, nfree)`` of SI values), so a call with
    the same structure as a calibration (scenario, free, number of points, reference metric names,
    loss, optimizer, batch, gauss_newton) reuses its compiled step, and vice versa.  ``metrics_jac``
    is the sensitivity of each reference metric to each free parameter: a cheap identifiability
    check before a calibration.  ``damage_width`` defaults to
    ``params0.damage_width`` (the sharp temperature).

    With several reference rows (multi-case, see :func:`calibrate`) ``metrics`` holds ``(nstart, ncase)``
    arrays and ``metrics_jac`` is ``(nstart, ncase, nmetric, nfree)``.

    Returns:
      A :class:`LossEval`; ``grad`` is the chain rule of ``grad_z`` through the reparametrisation.
    """
    pr = _problem(scenario, params0, free, loss, reference, metrics, bounds, at, optimizer, batch, gauss_newton,
                  smooth, transform)
    fn, _, z0, state0, shared, dtype = _setup(pr)
    width = first_case_value(pr.params0.damage_width) if damage_width is None else float(damage_width)
    _, _, val, gz, mvec, jm = fn(z0, state0, *shared, jnp.asarray(width, dtype), jnp.asarray(1.0, dtype))
    val, gz, z, mvec, jm = (np.asarray(a, float) for a in results.to_host((val, gz, z0, mvec, jm)))
    lo, hi = (np.array([pr.bounds[n][i] for n in pr.free]) for i in (0, 1))
    s = 1.0 / (1.0 + np.exp(-z))
    dxdz = (hi - lo) * s * (1.0 - s)
    jx = jm / dxdz[:, None, :]
    if pr.multi:
        nm = len(pr.loss_names)
        mvec = mvec.reshape(len(mvec), -1, nm)
        return LossEval(val, gz / dxdz, gz, {n: mvec[..., k] for k, n in enumerate(pr.loss_names)},
                        jx.reshape(len(jx), -1, nm, jx.shape[-1]))
    return LossEval(val, gz / dxdz, gz, {n: mvec[:, k] for k, n in enumerate(pr.loss_names)}, jx)


def calibrate(scenario: Scenario, params0=None, *, free: Sequence[str], reference,
              loss: str | Callable = "mean_relerr", steps: int = 50, optimizer=None, starts=None,
              bounds: Mapping | None = None, metrics: Sequence[str] | None = None,
              damage_width: tuple = (DEFAULT_WIDE_DAMAGE_WIDTH, None), gauss_newton: float | None = None,
              smooth: bool = True, batch: str = "map", verbose: bool = True,
              print_every: int | None = None, transform: Callable | None = None) -> CalibrationResult:
    r"""Fit free ``Params`` leaves to reference injury metrics by forward-mode gradient descent.

    Each free parameter :math:`x_j` with bounds :math:`[l_j, h_j]` is optimised in logit
    coordinates :math:`z_j`, so every iterate stays inside its bounds:

    .. math::

      x_j = l_j + (h_j - l_j)\,\sigma(z_j), \qquad
      \mathcal{L}(z) = \frac{1}{K}\sum_{k=1}^{K} \frac{|\tilde m_k(x(z)) - r_k|}{|r_k|}
      \quad(\texttt{"mean\_relerr"}),

    where :math:`r_k` are the reference metrics and :math:`\tilde m_k` the smooth (log-sum-exp)
    peaks of ``rollout.finalize`` (``soft_<key>``; the hard peak where no smooth one exists).
    ``"mse_rel"`` uses :math:`\frac1K\sum_k((\tilde m_k - r_k)/r_k)^2`.  The gradient
    :math:`\partial\mathcal L/\partial z` is one ``jax.jacfwd`` through the rollout (``nfree``
    tangents on one forward pass).  The rupture-mask temperature ``damage_width`` goes
    geometrically from its wide value at step 0 to its sharp value at
    ``ANNEAL_FRACTION * (steps - 1)`` and stays sharp after.  All starts advance together in
    one compiled step; each start keeps its best iterate at the sharp temperature (the last one
    can be worse on a rough loss), and the start with the lowest such loss is returned.  With the default optimizer
    (``optax.adam(DEFAULT_LEARNING_RATE)``) the step decays by a cosine to
    ``DEFAULT_FINAL_LR_FRACTION`` of its initial size; a user optimizer is applied as given.

    With ``gauss_newton=λ`` the optimizer receives, instead of the gradient :math:`g`, the
    Levenberg-Marquardt direction in the metric of the relative residuals,

    .. math::

      d = \left(G + \lambda\,\tfrac{\operatorname{tr} G}{n}\,I\right)^{-1} g, \qquad
      G = \tfrac{2}{K} J_r^\top J_r, \quad (J_r)_{kj} = \frac{\partial \tilde m_k / \partial z_j}{|r_k|},

    which the same forward pass gives for free (the tangents of the metrics).  For ``"mse_rel"``
    and ``optax.sgd(1.0)`` this is the damped Gauss-Newton step, which copes with correlated
    parameters (buttock mass and ligament stiffness both raise the femur moments) far better
    than adam on the plain gradient.

    Args:
      scenario: the static structure (e.g. an isolated limb, a short duration).
      params0: a ``Params``, a mapping of overrides of the defaults, or None; the fixed leaves,
        and the single start when ``starts`` is None or 1.  Its ``damage_width`` is the sharp
        (reporting) temperature.
      free: names of the scalar ``Params`` fields to fit (1-3 is the intended size).
      reference: ``{metric: value}`` (dict or pandas Series): SI ``rollout.finalize`` names
        (``"femur_mid_moment"`` N m, ``"amcl_elongation"`` m) or edge-unit columns of
        ``results.METRIC_COLUMNS`` (``"femur_mid_moment_Nm"``, ``"mcl_elongation_mm"``), e.g.
        a row of ``published.seed004_tables()[list(published.SEED004_METRICS)]``.  The smooth peak
        exceeds the hard one by at most ``T log(nstep)`` (``constants.SOFT_PEAK_TEMPERATURE``: about
        5 N m and 0.5 mm at 200 steps); for a synthetic reference give the model's own ``soft_<key>``
        values, for hard (published) peaks consider ``smooth=False``.
      loss: ``"mean_relerr"``, ``"mse_rel"`` or ``loss(metrics, reference) -> scalar`` where
        ``metrics`` is the full SI ``finalize`` dict (traced) and ``reference`` the SI reference.
      steps: number of optimizer updates (>= 1).
      optimizer: an ``optax.GradientTransformation`` on the logit coordinates (default adam).
        Pass the same object again to reuse the compiled step.
      starts: None or 1 (start at ``params0``), an int n (n starts spread over ``DEFAULT_SPREAD``
        logit units around ``params0``), or an array ``(nstart, nfree)`` of SI values.
      bounds: ``{name: (low, high)}`` inside ``params.RANGES`` (default: the RANGES limits).
      smooth: compare the smooth peaks ``soft_<key>`` (default) or the hard peaks ``<key>``
        (differentiable almost everywhere, unbiased against hard reference peaks).
      metrics: optional subset of the reference's keys to fit (the reference may then hold
        other columns, e.g. a full simulation row).
      damage_width: (wide, sharp) rupture-mask temperatures; sharp None = ``params0.damage_width``.
      gauss_newton: None (the optimizer gets the gradient) or the damping λ >= 0 of the
        Levenberg-Marquardt direction above; the recipe is ``loss="mse_rel"``,
        ``optimizer=GAUSS_NEWTON_OPTIMIZER``, ``gauss_newton=GAUSS_NEWTON_DAMPING``.
      batch: how the starts share the compiled step.  ``"map"`` (default): ``lax.map`` over the
        starts, each one forward pass with its ``nfree`` tangents batched.  ``"vmap"``: one
        ``vmap`` over the starts, much slower on XLA:CPU: with two batch levels XLA fuses the kinematic
        chain into loop fusions that recompute it per output element (docs/performance.md#measurements-behind-the-code).
      verbose: print a progress line every ``print_every`` steps (default ``steps // 10``).
      print_every: see ``verbose``.
      transform: None, or ``transform(params, values) -> Params``, traced in JAX, applied after the free
        Params fields are set; ``values`` maps every free name to its (traced) value.  With a transform,
        ``free`` may name parameters that are not Params fields (for example the force and deflection
        scales of a characteristic that the transform builds into a curve leaf); such a name needs
        ``bounds`` and an array of ``starts``.  Pass the same function object again to reuse the compile.

    Several cases (multi-case calibration): ``reference`` a DataFrame, or a list of dicts/Series, one row
    per case with the same metric names, and ``params0`` a Params batched over the cases (leading axis,
    e.g. ``params.stack``).  The free values are shared by all cases, the cases run one after another in
    each step, and the loss is over every (case, metric) residual: one parameter set fitted to several
    configurations (for example one bumper characteristic to two bumper heights).  ``metrics`` of the
    result then holds ``(ncase,)`` arrays and ``params`` the batched fitted Params.

    Returns:
      A :class:`CalibrationResult`: fitted ``params`` and ``values``, ``loss_history``,
      ``grad_norm_history``, per-start results and costs.

    Raises:
      ParamError: an unknown or curve free name, bounds outside ``RANGES``, an empty or unknown
        reference metric, a start outside its bounds, ``steps < 1``, a bad ``damage_width``,
        ``loss``, ``optimizer``, ``batch``, ``gauss_newton`` or ``transform``; a transform parameter
        without bounds or start values; reference rows with different metrics, or a ``params0``
        not batched over them.
      FloatingPointError: the final loss of every start is not finite.

    Example:
      >>> import mjxleg
      >>> from mjxleg.calibration import GAUSS_NEWTON_DAMPING, GAUSS_NEWTON_OPTIMIZER, calibrate
      >>> sc = mjxleg.Scenario(anthropometry="cn50m", duration=0.02)
      >>> sim = mjxleg.simulate(sc, butt_mass=3.0, lig_stiffness_scale=1.3)     # doctest: +SKIP
      >>> ref = {k: sim.metrics[k] for k in ("soft_femur_up_moment", "soft_femur_mid_moment",
      ...                                    "soft_tibia_up_moment", "soft_pcl_elongation")}  # doctest: +SKIP
      >>> r = calibrate(sc, free=["butt_mass", "lig_stiffness_scale"], reference=ref,  # doctest: +SKIP
      ...               starts=[[1.0, 1.0], [6.0, 1.6]], steps=15, loss="mse_rel",
      ...               optimizer=GAUSS_NEWTON_OPTIMIZER, gauss_newton=GAUSS_NEWTON_DAMPING)
      >>> r.values                                                              # doctest: +SKIP
      {'butt_mass': 2.9997..., 'lig_stiffness_scale': 1.3000...}

    References:
      Kingma & Ba, "Adam: a method for stochastic optimization", ICLR 2015 (the default update);
      the annealed rupture masks and the forward-mode Jacobian described above.
    """
    t_start = time.perf_counter()
    if not isinstance(steps, (int, np.integer)) or isinstance(steps, bool) or steps < 1:
        raise ParamError(f"steps must be an integer >= 1, got {steps!r}")
    steps = int(steps)
    pr = _problem(scenario, params0, free, loss, reference, metrics, bounds, starts, optimizer, batch, gauss_newton,
                  smooth, transform)
    try:
        wide, sharp = damage_width
    except (TypeError, ValueError):
        raise ParamError(f"damage_width must be a pair (wide, sharp or None), got {damage_width!r}") from None
    sharp = first_case_value(pr.params0.damage_width) if sharp is None else float(sharp)
    wide = float(wide)
    lo_w, hi_w = P.RANGES["damage_width"][:2]
    if not (lo_w <= sharp <= wide <= hi_w):
        raise ParamError(f"damage_width needs {lo_w:g} <= sharp ({sharp:g}) <= wide ({wide:g}) <= {hi_w:g}")
    fn, compile_s, z, state, shared, dtype = _setup(pr)
    default_opt = pr.optimizer is DEFAULT_OPTIMIZER
    widths = _widths(steps, wide, sharp)
    every = print_every or max(1, steps // 10)
    nstart, nfree = pr.starts.shape
    losses = np.zeros((steps, nstart))
    gnorms = np.zeros((steps, nstart))
    zs = np.zeros((steps + 1, nstart, nfree))
    lo, hi = (np.array([pr.bounds[n][i] for n in pr.free]) for i in (0, 1))
    if verbose:
        print(f"calibrate: {nstart} start(s), free {list(pr.free)}, {len(pr.ref_keys)} metric(s), "
              f"{steps} steps, compile {compile_s:.1f} s")
    # each start's best iterate among those evaluated at the sharp temperature (losses at a wider one are
    # not comparable); the optimizer's last iterate can be worse than an earlier one on a rough loss
    best_loss = np.full(nstart, np.inf)
    best_z = np.zeros((nstart, nfree))
    best_m = None
    for i in range(steps + 1):
        # the extra last call evaluates the final iterate (its update is discarded)
        w = widths[min(i, steps - 1)] if i < steps else sharp
        lr = _lr_factor(min(i, steps - 1), steps, default_opt)
        z_new, state_new, val, g, mvec, _ = fn(z, state, *shared, jnp.asarray(w, dtype), jnp.asarray(lr, dtype))
        val_h, g_h, z_h, m_h = results.to_host((val, g, z, mvec))
        zs[i] = z_h
        if w == sharp:
            v = np.asarray(val_h, float)
            v = np.where(np.isfinite(v), v, np.inf)
            better = v < best_loss if i < steps else v <= best_loss   # ties go to the later iterate
            m_host = np.asarray(m_h, float)
            best_m = np.zeros_like(m_host) if best_m is None else best_m
            best_loss = np.where(better, v, best_loss)
            best_z[better] = np.asarray(z_h, float)[better]
            best_m[better] = m_host[better]
        if i == steps:
            final_losses = np.where(np.isfinite(best_loss), best_loss, np.asarray(val_h, float))
            final_m = best_m
            zb = np.where(np.isfinite(best_loss)[:, None], best_z, np.asarray(z_h, float))
            break
        losses[i] = val_h
        gnorms[i] = np.linalg.norm(np.asarray(g_h, float), axis=-1)
        if verbose and (i % every == 0 or i == steps - 1):
            best = int(np.nanargmin(val_h)) if np.any(np.isfinite(val_h)) else 0
            x = from_z(z_h, lo, hi)
            vals = "; ".join(", ".join(f"{n}={x[s, j]:.5g}" for j, n in enumerate(pr.free)) for s in range(nstart))
            print(f"  step {i:4d}  width {w:.3g}  loss {val_h[best]:.4g} (best of {nstart})  "
                  f"|grad| {gnorms[i, best]:.3g}  [{vals}]")
        z, state = z_new, state_new
    xs = from_z(zs, lo, hi)
    final_values = from_z(zb, lo, hi)
    if not np.any(np.isfinite(final_losses)):
        raise FloatingPointError("calibration diverged: the final loss of every start is not finite")
    best = int(np.nanargmin(np.where(np.isfinite(final_losses), final_losses, np.nan)))
    values = {n: float(final_values[best, j]) for j, n in enumerate(pr.free)}
    fitted = fitted_params(pr.params0, values, sharp, pr.transform, pr.multi)
    fm = final_m[best].reshape(-1, len(pr.loss_names))
    fitted_metrics = {n: (fm[:, k].copy() if pr.multi else float(fm[0, k])) for k, n in enumerate(pr.loss_names)}
    res = CalibrationResult(
        params=fitted, values=values, loss=float(final_losses[best]),
        loss_history=losses[:, best].copy(), grad_norm_history=gnorms[:, best].copy(), free=pr.free,
        bounds=dict(pr.bounds), start_values=np.asarray(pr.starts, float), final_values=final_values,
        final_losses=final_losses, best_start=best, loss_history_all=losses, grad_norm_history_all=gnorms,
        values_history=xs, damage_width_history=widths,
        reference=[dict(r) for r in pr.references] if pr.multi else dict(pr.reference),
        loss_metrics=dict(zip(pr.ref_keys, pr.loss_names)), metrics=fitted_metrics,
        n_simulations=(steps + 1) * nstart, compile_s=compile_s, wall_s=time.perf_counter() - t_start)
    if verbose:
        fit = ", ".join(f"{k}={v:.5g}" for k, v in values.items())
        print(f"calibrate: best start {best}, loss {res.loss:.4g}, {fit}  "
              f"({res.n_simulations} rollouts x {nfree} tangents, {res.wall_s:.1f} s)")
    return res
