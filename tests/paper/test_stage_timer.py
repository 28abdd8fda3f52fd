"""timing.json of `lmpgran reproduce`: a stage's wall time is kept when the invocation ends, fails, or
is killed in it."""

import json
import signal
import subprocess
import sys
import time

import pytest

from lmpgran.paper.reproduce import TIMING_FILE, StageTimer


def _invocations(directory):
    return json.loads((directory / TIMING_FILE).read_text())["invocations"]


def test_stages_are_recorded_and_invocations_appended(tmp_path):
    for _ in range(2):
        timer = StageTimer(tmp_path, "run", 2)
        with timer.stage("calibrations"):
            time.sleep(0.2)
    first, second = _invocations(tmp_path)
    assert 0.2 <= first["stages"]["calibrations"] < 5 and "unfinished_stage" not in first
    assert second["total_s"] == second["stages"]["calibrations"]


def test_a_failed_stage_keeps_its_time_and_says_where_it_stopped(tmp_path):
    timer = StageTimer(tmp_path, "run", 2)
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
    code = ("import time, sys\nfrom pathlib import Path\nfrom lmpgran.paper.reproduce import StageTimer\n"
            "timer = StageTimer(Path(sys.argv[1]), 'run', 2, heartbeat=0.1)\n"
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
