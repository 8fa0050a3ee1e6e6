"""Errors raised on bad input, and the one check of numbers and their ranges that raises them."""

from __future__ import annotations

import math
import sys

import numpy as np


class ParamError(ValueError):
    """A parameter or configuration value is unknown, of the wrong type, or out of range.

    The message names the field, the value and the allowed range.
    """


def allowed_range(lo: float = -math.inf, hi: float = math.inf, unit: str = "", *, low_open: bool = False,
                  high_open: bool = False) -> str:
    """The interval ``[lo, hi] unit`` as the error messages write it (an infinite end is open).

    >>> allowed_range(0.0, 30.0, "m/s", low_open=True)
    '(0, 30] m/s'
    >>> allowed_range(0.0, unit="N m")
    '[0, inf) N m'
    """
    left = "(" if low_open or lo == -math.inf else "["
    right = ")" if high_open or hi == math.inf else "]"
    return f"{left}{lo:g}, {hi:g}{right}" + (f" {unit}" if unit else "")


def _jax_array_kind(value):
    """``"tracer"``, ``"array"`` or ``None`` for a value, without importing jax (only if it is loaded)."""
    jax = sys.modules.get("jax")
    if jax is None or not isinstance(value, jax.Array):
        return None
    return "tracer" if isinstance(value, jax.core.Tracer) else "array"


def check_range(name: str, value, lo: float = -math.inf, hi: float = math.inf, unit: str = "", *,
                low_open: bool = False, high_open: bool = False, finite: bool = True, dtype=None,
                note: str = "", allow_empty: bool = False):
    """Check that ``value`` is a real number (or array of them) in the interval; return it as an array.

    This is the package's one check of numbers and ranges: parameters, criteria, metrics, the rigs and
    the plots call it, so every such error reads the same: ``name must be ...`` for a value that is no
    real number, ``name must be finite, got nan; allowed range ...`` and ``name = v unit is out of range;
    allowed range ...``.

    Args:
      name: the field, as the user wrote it.
      value: a number, a sequence or array of numbers, or a jax array.  A jax tracer passes unchecked (its
        values are not known while tracing) and a concrete jax array is checked and returned as it is.
      lo, hi: the allowed interval (closed unless ``low_open``/``high_open``; an infinite end is open).
      unit: the unit, written after the interval.
      finite: when False, NaN and inf pass (and are not range-checked): columns that mark a missing value.
      dtype: the dtype of the returned numpy array; ``None`` keeps a floating dtype and makes integers float64.
      note: text added after "out of range" (why the end is where it is).
      allow_empty: accept an empty array.

    Returns:
      ``np.ndarray`` (at least 0-d) of the checked values, or the jax array itself.

    Raises:
      ParamError: naming ``name``, the first offending value and the allowed range.

    >>> float(check_range("speed", 11.1, 0.0, 30.0, "m/s", low_open=True))
    11.1
    >>> check_range("speed", [5.0, 40.0], 0.0, 30.0, "m/s", low_open=True)
    Traceback (most recent call last):
    ...
    mjxleg.errors.ParamError: speed = 40 m/s is out of range; allowed range (0, 30] m/s
    >>> check_range("strain", float("nan"), -1.0)
    Traceback (most recent call last):
    ...
    mjxleg.errors.ParamError: strain must be finite, got nan; allowed range [-1, inf)
    >>> check_range("mass", "heavy", 0.0, unit="kg")
    Traceback (most recent call last):
    ...
    mjxleg.errors.ParamError: mass must be a real number or array of real numbers in [0, inf) kg, got 'heavy'
    """
    allowed = allowed_range(lo, hi, unit, low_open=low_open, high_open=high_open)
    kind = _jax_array_kind(value)
    if kind == "tracer":
        return value
    wrong = f"{name} must be a real number or array of real numbers in {allowed}, got {value!r}"
    if value is None or isinstance(value, (bool, np.bool_, str, bytes)):
        raise ParamError(wrong)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise ParamError(wrong) from None
    if arr.dtype.kind not in "iuf":
        raise ParamError(f"{wrong} (dtype {arr.dtype})")
    if arr.size == 0 and not allow_empty:
        raise ParamError(f"{name} is empty; allowed range {allowed}")
    vals = arr.astype(dtype if dtype is not None else (arr.dtype if arr.dtype.kind == "f" else np.float64))
    flat = vals.reshape(-1)
    nonfinite = ~np.isfinite(flat)
    if finite and np.any(nonfinite):
        raise ParamError(f"{name} must be finite, got {float(flat[nonfinite][0])!r}; allowed range {allowed}")
    with np.errstate(invalid="ignore"):
        bad = ~nonfinite & (((flat <= lo) if low_open else (flat < lo)) | ((flat >= hi) if high_open else (flat > hi)))
    if np.any(bad):
        v = flat[bad][0]
        raise ParamError(f"{name} = {v:g}{' ' + unit if unit else ''} is out of range{note}; allowed range {allowed}")
    return value if kind == "array" else vals
