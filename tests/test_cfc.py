"""SAE J211/1 CFC filter against scipy.signal on a known signal."""

import numpy as np
import pytest
from scipy import signal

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
