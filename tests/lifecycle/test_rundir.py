"""Every file of a run directory is read through one checked path; no LAMMPS needed.

A corrupt or inconsistent file raises RunDirectoryError naming the file and what to do; a
torn last line (a crash while writing) is tolerated and dropped on resume.
"""

import json

import pytest

from lmpgran.errors import RunDirectoryError
from lmpgran.io import insitu
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

PARAMS = SimulationParams(width=6.0, bed_height=6.0, gravity=0.05, run_time=1.0)


@pytest.fixture
def run_dir(tmp_path):
    run_dir = RunDirectory.for_params(PARAMS, tmp_path)
    run_dir.write_params(PARAMS)
    return run_dir


@pytest.mark.parametrize("text", [b"{not json", b"[]", b"{}", b'{"state": 3}', b"\xff\xfe\x00", b""])
def test_corrupt_status_is_named(run_dir, text):
    (run_dir / "status.json").write_bytes(text)
    with pytest.raises(RunDirectoryError, match="status.json"):
        run_dir.status()


@pytest.mark.parametrize("text", [b"garbage", b"[1, 2]"])
def test_corrupt_manifest_is_named(run_dir, text):
    (run_dir / "manifest.json").write_bytes(text)
    with pytest.raises(RunDirectoryError, match="manifest.json.*delete the run directory"):
        run_dir.manifest()


def test_hand_edited_params_are_refused(run_dir):
    """params.json edited from width 6 to 20: its parameters no longer have the recorded run id."""
    path = run_dir / "params.json"
    data = json.loads(path.read_text())
    data["params"]["width"] = 20.0
    path.write_text(json.dumps(data))
    with pytest.raises(RunDirectoryError, match="was edited after the run started"):
        run_dir.params()


def test_params_of_another_run_are_refused_by_the_directory_name(tmp_path):
    other = SimulationParams(width=7.0, bed_height=6.0, gravity=0.05, run_time=1.0)
    misplaced = RunDirectory(tmp_path / PARAMS.run_id)
    misplaced.path.mkdir()
    (misplaced / "params.json").write_text(json.dumps({"params": other.to_dict()}))
    with pytest.raises(RunDirectoryError, match="the directory's name says " + PARAMS.run_id):
        misplaced.params()


def test_any_directory_name_holds_consistent_params(tmp_path):
    """``lmpgran render -o mydeck/`` writes params.json into a directory of any name."""
    named = RunDirectory(tmp_path / "mydeck")
    named.write_params(PARAMS)
    assert named.params() == PARAMS


def test_stale_running_status_reads_as_interrupted(run_dir):
    run_dir.set_status("running", step=100, engine="python")
    assert run_dir.status()["state"] == "interrupted"
    with run_dir.lock():
        assert run_dir.status()["state"] == "running"       # held: a live run


def test_garbage_series_line_is_named_and_a_torn_last_line_dropped(run_dir):
    series = run_dir / "series.dat"
    rows = [insitu.format_series_row(step, 0.1, 0.01, 3.0, 1.0, 0) for step in (0, 10, 20)]
    series.write_text(insitu.SERIES_HEADER + "".join(rows) + "30 0.1 0.0")       # torn: no newline
    assert run_dir.series()["step"].tolist() == [0, 10, 20]
    run_dir.truncate_outputs(before_step=20)
    assert series.read_text() == insitu.SERIES_HEADER + "".join(rows[:2])
    series.write_text(insitu.SERIES_HEADER + rows[0] + "garbage line here\n" + rows[1])
    with pytest.raises(RunDirectoryError, match="line 3 .* is not a sample"):
        run_dir.series()
    with pytest.raises(RunDirectoryError, match="cannot resume"):
        run_dir.truncate_outputs(before_step=10)


def test_empty_or_truncated_series_files_are_named(run_dir):
    (run_dir / "series.dat").write_text(insitu.SERIES_HEADER)
    with pytest.raises(RunDirectoryError, match="no samples yet"):
        run_dir.series()
    (run_dir / "series.parquet").write_bytes(b"PAR1 not really")
    with pytest.raises(RunDirectoryError, match="series.parquet: unreadable"):
        run_dir.series()
