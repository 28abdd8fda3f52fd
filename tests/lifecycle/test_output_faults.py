"""Writes of a run's output that fail: a file past the size limit (``ulimit -f``), a torn or missing
output.  Such a run is failed with the reason named, never complete, and resumes without a gap."""

import errno
import os
import subprocess
import sys

import numpy as np
import pytest

from lmpgran.errors import RunOutputError
from lmpgran.io import dumps, insitu
from lmpgran.lifecycle import rundir, runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

#: a small bed sampled every step (a series line of ~80 bytes per step)
FLAGS = ["--width", "3", "--bed-height", "6", "--k", "500", "--gravity", "0.05", "--restart-interval", "1",
         "--sample-interval", "0.002", "--profile-interval", "0"]


@pytest.mark.parametrize("engine,limit_kib,run_time,refusal", [
    # MPI's start-up in LAMMPS needs a 4 MiB shared-memory file: a limit above it, a series beyond it
    pytest.param("python", 4400, 150, "series.dat: its last whole sample is at step", id="python",
                 marks=pytest.mark.lammps),
    pytest.param("lmp", 4400, 150, "series.dat: its last whole sample is at step", id="lmp", marks=pytest.mark.lammps),
    # the NumPy engine writes the series itself: Python's write raises the EFBIG
    pytest.param("reference", 100, 6, "-reference: File too large: a file reached the file size limit", id="reference"),
])
def test_a_series_cut_by_the_file_size_limit_fails_the_run_which_then_resumes_without_a_gap(
        tmp_path, engine, limit_kib, run_time, refusal):
    """Under ``ulimit -f`` the series stops short: the run is failed, one error line names the limit,
    and the same command without the limit completes it with every sample from 0 to the end step."""
    command = " ".join([sys.executable, "-m", "lmpgran.cli", "run", "--no-progress", "--engine", engine, *FLAGS,
                        "--run-time", str(run_time)])
    limited = subprocess.run(["bash", "-c", f"ulimit -f {limit_kib}; exec {command}"], cwd=tmp_path,
                             capture_output=True, text=True, timeout=120)
    assert limited.returncode == 2, limited.stderr
    lines = limited.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("lmpgran: error: "), limited.stderr
    assert refusal in lines[0] and f"a file reached the file size limit of {limit_kib * 1024} bytes" in lines[0]
    run_dir = RunDirectory(next((tmp_path / "runs").iterdir()))
    status = run_dir.status()
    assert status["state"] == "failed" and "file size limit" in status["error"]
    assert not (run_dir / "manifest.json").exists()

    again = subprocess.run(command.split(), cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert run_dir.status()["state"] == "complete"
    steps = run_dir.series_columns(cache=False)["step"]
    np.testing.assert_array_equal(steps, np.arange(run_dir.params().n_steps + 1))


def _params(**changes) -> SimulationParams:
    return SimulationParams(width=3.0, bed_height=6.0, k=500.0, gravity=0.05, run_time=1.0,
                            sample_interval=0.1, **changes)


def test_a_profile_sample_cut_short_is_a_short_output_though_the_series_is_whole(tmp_path):
    """The check looks at every output: a profile whose last sample lacks rows stops at the sample before."""
    params = _params(profile_interval=0.1)
    every, end = params.sample_every, params.n_steps
    steps = range(0, end + 1, every)
    (tmp_path / "series.dat").write_text("".join(insitu.format_series_row(s, 1, 1, 1, 1, 0) for s in steps))
    profile = "".join(f"{s} 2 18\n  1 1 0.5 9 0.1\n  2 2 1.5 9 0.1\n" for s in steps)
    (tmp_path / "profile.dat").write_text(profile.removesuffix("  2 2 1.5 9 0.1\n"))
    run_dir = RunDirectory(tmp_path)
    last_whole = steps[-2]
    assert run_dir.short_output(params, end) == (tmp_path / "profile.dat", last_whole, steps[-1])
    assert run_dir.short_output(params, steps[-1] - 1) is None        # whole up to the sample before
    with pytest.raises(RunOutputError, match=rf"profile.dat: its last whole sample is at step {last_whole}, "
                                             rf"short of the run's end step {end}"):
        run_dir.check_outputs(params, end)


def test_a_missing_series_is_not_written(tmp_path):
    """An engine that ends without writing a series (a launcher that is not LAMMPS) fails the check."""
    with pytest.raises(RunOutputError, match="series.dat: not written, short of the run's end step"):
        RunDirectory(tmp_path).check_outputs(_params(), _params().n_steps)


def test_the_last_whole_frame_of_a_dump_is_found_beyond_the_first_tail_read(tmp_path):
    """A frame longer than insitu.TAIL_BYTES is found whole; torn, the frame before it is the last."""
    params = _params()
    n_atoms = insitu.TAIL_BYTES // 20          # atom lines of > 20 bytes each: a frame past the first read
    positions, velocities = np.full((n_atoms, 2), 1.5), np.full((n_atoms, 2), 0.25)
    path = tmp_path / "dump.lammpstrj"
    for step in (0, 100):
        dumps.append_frame(path, step, positions, velocities, params)
    assert dumps.last_frame_step(path) == 100
    with open(path, "r+b") as fh:
        fh.truncate(os.path.getsize(path) - 10)
    assert dumps.last_frame_step(path) == 0


def test_a_series_cut_short_on_a_full_disk_says_so(tmp_path, monkeypatch):
    """The reason named follows the file system: no space left (ENOSPC) says the disk is full."""
    params = _params()
    (tmp_path / "series.dat").write_text(insitu.format_series_row(0, 1, 1, 1, 1, 0))
    free = os.statvfs(tmp_path)
    full = os.statvfs_result((free.f_bsize, free.f_frsize, free.f_blocks, 0, 0, free.f_files, free.f_ffree,
                              free.f_favail, free.f_flag, free.f_namemax))
    monkeypatch.setattr(rundir.os, "statvfs", lambda path: full)
    with pytest.raises(RunOutputError, match=r"series.dat: its last whole sample is at step 0, .*: the file system "
                                             r"of the run is full or over quota \(0 bytes free\); free space, then "
                                             r"run the same command again"):
        RunDirectory(tmp_path).check_outputs(params, params.n_steps)


def test_a_manifest_that_cannot_be_written_fails_the_run_in_one_line(tmp_path, monkeypatch):
    """A full disk at the run's end (the manifest) is a RunOutputError naming it, and the run is not complete."""
    def full(self, manifest):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self / "manifest.json"))

    monkeypatch.setattr(RunDirectory, "write_manifest", full)
    params = _params()
    with pytest.raises(RunOutputError) as refused:
        runner.run(params, tmp_path, engine="reference", progress=False)
    message = str(refused.value)
    assert len(message.splitlines()) == 1
    assert message.startswith(f"{tmp_path / (params.run_id + '-reference')}/manifest.json: No space left on device: "
                              "the file system of the run is full or over quota")
    status = RunDirectory.for_params(params, tmp_path, engine="reference").status()
    assert status["state"] == "failed" and status["error"] == message
