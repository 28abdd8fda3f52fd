"""The search for eta* on synthetic points whose answer is known (no LAMMPS).

A point is flat exactly above a chosen eta*; the k-section must bracket it to the tolerance
in a number of rounds fixed by arithmetic: each round of 2 points divides log(eta_high/eta_low)
by 3, so [0.5, 4] (log ratio ln 8) reaches a ratio <= 1.1 (ln 1.1) after ceil(log3(ln 8 / ln 1.1))
= 3 rounds, 2 + 3 x 2 = 8 points.
"""

import math

import pytest

from lmpgran.campaign import transition
from lmpgran.errors import CalibrationError, ParameterError
from lmpgran.model.params import SimulationParams


def point(eta: float, flat: bool, gravity: float = 0.003) -> transition.TransitionPoint:
    nan = math.nan
    return transition.TransitionPoint(eta=eta, gravity=gravity, calibrated=True, cm=60.0, inelasticity=nan,
                                      eb=nan, solid_fraction=nan, solid_fraction_error=nan, h=2.0 if flat else 0.0,
                                      h_over_b2=nan, plateau_level=nan, close_packed_level=nan,
                                      profile_maximum=nan, flat=flat, run_id="x")


def step_at(eta_star: float, calls: list):
    def measure(etas, known):
        calls.append(list(etas))
        return [point(e, e > eta_star) for e in etas]
    return measure


@pytest.mark.parametrize("eta_star", [0.61, 1.37, 3.9])
def test_k_section_brackets_a_step_to_the_tolerance_in_the_predicted_rounds(eta_star):
    calls = []
    points = transition.k_section(step_at(eta_star, calls), 0.5, 4.0, rel_tolerance=0.1, max_points=20, per_round=2)
    (low, high), monotonic = transition.bracket_of(points)
    assert low < eta_star < high and high / low <= 1.1 and monotonic
    assert len(calls) == 4 and len(points) == 8          # the two ends, then 3 rounds of 2 (module notes)


def test_a_bracket_whose_ends_agree_is_widened_by_factors_of_two():
    calls = []
    points = transition.k_section(step_at(6.0, calls), 0.5, 4.0, rel_tolerance=0.1, max_points=20, per_round=2)
    assert calls[1] == [8.0]                              # both ends not flat: widened upwards once
    (low, high), _ = transition.bracket_of(points)
    assert low < 6.0 < high and high / low <= 1.1


def test_max_points_caps_the_search():
    points = transition.k_section(step_at(1.37, []), 0.5, 4.0, rel_tolerance=1e-6, max_points=5, per_round=2)
    assert len(points) == 5


def test_bracket_of_flags_interleaved_points():
    (low, high), monotonic = transition.bracket_of([point(1.0, False), point(2.0, True), point(3.0, False)])
    assert (low, high) == (1.0, 2.0) and not monotonic
    assert transition.bracket_of([point(1.0, True)]) == ((0.0, 1.0), True)


def test_first_gravity_interpolates_a_power_law_exactly():
    """g = 0.004 eta^-0.7 through two points gives the same law between and beyond them."""
    known = [point(1.0, False, 0.004), point(4.0, True, 0.004 * 4.0 ** -0.7)]
    for eta in (2.0, 8.0, 0.5):
        assert transition.first_gravity(known, eta, 1.0) == pytest.approx(0.004 * eta ** -0.7, rel=1e-12)
    assert transition.first_gravity([], 2.0, 0.003) == 0.003


def test_a_wide_pipe_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(CalibrationError, match="not narrow"):
        transition.locate_transition(SimulationParams(width=40.0, bed_height=30.0), 0.5, 4.0, runs_root=tmp_path)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("settings", [{"calibration_times": (100.0,)}, {"calibration_times": (-1.0, 100.0)},
                                      {"calibration_times": (10.0, math.nan)}, {"max_probes": 1}])
def test_bad_calibration_settings_are_refused_before_anything_runs(tmp_path, settings):
    with pytest.raises(ParameterError, match=next(iter(settings))):
        transition.locate_transition(SimulationParams(width=9.0, bed_height=30.0), 0.5, 4.0, runs_root=tmp_path,
                                     **settings)
    assert not any(tmp_path.iterdir())


def test_a_bad_per_round_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(ParameterError, match="per_round"):
        transition.locate_transition(SimulationParams(width=9.0, bed_height=30.0), 0.5, 4.0, runs_root=tmp_path,
                                     per_round=0)
    assert not any(tmp_path.iterdir())
