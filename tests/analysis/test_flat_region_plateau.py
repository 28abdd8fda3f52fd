"""The flat region read off the d x d profile (lmpgran.analysis.flat_region.profile_plateau) on made-up
profiles whose plateau is known by construction."""

import numpy as np
import pytest

from lmpgran.analysis.flat_region import profile_plateau

U = np.arange(-20.0, 20.0, 0.1)          # offsets y - y_CM [d], bins of 0.1 d


def trapezoid(plateau: float, edge_slope: float = 0.2, top: float = 1.1):
    """Flat at ``top`` over ``plateau`` d, falling by ``edge_slope`` per d on each side."""
    return np.clip(top - np.maximum(np.abs(U) - plateau / 2, 0.0) * edge_slope, 0.0, None)


@pytest.mark.parametrize("plateau", [4.0, 8.0, 15.0])
def test_a_flat_top_is_measured_to_within_the_smoothing(plateau):
    """The 1 d Gaussian smoothing rounds each corner, where the slope passes 5 % of the top per d: the
    measured plateau is up to about 1.1 d shorter, never longer."""
    assert plateau - 1.2 <= profile_plateau(U, trapezoid(plateau)).length <= plateau


def test_noise_of_a_few_percent_does_not_cut_the_plateau():
    rng = np.random.default_rng(2)
    noisy = trapezoid(10.0) * (1.0 + 0.02 * rng.normal(size=U.size))
    assert 8.5 <= profile_plateau(U, noisy).length <= 10.0


def test_a_peaked_profile_has_no_plateau_of_three_diameters():
    """A Gaussian of sigma 3 d: within 10 % of its top for |u| < 1.4 d, but its slope passes 5 % of the top
    per d at |u| = 0.45 d already, so about 0.9 d qualifies."""
    assert profile_plateau(U, 1.1 * np.exp(-U ** 2 / (2 * 3.0 ** 2))).length < 1.5


def test_the_level_is_that_of_the_flat_top():
    """Over the measured plateau the smoothed trapezoid is at its top but where the corners round off
    (by at most 5 % of the top per d over about 0.5 d at each end)."""
    assert profile_plateau(U, trapezoid(10.0, top=1.05)).level == pytest.approx(1.05, rel=0.005)


def test_no_profile_no_plateau():
    plateau = profile_plateau(U, np.zeros_like(U))
    assert plateau.length == 0.0 and np.isnan(plateau.level)
