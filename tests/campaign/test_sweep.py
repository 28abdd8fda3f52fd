"""Local sweeps: grid expansion and validation, parallel runs, reruns, failures, crashed workers."""

import os
import signal
import threading
import time
import tomllib
from pathlib import Path

import pandas as pd

import pytest

from lmpgran.campaign import executors, sweep
from lmpgran.campaign.sweep import Sweep, SweepError
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

#: tiny runs: 45 disks, 2 tau (4026 steps), well under a second each
TINY = """
[base]
width = 9
bed_height = 5
run_time = 2.0
"""


def _tree_mtimes(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


def test_grid_is_the_cartesian_product_in_grid_order():
    s = Sweep.from_text(TINY + "[grid]\neta = [0.25, 1]\nseed = [1, 2, 3]\n")
    assert len(s.points) == 6 and s.swept == ["eta", "seed"]
    assert [(p.eta, p.seed) for p in s.points] == [(0.25, 1), (0.25, 2), (0.25, 3), (1.0, 1), (1.0, 2), (1.0, 3)]
    assert s.points[4] == SimulationParams(width=9, bed_height=5, run_time=2.0, eta=1.0, seed=2)
    assert s.points_frame()["run_id"].tolist() == [p.run_id for p in s.points]
    assert len(s.name) == 12 and Sweep.from_text(s.text).name == s.name        # the name is a hash of the points


@pytest.mark.parametrize("grid, message", [
    ("eta = [0.25, -1.0]", r"grid point 1 \(eta=-1.0\): parameter 'eta' = -1.0 is refused"),
    ("seed = [1]\nk = [8000, 0]", r"grid point 1 \(seed=1, k=0\): parameter 'k' = 0.0 is refused"),
    ("etta = [1.0]", r"grid point 0 \(etta=1.0\): parameter 'etta' .* one of the known parameters"),
    ("eta = 1.0", r"\[grid\] eta = 1.0: expected a non-empty list"),
    ("eta = [1, 1.0]", r"grid points 0 and 1 .* same parameter set"),
    ("bed_height = [5, 6]", r"'bed_height' is in both \[base\] and \[grid\]"),
])
def test_bad_grid_is_refused_before_anything_runs(tmp_path, monkeypatch, grid, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text(TINY + "[grid]\n" + grid + "\n")
    with pytest.raises(SweepError, match=message):
        sweep.run_sweep(Sweep.from_toml(tmp_path / "bad.toml"), tmp_path / "sweeps")
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]


def test_local_sweep_completes_and_a_rerun_does_nothing(tmp_path):
    s = Sweep.from_text('name = "tiny"\n' + TINY + "[grid]\neta = [0.25, 1.0]\nseed = [1, 2]\n")
    summary = sweep.run_sweep(s, tmp_path, workers=2, progress=False)
    directory = tmp_path / "tiny"
    assert summary.columns.tolist() == ["point", "eta", "seed", "run_id", "status", "error",
                                        "cm_y_mean", "cm_y_std", "L_net_mean", "L_net_std",
                                        *sweep.ANALYSIS_COLUMNS, "analysis_error"]
    assert len(summary) == 4 and (summary["status"] == "complete").all() and summary["error"].isna().all()
    assert summary["run_id"].tolist() == [p.run_id for p in s.points]
    # 5 rows of disks resting at 0.5 .. 4.5 d: CM_y 2.5 d at rest, above that once driven
    assert summary["cm_y_mean"].between(2.5, 20).all() and (summary["L_net_mean"] > 0).all()
    pd.testing.assert_frame_equal(pd.read_parquet(directory / sweep.SUMMARY_FILE), summary)
    assert len(pd.read_csv(directory / sweep.SUMMARY_CSV)) == 4
    assert (directory / sweep.SWEEP_FILE).read_text() == s.text
    assert pd.read_csv(directory / sweep.POINTS_FILE)[["eta", "seed"]].values.tolist() == [
        [0.25, 1], [0.25, 2], [1.0, 1], [1.0, 2]]
    runs = _tree_mtimes(directory / "runs")
    assert {name.split("/")[0] for name in runs} == set(summary["run_id"])

    again = sweep.run_sweep(s, tmp_path, workers=2, progress=False)
    assert _tree_mtimes(directory / "runs") == runs          # nothing was run or rewritten
    pd.testing.assert_frame_equal(again, summary)


def test_failing_point_is_recorded_and_the_others_complete(tmp_path):
    """initial_velocity 1e4 d/tau moves disks ~5 d per step: LAMMPS stops with 'Lost atoms'."""
    s = Sweep.from_text(TINY + "[grid]\ninitial_velocity = [0.01, 1e4, 0.02]\n")
    summary = sweep.run_sweep(s, tmp_path, workers=2, progress=False)
    assert summary["status"].tolist() == ["complete", "failed", "complete"]
    assert "Lost atoms" in summary.loc[1, "error"] and summary.loc[[0, 2], "error"].isna().all()
    assert summary.loc[1, ["cm_y_mean", "L_net_mean"]].isna().all()
    assert summary.loc[[0, 2], "cm_y_mean"].notna().all()


def _worker_pids() -> list[int]:
    """PIDs of this process's multiprocessing spawn workers (not its resource tracker)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                status = (entry / "status").read_text()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if f"\nPPid:\t{os.getpid()}\n" in status and b"spawn_main" in cmdline:
                pids.append(int(entry.name))
    return pids


def test_crashed_worker_fails_its_point_only_and_a_rerun_resumes_it(tmp_path):
    """A worker killed mid-run: its point is failed, the next point still runs; a rerun resumes from a restart."""
    # 400 tau of 45 disks take ~2 s: the kill, ~50 ms after the first restart file, lands mid-run
    s = Sweep.from_text(TINY.replace("run_time = 2.0", "run_time = 400.0\nrestart_interval = 2.0")
                        + "[grid]\nseed = [1, 2]\n")
    first_run = tmp_path / s.name / "runs" / s.points[0].run_id
    result = {}
    thread = threading.Thread(target=lambda: result.update(
        summary=sweep.run_sweep(s, tmp_path, workers=1, progress=False)))
    thread.start()
    deadline = time.monotonic() + 60
    while not list(first_run.glob("restart.*.bin")) and time.monotonic() < deadline:
        time.sleep(0.05)
    (pid,) = _worker_pids()
    os.kill(pid, signal.SIGKILL)
    thread.join(120)
    summary = result["summary"]
    assert summary["status"].tolist() == ["failed", "complete"]
    assert summary.loc[0, "error"] == executors.WORKER_DIED

    summary = sweep.run_sweep(s, tmp_path, workers=1, progress=False)
    assert summary["status"].tolist() == ["complete", "complete"]
    assert (first_run / "in.resume.lammps").exists()
    series = RunDirectory(first_run).series()
    assert series["step"].is_monotonic_increasing and series["step"].iloc[-1] == s.points[0].n_steps - (
        s.points[0].n_steps % s.points[0].steps(s.points[0].sample_interval))


def test_calibrated_gravity_comes_from_the_table(tmp_path):
    """gravity = "calibrated": each point takes the g lmpgran calibrate stored for its (eta, b, k, V, d)."""
    from lmpgran.campaign import calibrate
    table = tmp_path / "calibrations.csv"
    for eta, g in ((0.25, 0.0021), (1.0, 0.0032)):
        key = {name: getattr(SimulationParams(eta=eta, bed_height=30.0), name) for name in calibrate.KEY_FIELDS}
        calibrate.append_to_table(calibrate.Calibration(key, 60.0, g, 60.0, 1.0, True, []), table)
    text = (f'[calibration]\ntable = "{table}"\n[base]\nbed_height = 30.0\ngravity = "calibrated"\n'
            "[grid]\neta = [0.25, 1.0]\nwidth = [9.0, 40.0]\n")
    swept = Sweep.from_text(text)
    assert [p.gravity for p in swept.points] == [0.0021, 0.0021, 0.0032, 0.0032]
    with pytest.raises(sweep.SweepError, match="no converged calibration"):
        Sweep.from_text(text.replace("eta = [0.25, 1.0]", "eta = [0.6]"))
    with pytest.raises(sweep.SweepError, match="run lmpgran calibrate"):
        Sweep.from_text(text.replace(str(table), str(tmp_path / "none.csv")))



def test_a_sweep_built_from_its_parts_writes_the_file_it_is_read_back_from():
    base, grid = {"width": 9, "bed_height": 5, "run_time": 2.0}, {"eta": (0.25, 1.0), "seed": [1, 2]}
    built = Sweep.from_grid("tiny", base, grid)
    assert tomllib.loads(built.text) == {"name": "tiny", "base": base, "grid": {"eta": [0.25, 1.0], "seed": [1, 2]}}
    assert Sweep.from_text(built.text) == built
    assert built.points == Sweep.from_text('name = "tiny"\n' + TINY + "[grid]\neta = [0.25, 1.0]\nseed = [1, 2]\n").points
    calibrated = Sweep.from_grid("tiny", base, grid, calibration={"table": "t.csv", "cm_ratio": 2.0})
    assert tomllib.loads(calibrated.text)["calibration"] == {"table": "t.csv", "cm_ratio": 2.0}
    with pytest.raises(SweepError, match=r"grid point 0 \(etta=1.0\): parameter 'etta'"):    # checked like a file
        Sweep.from_grid("tiny", base, {"etta": [1.0]})
    with pytest.raises(SweepError, match=r"\[base\] eta = \(0.25, 1.0\) is a list"):
        Sweep.from_grid("tiny", {**base, "eta": (0.25, 1.0)}, {"seed": [1]})
