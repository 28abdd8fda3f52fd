"""The lmp engine's LAMMPS processes end with lmpgran, and never share a run with a second one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

#: a fluidised narrow pipe: ~3-5 s of LAMMPS at N = 90, restarts every ~0.3 s
VALUES = dict(width=6.0, bed_height=15.0, gravity=0.05, run_time=300.0, restart_interval=20.0, sample_interval=0.5)

_RUN = """
from lmpgran.lifecycle import runner
from lmpgran.model.params import SimulationParams
runner.run(SimulationParams(**{values!r}), {root!r}, engine="lmp", n_procs={n_procs}, progress=False)
"""


def processes_in(directory: Path) -> list[int]:
    """PIDs of the processes whose working directory is ``directory`` (LAMMPS runs inside its run directory)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if Path(os.readlink(entry / "cwd")) == directory:
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def start_and_wait_for_lammps(tmp_path: Path, n_procs: int, values: dict = VALUES) -> tuple[subprocess.Popen,
                                                                                             RunDirectory]:
    params = SimulationParams(**values)
    root = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-c", _RUN.format(values=values, root=str(root), n_procs=n_procs)],
                            cwd=tmp_path)
    run_dir = RunDirectory.for_params(params, root)
    deadline = time.time() + 120
    while len(run_dir.restart_files()) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be stopped"
    assert processes_in(run_dir.path), "no LAMMPS process runs in the run directory"
    return proc, run_dir


def wait_until_gone(directory: Path, seconds: float = 30.0) -> list[int]:
    deadline = time.time() + seconds
    while processes_in(directory) and time.time() < deadline:
        time.sleep(0.1)
    return processes_in(directory)


@pytest.mark.parametrize("n_procs", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_kill_9_of_lmpgran_leaves_no_lammps_and_the_rerun_resumes(tmp_path, n_procs):
    proc, run_dir = start_and_wait_for_lammps(tmp_path, n_procs)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert wait_until_gone(run_dir.path) == []          # the kernel's parent-death signal ended them
    deadline = time.time() + 30                        # a child in exit may still hold the lock a moment
    while run_dir.is_locked() and time.time() < deadline:
        time.sleep(0.1)
    assert run_dir.status()["state"] == "interrupted"   # status.json says running; nobody holds the lock
    params = SimulationParams(**VALUES)
    resumed = runner.run(params, tmp_path / "runs", engine="lmp", n_procs=n_procs, progress=False)
    assert not resumed.already_done and resumed.steps_done < params.n_steps
    restart_step = params.n_steps - resumed.steps_done
    straight = runner.run(params, tmp_path / "straight", engine="lmp", n_procs=n_procs, progress=False)
    series, reference = run_dir.series(), straight.run_dir.series()
    pd.testing.assert_frame_equal(series[series["step"] < restart_step],
                                  reference[reference["step"] < restart_step], check_exact=True)
    assert series["step"].iloc[-1] == reference["step"].iloc[-1]


def test_sigterm_marks_the_run_interrupted_and_ends_lammps(tmp_path):
    proc, run_dir = start_and_wait_for_lammps(tmp_path, 1)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) != 0
    assert wait_until_gone(run_dir.path) == []
    assert json.loads((run_dir / "status.json").read_text())["state"] == "interrupted"


def test_a_second_process_is_refused_while_lammps_lives(tmp_path):
    long = dict(VALUES, run_time=30000.0)      # minutes: it cannot finish while the second one starts
    proc, run_dir = start_and_wait_for_lammps(tmp_path, 1, long)
    try:
        second = subprocess.run([sys.executable, "-c", _RUN.format(values=long, root=str(tmp_path / "runs"),
                                                                  n_procs=1)],
                                cwd=tmp_path, capture_output=True, text=True, timeout=60)
        assert second.returncode != 0 and "being run by another process" in second.stderr
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)


_POOL = """
import os, time
from lmpgran.lifecycle.workers import worker_pool

def sleep_and_tell(path):
    with open(path, "w") as f:
        f.write(str(os.getpid()))
    time.sleep(120)

if __name__ == "__main__":
    with worker_pool(1) as pool:
        pool.submit(sleep_and_tell, {path!r}).result()
"""


def test_a_worker_of_a_pool_dies_with_its_parent_even_when_that_is_killed_outright(tmp_path):
    """kill -9 of the process that made a worker_pool: its worker gets SIGTERM from the kernel and ends."""
    script, pid_file = tmp_path / "pool.py", tmp_path / "worker.pid"
    script.write_text(_POOL.format(path=str(pid_file)))
    parent = subprocess.Popen([sys.executable, str(script)], cwd=tmp_path)
    deadline = time.time() + 60
    while not (pid_file.exists() and pid_file.read_text()) and time.time() < deadline:
        time.sleep(0.05)
    worker = int(pid_file.read_text())
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.time() + 20
    while _alive(worker) and time.time() < deadline:
        time.sleep(0.1)
    assert not _alive(worker), "the worker outlived its killed parent"


def _alive(pid: int) -> bool:
    """Whether ``pid`` is a live (not zombie) process."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except FileNotFoundError:
        return False
