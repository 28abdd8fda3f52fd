"""Sweep files refused before any point is built: point count, section types, calibration tables."""

import time

import pytest

from lmpgran.campaign import calibrate
from lmpgran.campaign.sweep import DEFAULT_MAX_POINTS, MAX_POINTS_VARIABLE, Sweep
from lmpgran.errors import CalibrationError, ParameterError, SweepError
from lmpgran.model.params import SimulationParams


def test_a_grid_of_nine_million_points_is_refused_at_once():
    widths = ", ".join(str(9.0 + i) for i in range(3000))
    etas = ", ".join(str(0.001 * (i + 1)) for i in range(3000))
    text = f"[grid]\nwidth = [{widths}]\neta = [{etas}]\n"
    started = time.perf_counter()
    with pytest.raises(SweepError, match="9000000 points .3000 width x 3000 eta.: expected at most 10000"):
        Sweep.from_text(text)
    assert time.perf_counter() - started < 0.5


def test_the_point_limit_is_the_environment_variable(monkeypatch):
    text = "[base]\nrun_time = 1.0\n[grid]\nwidth = [9, 10]\nseed = [1, 2]\n"
    assert len(Sweep.from_text(text).points) == 4 <= DEFAULT_MAX_POINTS
    monkeypatch.setenv(MAX_POINTS_VARIABLE, "3")
    with pytest.raises(SweepError, match="4 points"):
        Sweep.from_text(text)
    monkeypatch.setenv(MAX_POINTS_VARIABLE, "zero")
    with pytest.raises(ParameterError, match=MAX_POINTS_VARIABLE):
        Sweep.from_text(text)


@pytest.mark.parametrize("text,message", [
    ("base = 5\n", "base = 5: expected a table"),
    ('grid = "x"\n', "grid = 'x': expected a table"),
    ("calibration = 5\n", "calibration = 5: expected a table"),
    ("[calibration]\ntable = 5\n", "table = 5: expected the path"),
    ('[calibration]\ncm = "60"\n', "'cm' = '60' is refused: expected a number > 0"),
    ("[calibration]\ncm = nan\n", "'cm' = nan"),
    ("[calibration]\ncm = 60\ncm_ratio = 2\n", "'cm_ratio' = 2 is refused: expected no value beside cm"),
    ("[calibration]\ntarget_cm = 60\n", "'target_cm' = 60 is refused: expected the calibration rule's own name, 'cm'"),
    ('name = "x\\n"\n', r"name = 'x\\n'"),
    ('name = "a/b"\n', "name = 'a/b'"),
])
def test_sections_of_the_wrong_type_are_refused_by_name(text, message):
    with pytest.raises(SweepError, match=message.replace("(", r"\(").replace("[", r"\[")):
        Sweep.from_text(text, source="s.toml")


@pytest.mark.parametrize("table,message", [
    (b"\x89PNG\r\n\x1a\n\x00\x00", "cannot be read as CSV"),
    (b"eta,bed_height\n1,2\n", "column 'k' is missing"),
    (b"a,b\n1,2\n3,4,5,6\n", "cannot be read as CSV .Error tokenizing data"),
    ("".join(f"{c}," for c in calibrate.TABLE_COLUMNS).encode() + b"x\n" + b"y," * 9 + b"1\n",
     "column 'eta' is of type .*, expected numbers"),
])
def test_a_garbage_calibration_table_is_refused_by_name(tmp_path, table, message):
    path = tmp_path / "calibrations.csv"
    path.write_bytes(table)
    with pytest.raises(CalibrationError, match=message):
        calibrate.lookup_gravity(path, SimulationParams())
    with pytest.raises(CalibrationError, match=str(path)):
        calibrate.check_table_path(path)
    text = f'[base]\ngravity = "calibrated"\n[calibration]\ntable = "{path}"\n'
    with pytest.raises(SweepError, match=f"grid point 0 .base only.: calibration table {path}"):
        Sweep.from_text(text)


def test_a_table_that_is_a_directory_is_refused_before_any_probe(tmp_path, monkeypatch):
    def no_probe(*args, **kwargs):
        raise AssertionError("a probe ran")
    monkeypatch.setattr(calibrate, "run_probe", no_probe)
    with pytest.raises(CalibrationError, match="is not a file"):
        calibrate.calibrate(SimulationParams(), table=tmp_path, runs_root=tmp_path / "runs")
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(CalibrationError, match="cannot be created"):
        calibrate.calibrate(SimulationParams(), table=blocker / "t.csv", runs_root=tmp_path / "runs")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
