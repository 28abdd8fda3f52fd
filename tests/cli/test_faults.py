"""Faults in the middle of a command (issue #23): a full disk (the file size limit, ``ulimit -f``)
during a study and during an analysis ends in a one-line refusal with the cut run failed and no
analysis left, never a complete result with lost data; ``reproduce --smoke`` killed with SIGKILL at
each of its stages, then run again, ends with the report of a run never killed.

Every command runs as a process in ``tmp_path`` (the installed package, as CI runs it).
"""

import json
import os
import re
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from lmpgran.campaign import boundary, store
from lmpgran.campaign.stopping import StoppingRule
from lmpgran.engines.lammps import restitution
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # runs LAMMPS

LMPGRAN = [sys.executable, "-m", "lmpgran.cli"]
#: a file size limit above the 4 MiB shared-memory file of MPI's start-up in LAMMPS [KiB]
LIMIT_KIB = 4400
#: one line at a given g, its widths sampled every 2e-3 tau: the first width's series (160 tau,
#: ~5 MB) passes the limit, the calibration and the narrow pipe are not run
CUT = boundary.Study(name="cut", lines=((6.0, 2.0),), given_gravity=((6.0, 2.0, 0.3),), narrow_width=3.0, cm_ratio=1.0,
                     base={"sample_interval": 0.002, "profile_interval": 0.0, "restart_interval": 10.0},
                     min_width=2.0, max_width=12.0, segment_time=20.0, cap_time=160.0,
                     rule=StoppingRule(transient_time=10.0, min_time=150.0, rel_error=0.5))


