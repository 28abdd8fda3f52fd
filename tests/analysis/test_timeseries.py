"""Statistics of correlated series, against closed forms for synthetic series."""

import numpy as np
import pytest
from scipy.signal import lfilter

from lmpgran.analysis import timeseries


def _ar1(phi: float, n: int, seed: int) -> np.ndarray:
    """x_t = phi x_(t-1) + unit Gaussian noise, started in its stationary law."""
    rng = np.random.default_rng(seed)
    return lfilter([1.0], [1.0, -phi], rng.normal(size=n + 1000))[1000:]


def test_integrated_autocorrelation_time_of_ar1():
    """AR(1) has tau_int = (1 + phi) / (1 - phi) = 19 at phi = 0.9 (closed form); white noise 1."""
    assert timeseries.integrated_autocorrelation_time(_ar1(0.9, 200_000, 5)) == pytest.approx(19.0, rel=0.1)
    white = np.random.default_rng(5).normal(size=10_000)
    assert timeseries.integrated_autocorrelation_time(white) == pytest.approx(1.0, abs=0.1)


def test_mser_cuts_an_exponential_transient():
    """x = 100 exp(-t/T) + unit noise: the bias drops below the noise at t = T ln 100 ~ 4.6 T."""
    rng = np.random.default_rng(3)
    t = np.arange(20000)
    relaxation = 1000.0
    x = 100.0 * np.exp(-t / relaxation) + rng.normal(size=t.size)
    cut = timeseries.mser_truncation(x)
    assert 2 * relaxation < cut < 8 * relaxation


def test_batch_means_error_of_ar1_matches_theory():
    """AR(1), phi = 0.9, unit innovations: var x = 1/(1-phi^2), SE^2 = var/n (1+phi)/(1-phi)."""
    phi = 0.9
    x = _ar1(phi, 2 ** 17, 7)
    n = len(x)
    expected = np.sqrt(1 / (1 - phi ** 2) / n * (1 + phi) / (1 - phi))
    error, block = timeseries.batch_means_error(x)
    assert error == pytest.approx(expected, rel=0.2)
    assert block >= 16                  # blocks longer than the correlation time 2/(1-phi) ~ 19


def test_steady_mean_flags_a_drift():
    rng = np.random.default_rng(1)
    drifting = np.linspace(0.0, 10.0, 4000) + rng.normal(size=4000)
    assert not timeseries.steady_mean(drifting).halves_agree
    flat = rng.normal(size=4000) + 5.0
    stats = timeseries.steady_mean(flat)
    assert stats.halves_agree and abs(stats.mean - 5.0) < 4 * stats.error


def test_drifts_is_relative_to_the_later_half():
    """Halves at 100 and 60 differ by 67 % of the later one: a drift at 25 %, none at 70 %; a level
    with noise of 10 % of it does not drift at 25 % (its halves' means differ by about 0.1 %)."""
    rng = np.random.default_rng(3)
    step = np.concatenate([np.full(1000, 100.0), np.full(1000, 60.0)])
    assert timeseries.drifts(step, 0.25) and not timeseries.drifts(step, 0.7)
    assert not timeseries.drifts(60.0 + 6.0 * rng.normal(size=2000), 0.25)


def test_dominant_period_of_a_sine_under_white_noise():
    """A sine of period 1300 tau (amplitude 1, variance 1/2) under white noise of variance 1/4, sampled
    every 5 tau for 5e4 tau.  The lobe's top is flat: rho falls by the estimate's scatter, 1/sqrt(1e4
    samples) = 0.01, only (P / 2 pi) sqrt(2 x 0.01 / 0.65) = 36 tau either side of it, so that is the
    period's tolerance; rho there is the sine's share of the variance, 0.5 / 0.75 = 2/3, times the
    biased estimator's (1 - lag/n) = 0.974."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 5e4, 5.0)
    period, rho, error = timeseries.dominant_period(np.sin(2 * np.pi * t / 1300.0) + rng.normal(0, 0.5, t.size), 5.0)
    assert abs(period - 1300.0) <= 36.0
    assert rho == pytest.approx(2 / 3 * (1 - 1300.0 / 5e4), abs=0.02)
    assert rho > 3 * error


def test_red_noise_has_no_strong_recurrence():
    """AR(1) with a correlation time of 100 samples, 1e5 samples: its autocorrelation decays without
    oscillating, so whatever lobe the estimate shows is within three of Bartlett's errors, about
    sqrt((1 + phi^2) / (1 - phi^2) / 1e5) = 0.022."""
    rng = np.random.default_rng(5)
    phi, x = np.exp(-1 / 100.0), np.zeros(100_000)
    noise = rng.normal(size=x.size)
    for i in range(1, x.size):
        x[i] = phi * x[i - 1] + noise[i]
    period, rho, error = timeseries.dominant_period(x, 1.0)
    assert error == pytest.approx(((1 + phi ** 2) / (1 - phi ** 2) / x.size) ** 0.5, rel=0.3)
    assert np.isnan(rho) or rho < 3 * error


def test_a_monotonic_series_has_no_period():
    assert all(np.isnan(timeseries.dominant_period(np.arange(100.0) ** 0.5, 1.0)))
