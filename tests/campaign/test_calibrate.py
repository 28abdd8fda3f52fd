"""Gravity calibration: the search, the steady-state statistics, the table."""

import numpy as np
import pytest

from lmpgran.campaign import calibrate
from lmpgran.campaign.calibrate import Probe, find_gravity
from lmpgran.errors import ParameterError
from lmpgran.model.params import SimulationParams


def _synthetic(cm_of_g):
    calls = []

    def measure(g):
        calls.append(g)
        return Probe(g, cm_of_g(g), 0.1, True, f"g{g}", 1.0, 0.0)
    return measure, calls


@pytest.mark.parametrize("exponent", [0.8, 3.0])
def test_search_finds_the_analytic_root(exponent):
    """CM(g) = 60 (0.003/g)^p crosses 60 d exactly at g = 0.003 (p = 3 mimics the steep real curve)."""
    measure, calls = _synthetic(lambda g: 60.0 * (0.003 / g) ** exponent)
    g, best, converged, probes = find_gravity(measure, 60.0, g_start=0.02, tolerance=0.01)
    assert converged and abs(best.cm - 60.0) <= 0.6
    assert g == pytest.approx(0.003, rel=0.01 / exponent + 1e-3)
    assert len(probes) == len(calls) <= 8


def test_search_reports_failure_when_out_of_probes():
    measure, _ = _synthetic(lambda g: 60.0 * (0.003 / g) ** 3)
    g, best, converged, probes = find_gravity(measure, 60.0, g_start=0.5, max_probes=3)
    assert not converged and len(probes) == 3
    assert best == min(probes, key=lambda p: abs(p.cm - 60.0))


def test_held_search_puts_the_held_window_on_target():
    """The probe window sees CM(g) = 60 (0.003/g)^2, but the held window (a block forms later and
    lowers the CM by a quarter) sees 45 (0.003/g)^2: its root is g = 0.003 sqrt(0.75) = 0.0025981,
    which the held secant steps must reach within the 1 % tolerance."""
    measure, _ = _synthetic(lambda g: 60.0 * (0.003 / g) ** 2)
    held_calls = []

    def hold(g):
        held_calls.append(g)
        return Probe(g, 45.0 * (0.003 / g) ** 2, 0.1, True, f"g{g}", 2.0, 0.0, held=True)

    g, best, converged, probes = find_gravity(measure, 60.0, g_start=0.003 * 1.05, tolerance=0.01, hold=hold)
    assert converged and best.held and abs(best.cm - 60.0) <= 0.6
    assert g == pytest.approx(0.003 * 0.75 ** 0.5, rel=0.006)
    assert held_calls[0] == pytest.approx(0.003, rel=0.01)   # the first held run continues the chosen probe
    assert 2 <= len(held_calls) <= calibrate.MAX_HELD_PROBES and probes[-len(held_calls):] == [
        p for p in probes if p.held]


def test_an_unsteady_probe_on_target_is_not_accepted():
    """CM(g) hits the target on the first probe, but the probe's halves disagree: not converged."""
    def measure(g):
        return Probe(g, 60.0 * (0.003 / g) ** 2, 0.1, False, f"g{g}", 1.0, 0.0)

    g, best, converged, probes = find_gravity(measure, 60.0, g_start=0.003, tolerance=0.01)
    assert not converged and not best.steady and g == 0.003


def test_held_search_stops_at_its_budget():
    """A held CM that never reaches the target (it saturates at 40 d) uses max_held runs, not more."""
    measure, _ = _synthetic(lambda g: 60.0 * (0.003 / g) ** 2)
    calls = []

    def hold(g):
        calls.append(g)
        return Probe(g, 40.0, 0.1, True, f"g{g}", 1.0, 0.0, held=True)

    g, best, converged, probes = find_gravity(measure, 60.0, g_start=0.003, tolerance=0.01, hold=hold, max_held=3)
    assert not converged and len(calls) == 3
    # each step is at most a factor of 2 in g, towards less gravity (a higher CM)
    assert all(0.5 <= b / a < 1.0 for a, b in zip(calls, calls[1:]))


