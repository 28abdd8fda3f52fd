"""`lmpgran reproduce --plan`: each stage's atom-steps and critical path, counted here by hand from
the smoke preset's own settings (disks x steps of the runs the stages' rules ask for)."""

import math

import pytest

from lmpgran import cli
from lmpgran.model.params import SimulationParams
from lmpgran.paper import plan, reproduce

SMOKE = reproduce.PRESETS["smoke"]


def _steps(width: float, b: float, eta: float, run_time: float) -> float:
    """Disks x steps of one narrow-pipe run of the smoke preset [-]."""
    params = SimulationParams(width=width, bed_height=b, eta=eta, k=SMOKE.k, run_time=run_time)
    return params.n_disks * params.n_steps


def test_the_calibration_stage_counts_two_probes_and_one_held_run_per_b_eta(tmp_path):
    preset, _ = plan._sweep_etas(SMOKE, tmp_path / "smoke")       # no eta* measured: the bracket's middle
    (b, low, high), = SMOKE.transition.start_brackets
    assert preset.etas_for(b) == tuple(sorted(float(f"{m * math.sqrt(low * high):.3g}") for m in SMOKE.eta_multiples))
    probe = SMOKE.calibration_transient + SMOKE.calibration_average
    chains = [2 * _steps(SMOKE.narrow_width, b, eta, probe) + _steps(SMOKE.narrow_width, b, eta, SMOKE.run_time)
              for eta in preset.etas_for(b)]
    stage = plan.calibration_stage(preset)
    assert stage["atom_steps"] == pytest.approx(sum(chains))
    assert stage["critical_path_atom_steps"] == pytest.approx(max(chains))
    assert stage["most_atom_steps"] >= stage["atom_steps"]


def test_the_transition_stage_counts_its_rounds_of_points(tmp_path):
    """Smoke: bracket [2, 10], tolerance 1 (a factor 2), 2 etas a round: log(10/2) / log 2 = 2.32, so
    one k-section round (3 parts of 5^(1/3) = 1.71 < 2) after the ends: 4 points, 2 rounds."""
    settings = SMOKE.transition
    (b, low, high), = settings.start_brackets
    probe = sum(settings.calibration_times)
    held = settings.transient_time + settings.average_time
    chain = 2 * _steps(SMOKE.narrow_width, b, high, probe) + _steps(SMOKE.narrow_width, b, high, held)
    stage = plan.transition_stage(SMOKE)
    assert stage["critical_path_atom_steps"] == pytest.approx(2 * chain)
    assert stage["atom_steps"] == pytest.approx(4 * chain)


def test_wall_time_is_the_larger_of_work_over_cores_and_the_critical_path(tmp_path):
    for cores in (1, 10_000):
        record = plan.plan(SMOKE, tmp_path, cores)
        for stage in record["stages"].values():
            expected = max(stage["atom_steps"] / cores, stage["critical_path_atom_steps"]) / record["throughput"]
            assert stage["wall_s"] == pytest.approx(expected)
        assert record["wall_s"] == pytest.approx(sum(s["wall_s"] for s in record["stages"].values()))
    assert record["wall_s"] == pytest.approx(record["critical_path_s"])         # 10 000 cores: the path alone


def test_the_plan_is_printed_and_nothing_is_written(tmp_path, capsys):
    assert cli.main(["reproduce", "--smoke", "--plan", "--workers", "4", "--root", str(tmp_path / "r")]) == 0
    text = capsys.readouterr().out
    assert "plan of preset smoke on 4 cores" in text and "calibrations" in text and "critical path" in text
    assert not (tmp_path / "r").exists()
    assert cli.main(["reproduce", "--smoke", "--plan", "--workers", "0"]) == 2
