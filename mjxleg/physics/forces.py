"""Force laws, as pure functions of geometry and parameters (SI units).

Every piecewise law masks its operands before any non-smooth operation, so
values *and* gradients stay finite at the kinks (jax-md ``safe_mask`` style).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def dot_last(a: jax.Array, b: jax.Array) -> jax.Array:
    """``sum(a * b, -1)`` written out term by term over a short last axis (2 to 6).

    XLA:CPU runs small reductions over the minor axis of a batch slowly; the written-out sum is elementwise
    (docs/performance.md#measurements-behind-the-code)."""
    n = jnp.shape(a)[-1] if jnp.ndim(a) else jnp.shape(b)[-1]
    a, b = jnp.broadcast_arrays(a, b)
    out = a[..., 0] * b[..., 0]
    for k in range(1, n):
        out = out + a[..., k] * b[..., k]
    return out


def safe_norm(v: jax.Array, axis: int = -1, eps: float = 1e-12) -> jax.Array:
    """Euclidean norm with a finite gradient at 0."""
    sq = dot_last(v, v) if axis in (-1, jnp.ndim(v) - 1) and 1 < jnp.shape(v)[-1] <= 6 else jnp.sum(v * v, axis=axis)
    ok = sq > eps * eps
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


def blankevoort(strain: jax.Array, stiffness: jax.Array, toe_strain: jax.Array) -> jax.Array:
    """Elastic ligament force, tension only, with a quadratic toe region.

    ``F = k e^2 / (2 e_t)`` for ``0 <= e <= e_t``; ``F = k (e - e_t / 2)`` for ``e > e_t``; 0 when slack.

    Args:
      strain: ``e = l / l0 - 1`` (any shape).
      stiffness: ``k``, N per unit strain.
      toe_strain: ``e_t``.

    Returns:
      Force in N, same shape as ``strain``.

    Reference: Blankevoort & Huiskes 1991, J Biomech Eng 113:263 (as implemented in OpenSim-JAM).

    Example:
      >>> float(blankevoort(0.1, 1000.0, 0.03))   # linear past the toe region: k (strain - toe / 2)
      85.0
    """
    e = jnp.maximum(strain, 0.0)
    toe = stiffness * e * e / (2.0 * toe_strain)
    lin = stiffness * (e - 0.5 * toe_strain)
    return jnp.where(e <= toe_strain, toe, lin)


def ligament_force(length, velocity, rest_length, stiffness, damping, toe_strain, damage):
    """Ligament tension: Blankevoort elastic part plus a parallel damper, tension only.

    The damper acts only while the ligament is taut, and it is recruited with the fibres: across the toe
    region it grows with the strain as the elastic tangent stiffness does (``c v min(strain / toe_strain,
    1)``), so the tension is continuous when a slack ligament tightens.  Until issue 35's third pass the full
    ``c v`` acted from the first taut step, a jump that made the ACL elongation jump in the parameters
    (``tests/test_continuity.py``).  The total never pushes.
    The force is scaled by ``1 - damage``.

    Args:
      length, velocity: current length (m) and its rate (m/s).
      rest_length: untensed length ``l0`` (m).
      stiffness: N per unit strain.  damping: N s/m.  toe_strain: dimensionless.
      damage: in [0, 1].

    Returns:
      (tension [N], strain [-]).
    """
    strain = length / rest_length - 1.0
    elastic = blankevoort(strain, stiffness, toe_strain)
    viscous = damping * velocity * jnp.clip(strain / toe_strain, 0.0, 1.0)
    tension = jnp.maximum(elastic + viscous, 0.0)
    return tension * (1.0 - damage), strain


def rupture_damage(peak_strain: jax.Array, rupture_strain: jax.Array, width: jax.Array) -> jax.Array:
    """Smooth rupture mask ``sigmoid((peak_strain - rupture_strain) / width)``."""
    return jax.nn.sigmoid((peak_strain - rupture_strain) / width)


def piecewise_linear(x: jax.Array, xs: jax.Array, ys: jax.Array) -> jax.Array:
    """Piecewise-linear interpolation through ``(xs, ys)``, extrapolated linearly beyond the last point.

    Below ``xs[0]`` it returns ``ys[0]``.  ``xs`` must increase strictly (``params`` checks the curves).
    Written as ``ys[0] + sum_k slope_k * clip(x - xs[k], 0, xs[k+1] - xs[k])`` plus the last slope beyond
    ``xs[-1]``: the same values as ``jnp.interp``, but elementwise (``jnp.interp`` is a search loop,
    a while loop per call inside the rollout's step on XLA:CPU).

    Example:
      >>> import numpy as np
      >>> float(piecewise_linear(0.015, np.array([0.0, 0.01, 0.02]), np.array([0.0, 1000.0, 3000.0])))
      2000.0
    """
    xs, ys = jnp.asarray(xs), jnp.asarray(ys)
    dx = xs[1:] - xs[:-1]
    slope = (ys[1:] - ys[:-1]) / dx
    out = ys[0] + jnp.zeros_like(x)
    for k in range(xs.shape[0] - 1):
        out = out + slope[k] * jnp.clip(x - xs[k], 0.0, dx[k])
    return out + slope[-1] * jnp.maximum(x - xs[-1], 0.0)


SERIES_POINT_STEP = 1e-6  # m, series_curve: point i is moved i x 1 um so penetrations increase strictly (a definition)
SERIES_END_FRACTION = 0.1  # series_curve's last point: 10 % above the largest breakpoint force (a definition)


def deflection(curve, force, xp=jnp):
    """The inverse of a loading curve: the penetration of ``curve`` ``(2, n)`` at ``force``, extrapolated
    linearly beyond the last point with the last segment's slope (as :func:`piecewise_linear` extends it).

    ``xp`` is the array namespace: ``jax.numpy`` (traceable, the default) or ``numpy`` (float64, exact)."""
    x, y = curve[0], curve[1]
    slope = (y[-1] - y[-2]) / (x[-1] - x[-2])
    return xp.where(force > y[-1], x[-1] + (force - y[-1]) / slope, xp.interp(force, y, x))


def series_points(curve_a, curve_b, xp=jnp):
    """Two loading curves in series, the same force and the deflections added: ``d(F) = d_a(F) + d_b(F)``.

    With piecewise-linear curves, linearly extrapolated, the combination is exactly piecewise linear with
    breakpoints at the forces of both curves.  Returns ``(pen, force)`` at those ``n_a + n_b - 1`` forces,
    sorted; both curves start at force 0, so that force appears once, and a force both curves share
    appears twice.  ``xp`` as in :func:`deflection`.  The one definition of the series law:
    :func:`series_curve` (traceable) and ``physics.curves.series`` (numpy, exact) both call it."""
    force = xp.sort(xp.concatenate([curve_a[1], curve_b[1][1:]]))
    return deflection(curve_a, force, xp) + deflection(curve_b, force, xp), force


def series_curve(curve_a, curve_b) -> jnp.ndarray:
    """:func:`series_points` in JAX, on a fixed number of points, for the rollout and the calibration:
    traceable and differentiable in both curves.  It has ``n_a + n_b`` points: the ``n_a + n_b - 1``
    breakpoint forces of both curves and one point ``SERIES_END_FRACTION`` above the largest, so the last
    segment carries the combined extrapolation slope.  Where both curves share a breakpoint force, point
    ``i`` is moved ``i * SERIES_POINT_STEP`` so the penetrations increase strictly (at most a few
    micrometres).  No validation: the curves must be valid for ``physics.curves.series`` (strictly
    increasing forces); ``tests/test_bunketorp.py`` checks the two agree."""
    a, b = jnp.asarray(curve_a), jnp.asarray(curve_b)
    _, force = series_points(a, b)
    force = jnp.concatenate([force, force[-1:] * (1.0 + SERIES_END_FRACTION)])
    pen = deflection(a, force) + deflection(b, force)
    return jnp.stack([pen + SERIES_POINT_STEP * jnp.arange(force.shape[0], dtype=pen.dtype), force])


def hysteresis_force(pen, pen_max, xs, ys, elastic_fraction):
    """Force of a loading curve with linear unloading (MADYMO-style hysteresis).

    Loading follows ``f(pen)``.  Below the running maximum penetration ``pen_max`` the force
    follows a straight unloading line from ``(pen_max, f(pen_max))`` to zero force at the
    permanent set ``(1 - elastic_fraction) * pen_max``; the result is ``min(f(pen), unload)``,
    never negative.

    Args:
      pen: current penetration (m); negative means no contact.
      pen_max: maximum penetration reached so far (m), >= 0.
      xs, ys: loading curve, penetration (m) -> force (N), ``xs[0] == 0``.
      elastic_fraction: part of ``pen_max`` recovered on unloading, in (0, 1].

    Returns:
      Force (N), >= 0.
    """
    f_load = piecewise_linear(jnp.maximum(pen, 0.0), xs, ys)
    f_top = piecewise_linear(pen_max, xs, ys)
    span = jnp.maximum(elastic_fraction * pen_max, 1e-9)
    f_unload = f_top * (pen - (pen_max - span)) / span
    f = jnp.minimum(f_load, f_unload)
    return jnp.where(pen > 0.0, jnp.maximum(f, 0.0), 0.0)


def penalty_contact(pen: jax.Array, pen_rate: jax.Array, stiffness, damping) -> jax.Array:
    """Linear spring-damper contact, compressive only: ``max(k pen + c pen_rate, 0)`` while ``pen > 0``."""
    f = stiffness * pen + damping * pen_rate
    return jnp.where(pen > 0.0, jnp.maximum(f, 0.0), 0.0)


def regularized_friction(v_t: jax.Array, normal: jax.Array, mu, v_eps) -> jax.Array:
    """Coulomb friction with a tanh regularisation: ``-mu N tanh(|v| / v_eps) v / |v|``.

    Args:
      v_t: tangential sliding velocity (..., 3), m/s.
      normal: normal force magnitude (...), N.
      mu: friction coefficient.  v_eps: regularisation speed (m/s).

    Returns:
      Friction force (..., 3), N.
    """
    speed = safe_norm(v_t)
    x = speed / v_eps
    small = x < 1e-3
    xs = jnp.where(small, 1.0, x)
    ratio = jnp.where(small, 1.0 - x * x / 3.0, jnp.tanh(xs) / xs) / v_eps  # tanh(s/eps)/s, smooth at 0
    return -(mu * normal * ratio)[..., None] * v_t


def bending_moment(angle, rate, stiffness, damping, alpha=1.0):
    """Moment conveyed by a bone bending hinge: ``alpha k angle + c rate`` (N m).

    ``alpha`` is seed 000's fracturable-joint coefficient (1 intact, 0 fractured).
    """
    return alpha * stiffness * angle + damping * rate


def part_penetration(sep: jax.Array, radius: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Penetration of a front-end part (a horizontal cylinder along y) into a segment, and its push direction.

    ``sep`` (..., 2) is the x-z separation of the segment's closest point from the part's axis (segment minus
    axis; the car is at -x), ``radius`` the sum of the two radii.  In front of the axis (``sep_x >= 0``) the
    part is its cylinder: ``pen = radius - |sep|``, pushed along ``sep``.  Behind the axis it is a slab of
    the cylinder's height reaching into the car: ``pen = radius - |sep_z| + |sep_x|``, pushed along the
    mirror image of ``sep`` about the axis, ``(|sep_x|, sep_z)``, which turns from the cylinder's normal at the
    axis towards +x as the segment is driven deeper.  The penetration and the normal are both continuous at
    ``sep_x = 0``, and the penetration keeps growing as a segment is driven past the axis; with the cylinder
    alone a limb pressed harder than the radii passes through the part (the force vanishes once the segment
    is behind the axis).  Until issue 35's third pass the slab pushed in +x at once: a turn of up to 90
    degrees at the axis, which made the femur-low moment jump in the parameters (``tests/test_continuity.py``).

    Returns:
      (pen (...), unit normal (..., 2) in x-z).
    """
    front = sep[..., 0] >= 0.0
    mirrored = jnp.stack([jnp.abs(sep[..., 0]), sep[..., 1]], -1)
    dist = safe_norm(mirrored)   # |sep| in front of the axis, where the cylinder's penetration reads it
    pen = jnp.where(front, radius - dist, radius - jnp.abs(sep[..., 1]) - sep[..., 0])
    return pen, mirrored / jnp.maximum(dist, 1e-9)[..., None]


def frontend_normal_force(elastic, pen, pen_rate, damping, ramp):
    """Normal force of a front-end part on a segment: ``max(elastic + c pen_rate min(pen / ramp, 1), 0)``
    while ``pen > 0``, else 0.

    The damper builds up over the first ``ramp`` of penetration (a regularised Hunt & Crossley 1975: damping
    that grows with the penetration), so the force is continuous at first touch.  A full ``c pen_rate`` from
    the first step put a jump of ``c v`` (about 1 kN at 11 m/s) into the trajectory at a step that moves with
    the parameters, and the tibia moments jumped with it (``tests/test_continuity.py``).

    Args:
      elastic: the characteristic's force at ``pen`` (N, >= 0).  pen: penetration (m).  pen_rate: its rate
        (m/s).  damping: N s/m.  ramp: m, > 0.
    """
    grow = jnp.clip(pen / ramp, 0.0, 1.0)
    return jnp.where(pen > 0.0, jnp.maximum(elastic + damping * pen_rate * grow, 0.0), 0.0)


def closest_point_xz(a: jax.Array, b: jax.Array, c_xz: jax.Array):
    """Closest point of segment ``a-b`` to a horizontal line along y through ``c_xz`` (x, z).

    Returns:
      (parameter t in [0, 1], point on the segment (3,), x-z separation vector (2,)).
    """
    abx, abz = b[..., 0] - a[..., 0], b[..., 2] - a[..., 2]   # components written out (no gathers or dots)
    acx, acz = c_xz[..., 0] - a[..., 0], c_xz[..., 1] - a[..., 2]
    den = jnp.maximum(abx * abx + abz * abz, 1e-12)
    t = jnp.clip((acx * abx + acz * abz) / den, 0.0, 1.0)
    q = a + t[..., None] * (b - a)
    return t, q, jnp.stack([q[..., 0] - c_xz[..., 0], q[..., 2] - c_xz[..., 1]], axis=-1)
