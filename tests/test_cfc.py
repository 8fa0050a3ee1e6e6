"""SAE J211/1 CFC filter against scipy.signal on a known signal, and its errors on bad input."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import signal

from mjxleg.errors import ParamError
from mjxleg.injury import metrics as M

RTOL = 1e-4        # float32 JAX against float64 scipy
ATOL = 1e-4


@pytest.mark.parametrize("cfc", [60, 180, 600, 1000])
def test_cfc_coefficients_are_the_prewarped_butterworth(cfc):
    dt = 1e-4
    b, a = M.cfc_coefficients(cfc, dt)
    # J211's wa = tan(wd T / 2) is scipy's bilinear transform prewarped at 2.0775 CFC
    bs, as_ = signal.butter(2, 2.0775 * cfc, fs=1.0 / dt)
    np.testing.assert_allclose(b, bs, rtol=1e-10)
    np.testing.assert_allclose(a, as_, rtol=1e-10)


@pytest.mark.parametrize("cfc", [60, 180, 600, 1000])
def test_cfc_filter_matches_scipy_forward_backward(cfc):
    dt = 1e-4
    t = np.arange(0, 0.05, dt)
    # a 5 ms half-sine pulse plus a 3 kHz ripple: the known signal
    x = np.where(t < 0.005, np.sin(np.pi * t / 0.005), 0.0) + 0.2 * np.sin(2 * np.pi * 3000 * t)
    b, a = M.cfc_coefficients(cfc, dt)
    ref = signal.lfilter(b, a, signal.lfilter(b, a, x)[::-1])[::-1]
    got = np.asarray(M.cfc_filter(x.astype(np.float32), cfc, dt))
    np.testing.assert_allclose(got, ref, rtol=RTOL, atol=ATOL)
    # the ripple is removed by the low classes and the filter has unit gain at DC
    if cfc <= 600:
        assert np.abs(got[t > 0.02]).max() < 0.02
    dc = np.asarray(M.cfc_filter(np.ones(400, np.float32), cfc, dt))
    assert dc[200] == pytest.approx(1.0, abs=1e-3)


# ---- bad input: ParamError naming the argument and its allowed range ---------------------------
DT = 1e-4          # s: 10 kHz, the sampling of the tests above
SIGNAL = np.sin(2 * np.pi * 100 * np.arange(0, 0.01, DT))   # 100 Hz, 100 samples


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_cfc_filter_rejects_non_finite_samples(bad):
    x = SIGNAL.copy()
    x[17] = bad
    with pytest.raises(ParamError, match=r"x must be .*finite: no NaN or inf, got .* at index \(17,\)"):
        M.cfc_filter(x, 180, DT)


@pytest.mark.parametrize("dt", [0.0, -DT, np.nan, np.inf])
def test_cfc_filter_rejects_a_non_positive_dt(dt):
    with pytest.raises(ParamError, match=r"dt must be a finite number > 0, the sample interval \(s\)"):
        M.cfc_filter(SIGNAL, 180, dt)


@pytest.mark.parametrize("cfc", [0, -60, np.nan, True, "180"])
def test_cfc_filter_rejects_a_non_positive_cfc(cfc):
    with pytest.raises(ParamError, match=r"cfc must be a finite number > 0, the channel frequency class \(Hz\)"):
        M.cfc_filter(SIGNAL, cfc, DT)


def test_cfc_filter_rejects_a_sampling_rate_too_low_for_the_class():
    """J211's design needs 2.0775 CFC < fs / 2: CFC 1000 needs fs > 4155 Hz (by hand), so 1 kHz fails and 4.2 kHz
    passes; the message gives the minimum sampling rate."""
    with pytest.raises(ParamError, match=r"dt = 0\.001 s \(sampling rate 1000 Hz\) is too coarse for CFC 1000"
                                         r".*minimum sampling rate 1 / dt is 4\.155 \* CFC = 4155 Hz"):
        M.cfc_filter(SIGNAL, 1000, 1e-3)
    with pytest.raises(ParamError, match=r"4155 Hz"):
        M.cfc_filter(SIGNAL, 1000, 1.0 / 4155.0)    # exactly at the bound: tan(pi / 2)
    assert np.all(np.isfinite(np.asarray(M.cfc_filter(SIGNAL, 1000, 1.0 / 4200.0))))


@pytest.mark.parametrize("x", [np.array([]), np.zeros((3, 0)), np.float32(1.0)])
def test_cfc_filter_rejects_an_empty_signal(x):
    with pytest.raises(ParamError, match=r"x must be a real \(float or int\) array with at least 1 sample"):
        M.cfc_filter(x, 180, DT)


@pytest.mark.parametrize("x", [np.ones(10, bool), np.ones(10, complex), "signal"])
def test_cfc_filter_rejects_non_real_signals(x):
    with pytest.raises(ParamError, match=r"x must be a real \(float or int\) array"):
        M.cfc_filter(x, 180, DT)


def test_cfc_filter_rejects_an_axis_out_of_range():
    with pytest.raises(ParamError, match=r"axis must be an int in \[-1, 0\] for x of shape \(100,\), got 1"):
        M.cfc_filter(SIGNAL, 180, DT, axis=1)


def test_cfc_filter_converts_ints_to_the_default_float():
    """An int signal is filtered as floats: the same result as the float signal, in the default float dtype."""
    xi = np.round(1000 * SIGNAL).astype(np.int32)
    got = M.cfc_filter(xi, 180, DT)
    assert got.dtype == jnp.zeros(()).dtype
    np.testing.assert_allclose(np.asarray(got), np.asarray(M.cfc_filter(xi.astype(np.float32), 180, DT)), rtol=1e-6)


def test_cfc_filter_traced_signal_is_not_value_checked_and_stays_differentiable():
    """As in the rollout's finalize (traced x, Python cfc and dt): jit compiles without the value check (a NaN
    goes through, as the rollout's status column reports it), and the gradient of a valid signal is finite and
    equals the filter's transpose applied to the cotangent (the filter is linear: d sum(w y) / dx = F^T w)."""
    f = jax.jit(lambda x: M.cfc_filter(x, 180, DT))
    assert np.all(np.isnan(np.asarray(f(jnp.full(8, jnp.nan)))))
    w = jnp.asarray(np.linspace(-1.0, 1.0, SIGNAL.size), jnp.float32)
    g = jax.grad(lambda x: jnp.sum(w * M.cfc_filter(x, 180, DT)))(jnp.asarray(SIGNAL, jnp.float32))
    b, a = M.cfc_coefficients(180, DT)
    fwd_bwd = np.stack([signal.lfilter(b, a, signal.lfilter(b, a, e)[::-1])[::-1] for e in np.eye(SIGNAL.size)], 1)
    np.testing.assert_allclose(np.asarray(g), fwd_bwd.T @ np.asarray(w, float), rtol=RTOL, atol=ATOL)
