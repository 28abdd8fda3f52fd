"""Sweeps as Slurm job arrays, run for real on a single-node Slurm that the suite starts itself.

The session fixture uses a Slurm whose controller already answers.  Otherwise, when asked to
(LMPGRAN_START_SLURM=1, or LMPGRAN_REQUIRE_SLURM=1 as .ci/run sets), it runs as root
``.ci/slurm.sh install`` (if Slurm is missing) and ``start``, and ``stop`` at the end: a plain
``pytest`` never installs packages or starts daemons on a user's machine.  It skips, saying why,
where Slurm is not wanted or cannot be started; LMPGRAN_REQUIRE_SLURM=1 turns a skip into a
failure.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from lmpgran.campaign import slurm
from lmpgran.campaign.sweep import Sweep
from lmpgran.engines.lammps import deck, lammps_env
from lmpgran.errors import ParameterError
from lmpgran.io import insitu
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

SCRIPT = Path(__file__).resolve().parents[2] / ".ci" / "slurm.sh"
#: longest wait for one array job [s]; the tasks themselves take about a second
JOB_TIMEOUT = 180
TINY = """
[base]
width = 9
bed_height = 5
run_time = 2.0
"""


def _slurm_answers() -> bool:
    """slurmctld answers (scontrol ping replies at once; sinfo retries for ~9 s when it is down)."""
    return shutil.which("scontrol") is not None and subprocess.run(
        ["scontrol", "ping"], capture_output=True, timeout=30).returncode == 0


def _cannot_start(reason: str):
    if os.environ.get("LMPGRAN_REQUIRE_SLURM") == "1":
        pytest.fail(f"Slurm is required (LMPGRAN_REQUIRE_SLURM=1) but {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def slurm_cluster():
    """A Slurm that answers: the one running, else one started here (and stopped at the end)."""
    if _slurm_answers():
        yield
        return
    if "1" not in (os.environ.get("LMPGRAN_START_SLURM"), os.environ.get("LMPGRAN_REQUIRE_SLURM")):
        _cannot_start("Slurm is not running; LMPGRAN_START_SLURM=1 lets the suite install (apt) and start "
                      "a single-node Slurm as root (.ci/slurm.sh)")
    if os.geteuid() != 0:
        _cannot_start("Slurm is not running and starting it needs root (.ci/slurm.sh install && start)")
    steps = ["start"] if shutil.which("slurmctld") else ["install", "start"]
    for step in steps:
        proc = subprocess.run(["bash", str(SCRIPT), step], capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            subprocess.run(["bash", str(SCRIPT), "stop"], capture_output=True, timeout=120)
            _cannot_start(f".ci/slurm.sh {step} failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}")
    yield
    subprocess.run(["bash", str(SCRIPT), "stop"], capture_output=True, timeout=120)


#: this environment's lmpgran, which the array tasks (run by slurmd, with another PATH) call
LMPGRAN = str(Path(sys.executable).parent / "lmpgran")


def _export(directory: Path, grid: str, base: str = TINY, **options) -> Path:
    sweep = Sweep.from_text(base + "[grid]\n" + grid + "\n")
    return slurm.export_slurm(sweep, directory, **{"lmp_command": lammps_env.executable("lmp"),
                                                   "lmpgran_command": LMPGRAN, **options})


@pytest.fixture(scope="module")
def finished_array(tmp_path_factory, slurm_cluster):
    """A 3-point sweep exported, its plugin built by the exported script, the array run and collected."""
    directory = _export(tmp_path_factory.mktemp("array"), "eta = [0.25, 1.0, 2.0]")
    mpi = lammps_env.mpi_include_dir()
    build = subprocess.run([str(directory / "plugin" / "build_plugin.sh"), str(lammps_env.lammps_include_dir()),
                            lammps_env.lammps_version_string(), *([str(mpi)] if mpi else [])],
                           capture_output=True, text=True, timeout=300, env={**os.environ, "CXX": "g++"})
    assert build.returncode == 0, build.stderr
    job = slurm.submit(directory, timeout=JOB_TIMEOUT)
    return directory, job, slurm.collect(directory)


def test_export_layout_and_missing_points_before_submission(tmp_path):
    directory = _export(tmp_path / "export", "seed = [1, 2]", partition="debug", time_limit="00:10:00")
    script = (directory / slurm.SBATCH_FILE).read_text()
    for line in ("#SBATCH --array=0-1", "#SBATCH --ntasks=1", "#SBATCH --partition=debug", "#SBATCH --time=00:10:00",
                 'exec $LMPGRAN run "$SLURM_SUBMIT_DIR/$point" --engine lmp --lmp "$LMP" --launcher "srun -n 1"'):
        assert line in script
    sweep = Sweep.from_toml(directory / "sweep.toml")
    assert (directory / slurm.POINTS_LIST).read_text().split() == [f"runs/{p.run_id}" for p in sweep.points]
    for params in sweep.points:
        point = directory / "runs" / params.run_id
        assert (point / deck.DECK_NAME).read_text() == deck.render_deck(params, slurm.DECK_PLUGIN_PATH)
        assert (point / "bed.data").exists() and (point / "params.json").exists()
    assert sorted(p.name for p in (directory / "plugin").iterdir()) == [
        "CMakeLists.txt", "bottom_reset_plugin.cpp", "build_plugin.sh", "compute_solid_atom.cpp", "compute_solid_atom.h",
        "fix_bottom_reset.cpp", "fix_bottom_reset.h"]
    summary = slurm.collect(directory)
    assert summary["status"].tolist() == ["missing", "missing"] and summary["cm_y_mean"].isna().all()


@pytest.mark.parametrize("option, value", [("partition", "debug; rm -rf /"), ("srun_mpi", "pmi2 --x"),
                                           ("ntasks_per_point", 0), ("lmp_command", " ")])
def test_export_refuses_unsafe_options(tmp_path, option, value):
    with pytest.raises(ParameterError, match=option):
        _export(tmp_path, "seed = [1]", **{option: value})
    assert not any(tmp_path.iterdir())


@pytest.mark.slurm
def test_array_runs_every_point_like_the_local_runner(finished_array, tmp_path):
    directory, job, summary = finished_array
    assert job.exit_codes == {0: 0, 1: 0, 2: 0}
    assert summary["status"].tolist() == ["complete"] * 3 and summary["error"].isna().all()
    sweep = Sweep.from_toml(directory / "sweep.toml")
    for params in sweep.points:
        series = insitu.read_series(directory / "runs" / params.run_id / "series.dat", params.time_step)
        assert len(series) == params.n_steps // params.steps(params.sample_interval) + 1    # samples from step 0
        assert series["resets"].iloc[-1] > 0 and series["resets"].is_monotonic_increasing
    pd.testing.assert_frame_equal(pd.read_parquet(directory / "sweep_summary.parquet"), summary)
    # the same deck and LAMMPS as the local in-process runner: the same trajectory
    local = runner.run(sweep.points[1], tmp_path, progress=False).run_dir.series()
    remote = insitu.read_series(directory / "runs" / sweep.points[1].run_id / "series.dat", sweep.points[1].time_step)
    pd.testing.assert_frame_equal(local, remote)


@pytest.mark.slurm
def test_resubmission_skips_complete_points(finished_array):
    directory, _, _ = finished_array
    logs = sorted((directory / "runs").glob("*/log.lammps"))
    mtimes = [log.stat().st_mtime_ns for log in logs]
    job = slurm.submit(directory, timeout=JOB_TIMEOUT)
    assert job.exit_codes == {0: 0, 1: 0, 2: 0}
    assert [log.stat().st_mtime_ns for log in logs] == mtimes


@pytest.mark.slurm
def test_failed_point_shows_the_lammps_error_while_the_others_complete(finished_array, tmp_path):
    plugin_path = str(finished_array[0] / "plugin" / "bottomresetplugin.so")
    directory = _export(tmp_path / "broken", "seed = [1, 2, 3]", plugin_path=plugin_path)
    broken = directory / "runs" / Sweep.from_toml(directory / "sweep.toml").points[1].run_id / deck.DECK_NAME
    broken.write_text(broken.read_text().replace(deck.RUN_COMMAND, "fix broken all no/such/style\n" + deck.RUN_COMMAND))
    job = slurm.submit(directory, timeout=JOB_TIMEOUT)
    assert job.exit_codes[1] != 0 and job.exit_codes[0] == job.exit_codes[2] == 0
    summary = slurm.collect(directory)
    assert summary["status"].tolist() == ["complete", "failed", "complete"]
    assert summary.loc[1, "error"].startswith("ERROR") and "no/such/style" in summary.loc[1, "error"]
    assert summary.loc[[0, 2], "cm_y_mean"].notna().all() and pd.isna(summary.loc[1, "cm_y_mean"])


@pytest.mark.slurm
@pytest.mark.mpi
def test_mpi_point_with_srun_pmi2_and_the_wheels_mpich(finished_array, tmp_path):
    """srun --mpi=pmi2 -n 2: the mpich wheel speaks PMI-2 to Slurm (with pmix it aborts, with none it runs twice)."""
    plugin_path = str(finished_array[0] / "plugin" / "bottomresetplugin.so")
    directory = _export(tmp_path / "mpi", "seed = [1]", base=TINY.replace("bed_height = 5", "bed_height = 30"),
                        plugin_path=plugin_path, srun_mpi="pmi2", ntasks_per_point=2)
    assert '--launcher "srun --mpi=pmi2 -n 2"' in (directory / slurm.SBATCH_FILE).read_text()
    job = slurm.submit(directory, timeout=JOB_TIMEOUT)
    summary = slurm.collect(directory)
    assert job.exit_codes == {0: 0} and summary["status"].tolist() == ["complete"]
    log = (directory / "runs" / summary.loc[0, "run_id"] / "log.lammps").read_text()
    assert "1 by 2 by 1 MPI processor grid" in log          # a tall narrow box (9 x 31 d) is cut along y
    assert "on 2 procs for" in log


@pytest.mark.slurm
def test_resubmitted_point_resumes_from_its_restart_and_writes_a_manifest(finished_array, tmp_path):
    """A point stopped part-way (as by a time limit) continues from its latest restart file on the cluster."""
    plugin_path = str(finished_array[0] / "plugin" / "bottomresetplugin.so")
    base = TINY.replace("run_time = 2.0", "run_time = 200.0\nrestart_interval = 20.0")
    directory = _export(tmp_path / "resume", "seed = [1]", base=base, plugin_path=plugin_path)
    point = RunDirectory(directory / "runs" / Sweep.from_toml(directory / "sweep.toml").points[0].run_id)
    first = subprocess.Popen([LMPGRAN, "run", str(point.path), "--engine", "lmp", "--plugin-file", plugin_path,
                              "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while len(point.restart_files()) < 2 and time.time() < deadline and first.poll() is None:
        time.sleep(0.05)
    first.send_signal(signal.SIGTERM)
    first.wait(timeout=60)
    assert point.status()["state"] == "interrupted", "the first attempt ended before it could be stopped"
    job = slurm.submit(directory, timeout=JOB_TIMEOUT)
    summary = slurm.collect(directory)
    assert job.exit_codes == {0: 0} and summary["status"].tolist() == ["complete"]
    segments = point.manifest()["segments"]
    assert len(segments) == 1 and segments[0]["start_step"] > 0          # resumed, not restarted from t = 0
    assert list(point.path.glob("log.resume-*.lammps")) and point.manifest()["host"]
    series = point.series()
    assert series["step"].is_monotonic_increasing and series["step"].iloc[0] == 0


def test_an_adaptive_study_runs_its_waves_as_job_arrays(tmp_path, slurm_cluster):
    """The tiny study of test_boundary through Slurm, each wave one array waited for by sbatch --wait:
    the same lines as the same study run by local workers (same runs, same verdicts)."""
    from test_boundary import TINY

    from lmpgran.campaign import boundary
    from lmpgran.campaign.executors import SlurmWaves

    def run_wave(tasks, wave_dir, wave):
        codes = slurm.run_wave(tasks, wave_dir, wave)
        assert codes == {i: 0 for i in range(len(tasks))}, codes
        assert (wave_dir / slurm.WAVE_TASKS).read_text().count("\n") == len(tasks)

    on_slurm = boundary.run_study(TINY, tmp_path / "slurm", SlurmWaves(run_wave), say=lambda text: None)
    local = boundary.run_study(TINY, tmp_path / "local", say=lambda text: None)
    assert [(w.width, w.run_id, w.state, w.run_time) for w in on_slurm[0].widths] == \
        [(w.width, w.run_id, w.state, w.run_time) for w in local[0].widths]
    assert on_slurm[0].a_star == local[0].a_star and on_slurm[0].done
    waves = sorted((tmp_path / "slurm" / "tiny" / "waves").iterdir(), key=lambda p: int(p.name))
    (invocation,) = json.loads((tmp_path / "slurm" / "tiny" / "timing.json").read_text())["invocations"]
    assert invocation["mode"] == "slurm" and len(waves) == invocation["waves"] > 0


def test_a_study_runs_as_job_steps_inside_one_allocation(tmp_path, slurm_cluster):
    """The tiny study of test_boundary as one batch job of 2 tasks that runs `lmpgran boundary`: every
    run is a job step (each run that ran has its steps/<run id>.out), the job's own process runs
    none, and the lines are those the same study gets from local workers."""
    from test_boundary import TINY

    from lmpgran.campaign import boundary

    study_file = tmp_path / "tiny.toml"
    study_file.write_text(boundary.study_toml(TINY))
    script = tmp_path / "pilot.sbatch"
    script.write_text(f"#!/bin/bash\n#SBATCH --ntasks=2\n#SBATCH --cpus-per-task=1\n#SBATCH --output={tmp_path}/pilot.out\n"
                      f"exec {LMPGRAN} boundary {study_file} --root {tmp_path / 'pilot'}\n")
    job = subprocess.run(["sbatch", "--wait", str(script)], cwd=tmp_path, capture_output=True, text=True,
                         timeout=JOB_TIMEOUT * 3)
    log = (tmp_path / "pilot.out").read_text() if (tmp_path / "pilot.out").exists() else ""
    directory = tmp_path / "pilot" / "tiny"
    assert (directory / boundary.RESULT_FILE).exists(), job.stderr + log[-3000:]
    assert "every run is a job step (srun), 2 at a time" in log
    local = boundary.run_study(TINY, tmp_path / "local", say=lambda text: None)
    (line,) = json.loads((directory / boundary.RESULT_FILE).read_text())["lines"]
    assert [(w["width"], w["run_id"], w["state"]) for w in line["widths"]] == \
        [(w.width, w.run_id, w.state) for w in local[0].widths]
    (invocation,) = json.loads((directory / "timing.json").read_text())["invocations"]
    assert invocation["mode"] == "job steps" and invocation["workers"] == 2
    ran = {p.parent.name for p in (directory / "runs").rglob("manifest.json")}
    stepped = {p.stem for p in (directory / "steps").glob("*.out")}
    assert ran and ran <= stepped, (ran, stepped)


def _smoke_outputs(directory: Path) -> dict[str, bytes]:
    """claims.json and every figure of a smoke preset directory, by name: what must not depend on
    where the runs ran."""
    return {path.name: path.read_bytes() for path in [directory / "claims.json", *sorted((directory / "figures").iterdir())]}


def _segments_run_by(directory: Path) -> set[str]:
    """The lmpgran subcommand of every run segment under ``directory``, from the runs' manifests."""
    commands = set()
    for manifest in directory.rglob("manifest.json"):
        for segment in json.loads(manifest.read_text())["segments"]:
            line = segment["command_line"]
            commands.add(next(word for word in line[1:] if not word.startswith("-") and word != "lmpgran.cli"))
    return commands


