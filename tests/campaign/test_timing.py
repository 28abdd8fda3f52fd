"""timing.json of every study stage (lmpgran.campaign.store.Timing): a stage's wall time is kept when
the invocation ends, fails, or is killed in it; tasks and atom-steps are counted per kind of run; a
study's record from before the stages were kept is read as one stage."""

import json
import signal
import subprocess
import sys
import time

import pytest

from lmpgran.campaign.store import TIMING_FILE, Timing, read_timing
from lmpgran.errors import InputFileError

FIX = "delete it"


def _invocations(directory):
    return json.loads((directory / TIMING_FILE).read_text())["invocations"]


def test_stages_are_recorded_and_invocations_appended(tmp_path):
    for _ in range(2):
        timer = Timing(tmp_path, "run", 2, FIX)
        with timer.stage("calibrations"):
            time.sleep(0.2)
    first, second = _invocations(tmp_path)
    assert 0.2 <= first["stages"]["calibrations"] < 5 and "unfinished_stage" not in first
    assert second["total_s"] == second["stages"]["calibrations"]
    assert read_timing(tmp_path / TIMING_FILE, FIX)["total_s"] == pytest.approx(first["total_s"] + second["total_s"],
                                                                                 abs=0.11)


def test_a_failed_stage_keeps_its_time_and_says_where_it_stopped(tmp_path):
    timer = Timing(tmp_path, "run", 2, FIX)
    with timer.stage("transition"):
        pass
    with pytest.raises(RuntimeError), timer.stage("search"):
        time.sleep(0.1)
        raise RuntimeError("a worker died")
    (record,) = _invocations(tmp_path)
    assert record["unfinished_stage"] == "search" and record["stages"]["search"] >= 0.1
    assert set(record["stages"]) == {"transition", "search"}


def test_a_killed_invocation_keeps_its_stage_time_to_the_last_heartbeat(tmp_path):
    # SIGKILL: no finally runs; only the heartbeats (every 0.1 s here) have written the stage
    code = ("import time, sys\nfrom pathlib import Path\nfrom lmpgran.campaign.store import Timing\n"
            "timer = Timing(Path(sys.argv[1]), 'run', 2, 'delete it', heartbeat=0.1)\n"
            "with timer.stage('search'):\n    print('in', flush=True)\n    time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True,
                             cwd=tmp_path)
    assert child.stdout.readline() == "in\n"
    time.sleep(1.0)
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=10)
    (record,) = _invocations(tmp_path)
    assert record["unfinished_stage"] == "search"
    assert 0.8 <= record["stages"]["search"] <= 2.0      # killed 1 s in; heartbeats 0.1 s apart, slack for load


def test_tasks_and_atom_steps_are_counted_by_kind_of_run(tmp_path):
    """A made-up ledger of atom-steps: 100 calibration ones before the invocation, then 50 width ones
    and one wave directory; the invocation records what it added, the file what there is in all."""
    spent = {"calibration": 100.0, "width": 0.0}
    timer = Timing(tmp_path, "local", 2, FIX, spent=lambda: dict(spent))
    with timer.stage("search"):
        spent["width"] = 50.0
        (tmp_path / "waves" / "0").mkdir(parents=True)
        timer.count("width")
    record = json.loads((tmp_path / TIMING_FILE).read_text())
    (invocation,) = record["invocations"]
    assert invocation["tasks"] == {"calibration": 0, "width": 1} and invocation["waves"] == 1
    assert invocation["atom_steps"] == {"calibration": 0.0, "width": 50.0}
    assert record["atom_steps"] == {"calibration": 100.0, "width": 50.0}


def test_a_study_record_from_before_the_stages_reads_as_one_search_stage(tmp_path):
    old = {"invocations": [{"started": "2026-12-20 10:00:00", "mode": "local", "workers": 2, "wall_time_s": 120.5,
                            "tasks": {"width": 3}, "atom_steps": {"width": 1e9}, "waves": 0}],
           "total_wall_time_s": 120.5, "atom_steps": {"width": 1e9}}
    (tmp_path / TIMING_FILE).write_text(json.dumps(old))
    record = read_timing(tmp_path / TIMING_FILE, FIX)
    assert record["invocations"][0]["stages"] == {"search": 120.5} and record["total_s"] == 120.5
    with Timing(tmp_path, "local", 2, FIX).stage("search"):          # appends to it
        pass
    first, second = _invocations(tmp_path)
    assert first["stages"] == {"search": 120.5} and "search" in second["stages"]


def test_a_record_that_is_not_a_timing_record_is_refused_naming_the_field(tmp_path):
    (tmp_path / TIMING_FILE).write_text(json.dumps({"invocations": [{"started": 3}]}))
    with pytest.raises(InputFileError, match=r"timing.json: 'invocations\[0\].started' is the int 3"):
        Timing(tmp_path, "run", 2, FIX)
