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


def test_calibration_refuses_a_wide_pipe_and_a_bad_target():
    with pytest.raises(calibrate.CalibrationError, match="not narrow"):
        calibrate.calibrate(SimulationParams(width=40.0, bed_height=30.0))
    for bad in (dict(target_cm=-1.0), dict(target_cm=float("nan")), dict(tolerance=0.0), dict(max_probes=1),
                dict(average_time=0.0), dict(g_start=-0.1)):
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