def test_held_search_bisects_a_jump_it_has_bracketed():
    """A held CM(g) that jumps across the target (b' = 20, eta = 4, docs/results.md §18: about 190 d where
    no block forms in the held window, 48-49 d where it does): once held CMs lie on both sides, each
    next g is the geometric mean of the closest g on either side, not a secant across the jump."""
    measure, _ = _synthetic(lambda g: 60.0 * (0.0006 / g) ** 2)
    calls = []

    def hold(g):
        calls.append(g)
        return Probe(g, 190.0 if g < 0.0004 else 49.0 * (0.0005 / g) ** 0.1, 0.1, True, f"g{g}", 1.0, 0.0, held=True)

    g, best, converged, probes = find_gravity(measure, 60.0, g_start=0.0006, tolerance=0.01, hold=hold, max_held=8)
    assert not converged and len(calls) == 8
    first_below = next(i for i, g in enumerate(calls) if g < 0.0004)          # the first held CM above 60 d
    for i in range(first_below + 1, len(calls)):
        above = max(c for c in calls[:i] if c < 0.0004)
        below = min(c for c in calls[:i] if c >= 0.0004)
        assert calls[i] == pytest.approx((above * below) ** 0.5, rel=1e-12)
    # each bisection halves the bracket's log width: n of them leave its first ratio to the 2^-n
    first = min(c for c in calls[:first_below] if c >= 0.0004) / calls[first_below]
    last = min(c for c in calls if c >= 0.0004) / max(c for c in calls if c < 0.0004)
    assert last == pytest.approx(first ** (0.5 ** (len(calls) - first_below - 1)), rel=1e-9)


def test_calibration_counts_a_continued_run_once():
    """A probe continued to the hold time appears twice (probe window, held window): its atom-steps
    and wall time count once, at the longer window."""
    short = Probe(0.003, 59.0, 1.0, True, "run-a", 10.0, 1.0)
    long = Probe(0.003, 50.0, 1.0, True, "run-a", 30.0, 3.0, held=True)
    other = Probe(0.0026, 60.0, 1.0, True, "run-b", 30.0, 2.5, held=True)
    result = calibrate.Calibration({}, 60.0, 0.0026, 60.0, 1.0, True, [short, long, other], 3000.0)
    assert result.atom_steps == 60.0 and result.wall_time == 5.5 and result.chosen is other


def test_calibration_refuses_a_wide_pipe_and_a_bad_target():
    with pytest.raises(calibrate.CalibrationError, match="not narrow"):
        calibrate.calibrate(SimulationParams(width=40.0, bed_height=30.0))
    for bad in (dict(target_cm=-1.0), dict(target_cm=float("nan")), dict(tolerance=0.0), dict(max_probes=1),
                dict(average_time=0.0), dict(g_start=-0.1), dict(hold_time=-5.0), dict(hold_time=float("inf")),
                dict(max_held=0)):
        with pytest.raises(ParameterError, match=next(iter(bad))):
            calibrate.calibrate(SimulationParams(), **bad)


def test_table_round_trip_replaces_the_same_key(tmp_path):
    table = tmp_path / "calibrations.csv"
    base = SimulationParams(eta=0.6, bed_height=20.0)
    key = {name: getattr(base, name) for name in calibrate.KEY_FIELDS}
    probe = Probe(0.003, 59.0, 1.0, True, "x", 10.0, 1.0)
    for g in (0.003, 0.0031):
        calibrate.append_to_table(calibrate.Calibration(key, 60.0, g, 59.0, 1.0, True, [probe]), table)
    assert calibrate.lookup_gravity(table, base.replace(width=30.0)) == 0.0031
    with pytest.raises(calibrate.CalibrationError, match="no converged calibration"):
        calibrate.lookup_gravity(table, base.replace(eta=1.0))


