"""Ctrl-C (SIGINT) of `lmpgran sweep run` and `lmpgran boundary`: the first starts no further run and
lets the running one end, the second stops that one too (marked interrupted by its own process);
the same command then completes the work."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lmpgran.campaign import boundary
from lmpgran.campaign.stopping import StoppingRule
from lmpgran.lifecycle.rundir import RunDirectory

# 45 disks, 400 tau: a run of a few seconds, long enough to be caught running
SWEEP = """name = "sigint"
[base]
width = 9
bed_height = 5
run_time = 400.0
restart_interval = 2.0
sample_interval = 0.1
[grid]
seed = [1, 2, 3]
"""


def _start(command: list[str], cwd: Path, log: Path) -> subprocess.Popen:
    # a session of its own, as a terminal's job: the signal goes to the lmpgran process only; and
    # SIGINT's default action, as a terminal's job has it (a suite started as a background job,
    # e.g. `nohup ... &`, passes SIGINT on ignored, and Python then keeps ignoring it)
    return subprocess.Popen(command, stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True,
                            cwd=cwd, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _first_running(runs: Path, proc: subprocess.Popen, log: Path) -> RunDirectory:
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        for status in runs.glob("*/status.json"):
            try:
                if json.loads(status.read_text()).get("state") == "running":
                    return RunDirectory(status.parent)
            except ValueError:                 # being rewritten
                pass
        time.sleep(0.02)
    raise AssertionError("no run was caught running: " + log.read_text()[-2000:])


def _status_times(runs: Path) -> dict[str, int]:
    return {p.parent.name: p.stat().st_mtime_ns for p in runs.glob("*/status.json")}


@pytest.mark.lammps
@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_of_a_sweep_starts_nothing_more_and_the_rerun_completes_it(tmp_path, presses):
    """One worker, three points: Ctrl-C while the first runs.  Once: it runs to its end and the other two
    never start (no status.json).  Twice: it is stopped and marked interrupted by its own process.
    Exit 130 either way; the same command then completes all three."""
    (tmp_path / "sweep.toml").write_text(SWEEP)
    command = [sys.executable, "-m", "lmpgran.cli", "sweep", "run", "sweep.toml", "--sweeps-root", str(tmp_path),
               "--workers", "1", "--no-progress"]
    log = tmp_path / "first.log"
    proc = _start(command, tmp_path, log)
    runs = tmp_path / "sigint" / "runs"
    running = _first_running(runs, proc, log)
    proc.send_signal(signal.SIGINT)
    if presses == 2:
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=120) == 130, log.read_text()[-2000:]
    assert "interrupted" in log.read_text()
    assert sorted(p.parent.name for p in runs.glob("*/status.json")) == [running.path.name]
    status = running.status()
    if presses == 1:
        assert status["state"] == "complete"
    else:
        assert status["state"] == "interrupted" and "note" not in status and not running.is_locked()
    again = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    assert [RunDirectory(d).status()["state"] for d in sorted(runs.iterdir())] == ["complete"] * 3


@pytest.mark.lammps
def test_ctrl_c_of_a_boundary_study_starts_nothing_more_and_the_rerun_completes_it(tmp_path):
    """One worker, a line at a given g (no calibration): Ctrl-C while a width's run runs; it ends its
    segment, no other run starts after the signal (no status.json written after it but that run's),
    exit 130; the same command then finishes the study."""
    study = boundary.Study(name="sigint", lines=((10.0, 2.0),), base={"sample_interval": 0.1,
                           "restart_interval": 10.0}, narrow_width=3.0, cm_ratio=1.0, given_gravity=((10.0, 2.0, 0.3),),
                           min_width=2.0, max_width=14.0, segment_time=20.0, cap_time=1200.0,
                           rule=StoppingRule(transient_time=10.0, min_time=1000.0, rel_error=0.5))
    path = tmp_path / "study.toml"
    path.write_text(boundary.study_toml(study))
    command = [sys.executable, "-m", "lmpgran.cli", "boundary", str(path), "--root", str(tmp_path), "--workers", "1"]
    log = tmp_path / "first.log"
    proc = _start(command, tmp_path, log)
    runs = tmp_path / "sigint" / "runs"
    running = _first_running(runs, proc, log)
    before = _status_times(runs)
    signalled = time.time_ns()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=300) == 130, log.read_text()[-2000:]
    after = _status_times(runs)
    late = {name for name, mtime in after.items() if mtime > signalled and name != running.path.name}
    assert not late and set(after) == set(before), (before, after)
    assert running.status()["state"] in ("stopped", "complete") and not running.is_locked()
    again = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert again.returncode in (0, 1), again.stdout[-2000:] + again.stderr[-2000:]
    assert json.loads((tmp_path / "sigint" / "boundary.json").read_text())["lines"][0]["done"]