def _limited(kib: int):
    """A preexec_fn setting the file size limit of the child to ``kib`` KiB."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
    return limit


def _one_error_line(done: subprocess.CompletedProcess) -> str:
    """The one ``lmpgran: error:`` line of a refused command (exit 2; besides it, only notes)."""
    lines = done.stderr.splitlines()
    errors = [line for line in lines if line.startswith("lmpgran: error: ")]
    assert done.returncode == 2, done.stderr
    assert len(errors) == 1 and all(line in errors or line.startswith("lmpgran: note: ") for line in lines), done.stderr
    return errors[0]


def test_a_study_on_a_full_disk_fails_the_cut_run_and_resumes_to_the_boundary_of_a_study_never_cut(tmp_path):
    (tmp_path / "cut.toml").write_text(boundary.study_toml(CUT))
    command = LMPGRAN + ["boundary", "cut.toml", "--workers", "1", "--root"]
    cut = subprocess.run(command + ["cut"], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                         preexec_fn=_limited(LIMIT_KIB))
    line = _one_error_line(cut)
    assert f"a file reached the file size limit of {LIMIT_KIB * 1024} bytes (ulimit -f)" in line
    assert "fix it and run the study again to resume" in line
    runs = [RunDirectory(p) for p in sorted((tmp_path / "cut" / "cut" / "runs").iterdir())]
    failed = [run for run in runs if run.status()["state"] == "failed"]
    assert len(failed) == 1 and failed[0].path.name in line and "file size limit" in failed[0].status()["error"]
    assert all(run.status()["state"] != "complete" for run in runs)     # nothing complete with a cut series
    recorded = json.loads((tmp_path / "cut" / "cut" / "boundary.json").read_text())["lines"][0]
    assert failed[0].path.name not in {w["run_id"] for w in recorded["widths"]}     # no verdict on it

    resumed = subprocess.run(command + ["cut"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert resumed.returncode in (0, 1), resumed.stderr         # 1: the bracket is not monotonic
    whole = subprocess.run(command + ["whole"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert whole.returncode == resumed.returncode, whole.stderr
    assert (json.loads((tmp_path / "cut" / "cut" / "boundary.json").read_text())
            == json.loads((tmp_path / "whole" / "cut" / "boundary.json").read_text()))
    steps = failed[0].series_columns(cache=False)["step"]
    np.testing.assert_array_equal(steps, np.arange(0, failed[0].status()["step"] + 1, failed[0].params().sample_every))


def test_an_analysis_on_a_full_disk_is_refused_and_leaves_no_analysis(tmp_path):
    params = SimulationParams(width=3.0, bed_height=6.0, k=500.0, gravity=0.05, run_time=20.0, sample_interval=0.1)
    run_dir = runner.run(params, tmp_path / "runs", progress=False).run_dir
    restitution.cached_inelasticity(params)          # measured here: the analysis only reads it
    command = LMPGRAN + ["analyze", str(run_dir.path)]
    cut = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600, preexec_fn=_limited(100))
    line = _one_error_line(cut)
    assert line.startswith(f"lmpgran: error: {run_dir.path / 'analysis'}/")
    assert ("the analysis could not be written (File too large): a file reached the file size limit of 102400 "
            "bytes (ulimit -f); raise the limit, then analyse the run again; what it had written is removed") in line
    assert not (run_dir / "analysis").exists()
    assert run_dir.status()["state"] == "complete"
    again = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert len(list((run_dir / "analysis").glob("*/summary.json"))) == 1


# ----- kill -9 at each stage of reproduce --smoke ---------------------------------------------

#: the stages of a run of a preset, in order (the stages of reproduce.reproduce)
STAGES = ("transition", "calibrations", "sweeps", "results", "figures", "report")


def _finished_stages(directory: Path, invocations_before: int) -> list[str]:
    """The stages the current invocation has finished, as timing.json records them (at each stage's end)."""
    try:
        invocations = json.loads((directory / store.TIMING_FILE).read_text())["invocations"]
    except (OSError, ValueError):
        return []
    if len(invocations) <= invocations_before:
        return []
    current = invocations[-1]
    return [name for name in current["stages"] if name != current.get("unfinished_stage")]


def _killed_in(stage: str, root: Path, cwd: Path) -> None:
    """Run reproduce --smoke in its own process group and kill the group with SIGKILL once ``stage`` has
    begun: the first transition point measured, or the stage before it finished."""
    directory = root / "smoke"
    path = directory / store.TIMING_FILE
    before = len(json.loads(path.read_text())["invocations"]) if path.exists() else 0
    process = subprocess.Popen(LMPGRAN + ["reproduce", "--smoke", "--root", str(root), "--no-progress"], cwd=cwd,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    said = []
    reader = threading.Thread(target=lambda: said.extend(process.stdout), daemon=True)
    reader.start()
    previous = STAGES[STAGES.index(stage) - 1] if stage != STAGES[0] else None
    deadline = time.monotonic() + 600
    while process.poll() is None and time.monotonic() < deadline:
        begun = (any("  transition: eta = " in text for text in said) if previous is None
                 else previous in _finished_stages(directory, before))
        if begun:
            os.killpg(process.pid, signal.SIGKILL)
            break
        time.sleep(0.02)
    process.wait(timeout=60)
    reader.join(timeout=60)
    assert process.returncode == -signal.SIGKILL, f"not killed in the {stage} stage: " + "".join(said)[-2000:]
    assert STAGES[STAGES.index(stage)] not in _finished_stages(directory, before)


def _without_wall_times(report_text: str) -> str:
    """A report without the wall times that differ between any two invocations: its Cost section and
    the wall [s] column of its calibration table (the last cell of each row)."""
    text = re.sub(r"## Cost\n\n.*?\n\n## ", "## ", report_text, flags=re.S)
    head, calibration = text.split("## Calibration of g\n\n")
    table, rest = calibration.split("\n\n## ", 1) if "\n\n## " in calibration else (calibration, "")
    table = re.sub(r"\| [0-9]+ \|$", "| - |", table, flags=re.M)
    return head + "## Calibration of g\n\n" + table + "\n\n## " + rest


@pytest.mark.slow
def test_reproduce_killed_at_each_stage_ends_with_the_report_of_a_run_never_killed(tmp_path, smoke_preset):
    """One chain: killed in the transition stage, run again and killed in the calibrations, and so on to
    the report stage; the last run, uninterrupted, ends with the claims and report of the smoke preset
    reproduced in one go (its wall times apart)."""
    root = tmp_path / "root"
    for stage in STAGES:
        _killed_in(stage, root, tmp_path)
    done = subprocess.run(LMPGRAN + ["reproduce", "--smoke", "--root", str(root), "--no-progress"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    directory = root / "smoke"
    assert (directory / "claims.json").read_text() == (smoke_preset / "claims.json").read_text()
    assert (_without_wall_times((directory / "report.md").read_text())
            == _without_wall_times((smoke_preset / "report.md").read_text()))