@pytest.mark.slow
def test_the_smoke_preset_runs_every_stage_as_slurm_tasks_and_reports_what_a_local_run_does(tmp_path, slurm_cluster):
    """`lmpgran reproduce --smoke` three ways: local workers, --slurm (every round of every stage, eta*
    search, calibrations and sweeps, a job array) and inside one allocation of 2 tasks (every run a job
    step).  Under Slurm the submitting process runs no run segment (every manifest's segment was
    written by `lmpgran run`, the command of an array task or job step), and the claims and figures are
    byte for byte those of the local run."""
    local = subprocess.run([LMPGRAN, "reproduce", "--smoke", "--root", str(tmp_path / "local")], cwd=tmp_path,
                           capture_output=True, text=True, timeout=900)
    assert local.returncode == 0, local.stderr[-3000:]
    waves = subprocess.run([LMPGRAN, "reproduce", "--smoke", "--slurm", "--root", str(tmp_path / "waves")],
                           cwd=tmp_path, capture_output=True, text=True, timeout=1800)
    assert waves.returncode == 0, waves.stderr[-3000:]
    script = tmp_path / "pilot.sbatch"
    script.write_text(f"#!/bin/bash\n#SBATCH --ntasks=2\n#SBATCH --cpus-per-task=1\n#SBATCH --output={tmp_path}/pilot.out\n"
                      f"exec {LMPGRAN} reproduce --smoke --root {tmp_path / 'steps'}\n")
    job = subprocess.run(["sbatch", "--wait", str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=1800)
    log = (tmp_path / "pilot.out").read_text() if (tmp_path / "pilot.out").exists() else ""
    assert job.returncode == 0, job.stderr + log[-3000:]

    expected = _smoke_outputs(tmp_path / "local" / "smoke")
    assert _segments_run_by(tmp_path / "local" / "smoke") == {"reproduce"}
    for mode in ("waves", "steps"):
        directory = tmp_path / mode / "smoke"
        assert _smoke_outputs(directory) == expected, mode
        assert _segments_run_by(directory) == {"run"}, mode
    ran = {p.parent.name for p in (tmp_path / "steps" / "smoke").rglob("manifest.json")}
    stepped = {p.stem for p in (tmp_path / "steps" / "smoke").rglob("steps/*.out")}
    assert ran and ran <= stepped, (ran - stepped)
    (invocation,) = json.loads((tmp_path / "steps" / "smoke" / "timing.json").read_text())["invocations"]
    assert invocation["executor"] == "job steps" and invocation["workers"] == 2
    assert "Slurm job arrays" in (tmp_path / "waves" / "smoke" / "report.md").read_text()