@pytest.mark.slow
@pytest.mark.lammps
def test_calibrated_gravity_reproduces_its_target(tmp_path):
    """A real calibration (a = 9, b = 10, eta = 1, target 20 d), then an independent run (another
    seed) at the found g: its steady CM_y must match the target within the tolerance plus three
    combined standard errors. Shortened in CI by SLOW_SCALE (the averaging window only)."""
    from conftest import SLOW_SCALE
    base = SimulationParams(width=9.0, bed_height=10.0, eta=1.0, gravity=0.004, sample_interval=0.5)
    average = max(300.0, 1000.0 * SLOW_SCALE)
    result = calibrate.calibrate(base, target_cm=20.0, transient_time=300.0, average_time=average,
                                 tolerance=0.03, runs_root=tmp_path / "probes", table=tmp_path / "table.csv")
    assert result.converged, result.probes
    check = calibrate.probe_params(base.replace(seed=2), result.gravity, 300.0, average)
    probe = calibrate.run_probe(check, 300.0, tmp_path / "check")
    allowed = 0.03 * 20.0 + 3.0 * np.hypot(probe.cm_error, result.cm_error)
    assert abs(probe.cm - 20.0) <= allowed


def test_the_calibration_rule_is_one_of_two_names_and_the_paper_s_by_default():
    # the paper: "we set V = 2.0 and g(eta, b) with which CM ~ 60d is realized for all cases of a << b"
    assert calibrate.CmRule().target(20.0) == calibrate.CmRule().target(40.0) == calibrate.PAPER_CM == 60.0
    assert calibrate.CmRule(cm_ratio=2.0).target(20.0) == 40.0
    assert calibrate.CmRule.from_mapping({"cm_ratio": 2}).to_dict() == {"cm_ratio": 2.0}
    assert calibrate.CmRule(cm=45.0).text() == "CM = 45 d" and calibrate.CmRule(cm_ratio=0.75).text() == "CM = 0.75 b"
    for other in ("target_cm", "target-cm", "cm-ratio"):
        with pytest.raises(ParameterError, match=f"'{other}' = 60 is refused: expected the calibration rule's own name"):
            calibrate.CmRule.from_mapping({other: 60})
    with pytest.raises(ParameterError, match="'cm_ratio'"):
        calibrate.CmRule(cm=60.0, cm_ratio=2.0)
    with pytest.raises(ParameterError, match="'cm' = 10.0 is refused: expected a CM above b/2 = 15 d"):
        calibrate.CmRule(cm=10.0).check_for(30.0)


@pytest.mark.lammps
def test_a_held_calibration_continues_its_probes_in_place(tmp_path):
    """Real runs (50 disks, 120 tau): the probes are runs to the hold time advanced only over the
    probe window (stopped at the first checkpoint at or after 60 tau), the chosen one continued to the end, and
    each probe's CM is that of its own window: 20-60 tau for a probe, 20-120 tau for a held one."""
    from lmpgran.analysis.timeseries import steady_mean
    from lmpgran.lifecycle import runner
    from lmpgran.lifecycle.rundir import RunDirectory

    base = SimulationParams(width=5.0, bed_height=10.0, eta=10.0, gravity=0.01, sample_interval=0.1,
                            restart_interval=20.0)
    result = calibrate.calibrate(base, target_cm=7.5, transient_time=20.0, average_time=40.0, tolerance=0.5,
                                 max_probes=2, max_held=2, runs_root=tmp_path, hold_time=120.0)
    assert result.hold_time == 120.0 and result.chosen.held and result.probes[-1].held
    for probe in result.probes:
        status = RunDirectory(tmp_path / probe.run_id).status()
        params = RunDirectory(tmp_path / probe.run_id).params()
        assert params.run_time == 120.0 and params.dump_interval == 0.0
        continued = any(p.held and p.run_id == probe.run_id for p in result.probes)
        assert (status["state"], status["step"]) == (("complete", params.n_steps) if continued
                                                     else ("stopped", runner.stop_step(params, 60.0)))
        # the window: from the transient to 60 tau for a probe, to the run's end for a held one (the
        # estimator itself, timeseries.steady_mean, is tested in tests/analysis/test_timeseries.py)
        series = RunDirectory(tmp_path / probe.run_id).series()
        window = series if probe.held else series[series["time"] <= 60.0 + 0.05]
        expected = steady_mean(window["cm_y"].to_numpy(), min_truncation=int((window["time"] < 20.0).sum()))
        assert probe.cm == expected.mean and abs(window["time"].iloc[-1] - (120.0 if probe.held else 60.0)) <= 0.1
    assert result.atom_steps == pytest.approx(sum(
        max(p.atom_steps for p in result.probes if p.run_id == run_id) for run_id in {p.run_id for p in result.probes}))
