"""Sweeps on a Slurm cluster: a self-contained job-array directory, its submission, its results.

:func:`export_slurm` writes a directory that needs LAMMPS and lmpgran on the cluster::

    sweep.toml, points.csv   the sweep and its points (array task i runs point i)
    points.txt               the run directory of each array task, one per line
    runs/<run id>/           params.json, bed.data and in.lammps of each point
    plugin/                  the bottom/reset plugin's C++ sources, CMakeLists.txt, build_plugin.sh
    submit.sbatch            the job array: one task per point
    slurm-logs/              the tasks' stdout and stderr (<job id>_<task>.out)
    README.txt               what to run on the cluster
    lmpgran-<version>-py3-none-any.whl   the lmpgran that wrote the directory, to install there

Each task runs its point through the same run lifecycle as a local run,
``lmpgran run runs/<run id> --engine lmp --lmp $LMP --launcher "srun [--mpi=...] -n N" --plugin-file
$PLUGIN``: lock, status.json, manifest.json, series and Parquet files, and a resubmitted point
resumes from its latest readable restart file.  :func:`collect` (after copying the directory
back, if it ran elsewhere) reads every point's status into the same summary table as a local
sweep: complete, failed (with LAMMPS's ERROR line), interrupted (started, not finished: killed
e.g. at the time limit, or still running elsewhere) and missing (never started).
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import pandas as pd

from lmpgran import __version__
from lmpgran.campaign import store, wheel
from lmpgran.campaign.sweep import (
    SUMMARIES,
    SWEEP_FILE,
    RunSummary,
    Sweep,
    prepare_directory,
    summary_table,
    write_summary,
)
from lmpgran.engines.lammps import deck, plugin
from lmpgran.errors import ParameterError, SlurmError
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.manifest import source_commit
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

SBATCH_FILE = "submit.sbatch"
POINTS_LIST = "points.txt"
PLUGIN_DIR = "plugin"
LOG_DIR = "slurm-logs"
#: the plugin path written into every deck: where build_plugin.sh puts it, seen from runs/<run id>/
DECK_PLUGIN_PATH = f"../../{PLUGIN_DIR}/{plugin.PLUGIN_FILE}"
_SLURM_WORD = re.compile(r"[A-Za-z0-9_.:,+-]+")           # the whole word (fullmatch)
#: one line of ``scontrol -o show job``: the array task (absent for a job without array) and its exit code
_EXIT_CODE = re.compile(r"^JobId=\S+(?:.*?\bArrayTaskId=(\S+))?.*?\bExitCode=(\d+):(\d+)", re.M)


@dataclass(frozen=True)
class SlurmJob:
    """A submitted job array and, once waited for, the exit code of each task."""

    job_id: str
    exit_codes: dict[int, int] | None      # array task -> exit code (128 + signal if killed)


def check_settings(lmp_command: str = "lmp", srun_mpi: str | None = None, ntasks_per_point: int = 1,
                   partition: str | None = None, time_limit: str | None = None,
                   lmpgran_command: str = "lmpgran") -> None:
    """Refuse settings of :func:`export_slurm` (ParameterError), e.g. before hours of calibrations precede it."""
    if not isinstance(ntasks_per_point, int) or isinstance(ntasks_per_point, bool) or ntasks_per_point < 1:
        raise ParameterError("ntasks_per_point", ntasks_per_point, "a whole number >= 1")
    for name, value in (("srun_mpi", srun_mpi), ("partition", partition), ("time_limit", time_limit)):
        if value is not None and not (isinstance(value, str) and _SLURM_WORD.fullmatch(value)):
            raise ParameterError(name, value, "letters, digits and _ . : , + - only")
    for name, command in (("lmp_command", lmp_command), ("lmpgran_command", lmpgran_command)):
        try:
            words = shlex.split(command) if isinstance(command, str) and "\n" not in command else []
        except ValueError:
            words = []
        if not words:
            raise ParameterError(name, command, "a command, e.g. 'lmp' or '/opt/lammps/bin/lmp'")


def export_slurm(sweep: Sweep, directory: str | Path, lmp_command: str = "lmp", plugin_path: str | None = None,
                 srun_mpi: str | None = None, ntasks_per_point: int = 1, partition: str | None = None,
                 time_limit: str | None = None, lmpgran_command: str = "lmpgran") -> Path:
    """Write a self-contained job-array directory for ``sweep``; return its path.

    Parameters
    ----------
    lmp_command : the LAMMPS executable on the cluster (default ``lmp``); words are split as a shell
        would; ``LMP=... sbatch submit.sbatch`` overrides it at submission.
    plugin_path : a bottom/reset plugin already built on the cluster (default: the one
        ``plugin/build_plugin.sh`` builds); ``PLUGIN=...`` overrides it at submission.
    srun_mpi : ``srun --mpi`` type: 'pmi2' for MPICH (also the LAMMPS wheel's), 'pmix' for Open MPI;
        None leaves the cluster's MpiDefault.
    ntasks_per_point : MPI ranks per point (``--ntasks``, ``srun -n``).
    partition : Slurm partition (default: the cluster's default partition).
    time_limit : ``--time`` of each array task, e.g. '02:00:00' (default: the partition's limit).
    lmpgran_command : lmpgran on the cluster (default ``lmpgran`` from PATH); ``LMPGRAN=...`` overrides it.
    """
    check_settings(lmp_command, srun_mpi, ntasks_per_point, partition, time_limit, lmpgran_command)
    directory = prepare_directory(sweep, directory)
    run_paths = []
    for params in sweep.points:
        run_dir = RunDirectory.for_params(params, directory / store.RUNS_DIR)
        bed = runner.initial_bed(params, directory / store.RUNS_DIR)
        run_dir.write_params(params)
        deck.write_deck_files(run_dir.path, params, DECK_PLUGIN_PATH, bed)
        run_paths.append(str(run_dir.path.relative_to(directory.absolute())))
    (directory / POINTS_LIST).write_text("\n".join(run_paths) + "\n")
    plugin_dir = directory / PLUGIN_DIR
    plugin_dir.mkdir(exist_ok=True)
    for name in plugin.SOURCES + plugin.HEADERS + ("CMakeLists.txt",):
        shutil.copyfile(plugin.source_dir() / name, plugin_dir / name)
    _write_script(plugin_dir / "build_plugin.sh", _build_script())
    (directory / LOG_DIR).mkdir(exist_ok=True)
    _write_script(directory / SBATCH_FILE, _sbatch_script(sweep, lmp_command, plugin_path, srun_mpi,
                                                          ntasks_per_point, partition, time_limit, lmpgran_command))
    shipped = wheel.ship_wheel(directory)
    (directory / "README.txt").write_text(_readme(sweep, srun_mpi, ntasks_per_point, shipped.name))
    return directory


def submit(directory: str | Path, wait: bool = True, timeout: float | None = None) -> SlurmJob:
    """Submit ``submit.sbatch`` from ``directory``; with ``wait``, return when every task has ended.

    Waiting is ``sbatch --wait`` (Slurm's own wait for the job's end), then the tasks' exit codes
    from ``scontrol show job``, which knows a finished job for MinJobAge (300 s by default);
    tasks it no longer knows are left out, and a job without array is task 0.  ``sbatch --wait``
    exits non-zero when a task failed; the exit codes say which.

    Parameters
    ----------
    timeout : give up waiting after this long [s] (default: never); the job keeps running.
    """
    directory = Path(directory)
    if not (directory / SBATCH_FILE).exists():
        raise SlurmError(f"{directory} has no {SBATCH_FILE}: write it with export_slurm first")
    if not wait:
        return SlurmJob(_slurm(["sbatch", "--parsable", SBATCH_FILE], cwd=directory).strip().split(";")[0], None)
    try:
        proc = subprocess.run(["sbatch", "--wait", "--parsable", SBATCH_FILE], cwd=directory, capture_output=True,
                              text=True, timeout=timeout)
    except FileNotFoundError:
        raise SlurmError("'sbatch' not found: is this a Slurm login node?") from None
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else exc.stdout or ""
        raise SlurmError(f"job {out.strip().split(';')[0] or '(no id)'} still queued or running after {timeout} s") \
            from None
    job_id = proc.stdout.strip().split(";")[0]
    if not job_id:
        raise SlurmError(f"sbatch --wait {SBATCH_FILE} in {directory} failed ({proc.returncode}): {proc.stderr.strip()}")
    return SlurmJob(job_id, exit_codes(job_id))


def exit_codes(job_id: str) -> dict[int, int]:
    """Array task -> exit code (128 + signal if killed) of an ended job, from ``scontrol show job``."""
    proc = subprocess.run(["scontrol", "-o", "show", "job", job_id], capture_output=True, text=True)
    if proc.returncode != 0 and "Invalid job id" not in proc.stderr:
        raise SlurmError(f"scontrol show job {job_id} failed ({proc.returncode}): {proc.stderr.strip()}")
    codes = {}
    for task, code, signal in _EXIT_CODE.findall(proc.stdout):
        for index in _task_indices(task or "0"):
            codes[index] = 128 + int(signal) if int(signal) else int(code)
    return dict(sorted(codes.items()))


#: the list of a wave's tasks: one "<run directory> <until [tau] or 'end'>" per line
WAVE_TASKS = "tasks.txt"


def run_wave(tasks: Sequence, wave_dir: str | Path, wave: int, lmpgran_command: str | None = None,
             partition: str | None = None, time_limit: str | None = None) -> dict[int, int]:
    """Run one wave of an adaptive study (:func:`lmpgran.campaign.boundary.run_study`) as a job array.

    Each task (a :class:`lmpgran.campaign.boundary.Task`) becomes one array task, ``lmpgran run
    <run directory> --until <t>`` (the in-process engine, one core), through the same run
    lifecycle as a local run.  The array is submitted and waited for by :func:`submit`; returns
    task -> exit code.
    A task that failed leaves its run marked failed; the next replay of the study asks for it again.
    """
    command = lmpgran_command or f"{shlex.quote(sys.executable)} -m lmpgran.cli"
    check_settings(partition=partition, time_limit=time_limit, lmpgran_command=command)
    wave_dir = Path(wave_dir).absolute()
    (wave_dir / LOG_DIR).mkdir(parents=True, exist_ok=True)
    lines = []
    for task in tasks:
        run_dir = RunDirectory(task.run_dir.path.absolute())
        run_dir.write_params(task.params)            # lmpgran run <directory> reads what to run from it
        lines.append(f"{run_dir.path} {'end' if task.until is None else repr(float(task.until))}")
    (wave_dir / WAVE_TASKS).write_text("\n".join(lines) + "\n")
    options = [f"--job-name=lmpgran-wave{wave}", f"--array=0-{len(tasks) - 1}", "--ntasks=1", "--cpus-per-task=1",
               f"--output={LOG_DIR}/%A_%a.out"]
    options += [f"--partition={partition}"] if partition else []
    options += [f"--time={time_limit}"] if time_limit else []
    _write_script(wave_dir / SBATCH_FILE, "#!/bin/bash\n" + "\n".join(f"#SBATCH {o}" for o in options) + f"""
# lmpgran adaptive study, wave {wave}: array task i advances the run of line i+1 of {WAVE_TASKS}
set -u
read -r run until < <(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$SLURM_SUBMIT_DIR/{WAVE_TASKS}")
if [ "$until" = end ]; then exec {command} run "$run" --no-progress; fi
exec {command} run "$run" --until "$until" --no-progress
""")
    return submit(wave_dir).exit_codes


def collect(directory: str | Path, summaries: Sequence[RunSummary] = SUMMARIES) -> pd.DataFrame:
    """The summary table of an exported sweep from what its tasks left; also written to ``directory``."""
    directory = Path(directory)
    sweep = Sweep.from_toml(directory / SWEEP_FILE)
    run_dirs = [RunDirectory.for_params(p, directory / store.RUNS_DIR) for p in sweep.points]
    states = [_task_state(run_dir, params, task)
              for task, (run_dir, params) in enumerate(zip(run_dirs, sweep.points))]
    frame = summary_table(sweep, run_dirs, states, summaries)
    write_summary(frame, directory)
    return frame


def _task_state(run_dir: RunDirectory, params: SimulationParams, task: int) -> tuple[str, str | None]:
    """A point's state from its status.json, which the task's ``lmpgran run`` keeps."""
    status = run_dir.status()
    state = status["state"]
    if state == "new":
        return "missing", None
    if state == "failed":
        return "failed", status.get("error") or f"failed without a message; see {LOG_DIR}/*_{task}.out"
    if state == "interrupted":
        return "interrupted", (f"stopped at step {status.get('step', '?')} of {params.n_steps} (time limit, node "
                               "failure, or still running elsewhere); resubmit to resume it")
    return state, None


def _task_indices(text: str) -> list[int]:
    """Array task ids as scontrol prints them: '3', or '0-3,5' (pending ranges; '%n' throttle dropped)."""
    indices = []
    for part in text.split("%")[0].split(","):
        first, _, last = part.partition("-")
        indices.extend(range(int(first), int(last or first) + 1))
    return indices


def _slurm(command: list[str], cwd: Path | None = None) -> str:
    try:
        proc = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    except FileNotFoundError:
        raise SlurmError(f"'{command[0]}' not found: is this a Slurm login node?") from None
    if proc.returncode != 0:
        raise SlurmError(f"{' '.join(command)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return proc.stdout


def _write_script(path: Path, text: str) -> None:
    path.write_text(text)
    path.chmod(0o755)


def _build_script() -> str:
    sources = " ".join(f'"$here/{name}"' for name in plugin.SOURCES)
    return f"""#!/usr/bin/env bash
# Build the lmpgran bottom/reset plugin (GPL-2.0-or-later) for the LAMMPS that runs this sweep.
# Usage: ./build_plugin.sh LAMMPS_SRC_DIR "VERSION" [INCLUDE_DIR ...]
#   LAMMPS_SRC_DIR  directory of LAMMPS's headers (fix.h, atom.h, ...): its src/
#   VERSION         the date LAMMPS prints in its banner, e.g. "22 Jul 2025"
#   INCLUDE_DIR     more header directories, e.g. mpi.h's when CXX is no MPI wrapper
# Env: CXX (default mpicxx if on PATH, else g++).  Writes {plugin.PLUGIN_FILE} beside this script,
# where every deck of the sweep looks for it.  CMake instead: see CMakeLists.txt.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [ $# -lt 2 ]; then sed -n '2,8p' "$0" >&2; exit 2; fi
src=$1; version=$2; shift 2
[ -f "$src/fix.h" ] || {{ echo "no fix.h in $src: give the LAMMPS src/ directory" >&2; exit 2; }}
cxx=${{CXX:-$(command -v mpicxx || echo g++)}}
includes=(-I"$src")
for dir in "$@"; do includes+=(-I"$dir"); done
"$cxx" -O2 -std=c++17 -fPIC -shared -DLAMMPS_SMALLBIG -DLMPGRAN_LAMMPS_VERSION="\\"$version\\"" \\
    "${{includes[@]}}" {sources} -o "$here/{plugin.PLUGIN_FILE}.tmp"
mv "$here/{plugin.PLUGIN_FILE}.tmp" "$here/{plugin.PLUGIN_FILE}"
echo "$here/{plugin.PLUGIN_FILE}"
"""


def _sbatch_script(sweep: Sweep, lmp_command: str, plugin_path: str | None, srun_mpi: str | None,
                   ntasks: int, partition: str | None, time_limit: str | None, lmpgran_command: str) -> str:
    options = [f"--job-name=lmpgran-{sweep.name}", f"--array=0-{len(sweep.points) - 1}", f"--ntasks={ntasks}",
               "--cpus-per-task=1", f"--output={LOG_DIR}/%A_%a.out"]
    if partition:
        options.append(f"--partition={partition}")
    if time_limit:
        options.append(f"--time={time_limit}")
    default_plugin = (shlex.quote(plugin_path) if plugin_path
                      else f'"$SLURM_SUBMIT_DIR/{PLUGIN_DIR}/{plugin.PLUGIN_FILE}"')
    srun = f"srun{f' --mpi={srun_mpi}' if srun_mpi else ''} -n {ntasks}"
    header = "\n".join(f"#SBATCH {option}" for option in options)
    return f"""#!/bin/bash
{header}
# lmpgran sweep {sweep.name}: array task i runs the point of line i+1 of {POINTS_LIST}
# through lmpgran's run lifecycle (status.json, manifest.json, resume from the latest restart).
# Submit from this directory:  sbatch {SBATCH_FILE}
# Other LAMMPS or plugin:      LMP=/path/to/lmp PLUGIN=/path/to/{plugin.PLUGIN_FILE} sbatch {SBATCH_FILE}
# Resubmitting skips complete points and resumes interrupted ones from their latest restart file.
set -u
LMPGRAN=${{LMPGRAN:-{shlex.quote(lmpgran_command)}}}
LMP=${{LMP:-{shlex.quote(lmp_command)}}}
PLUGIN=${{PLUGIN:-{default_plugin}}}
point=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$SLURM_SUBMIT_DIR/{POINTS_LIST}")
if [ ! -f "$PLUGIN" ]; then
    echo "plugin $PLUGIN not found: run {PLUGIN_DIR}/build_plugin.sh first, or set PLUGIN" >&2
    exit 3
fi
exec $LMPGRAN run "$SLURM_SUBMIT_DIR/$point" --engine lmp --lmp "$LMP" --launcher "{srun}" \\
    --plugin-file "$PLUGIN" --no-progress
"""


def _readme(sweep: Sweep, srun_mpi: str | None, ntasks: int, wheel_file: str) -> str:
    n = len(sweep.points)
    commit = source_commit()
    made_by = f"lmpgran {__version__}" + (f" at commit {commit}" if commit else "")
    mpi = f"srun --mpi={srun_mpi}" if srun_mpi else "srun (the cluster's MpiDefault)"
    return f"""lmpgran sweep "{sweep.name}": {n} points, one Slurm array task each ({ntasks} rank(s), {mpi}).

1. Build the plugin against the LAMMPS you run (it needs the PLUGIN package), e.g.
       module load lammps                      # or however LAMMPS is provided
       plugin/build_plugin.sh /path/to/lammps/src "22 Jul 2025"
   The version is the date LAMMPS prints in its banner.  With CMake instead:
       cmake -S plugin -B plugin/build -DLAMMPS_INCLUDE_DIR=/path/to/lammps/src \\
             -DLAMMPS_VERSION_STRING="22 Jul 2025" -DCMAKE_CXX_COMPILER=mpicxx
       cmake --build plugin/build && cp plugin/build/{plugin.PLUGIN_FILE} plugin/
2. Submit from this directory:
       sbatch {SBATCH_FILE}
   (LMP=/path/to/lmp PLUGIN=/path/to/{plugin.PLUGIN_FILE} sbatch {SBATCH_FILE} to use others.)
   Clusters cap array sizes (MaxArraySize, often 1001); {n} tasks are asked for.
3. Each task runs `lmpgran run runs/<run id> --engine lmp ...`. Install the lmpgran that wrote this
   directory ({made_by}), shipped here as {wheel_file}, e.g.
       python3 -m venv ~/lmpgran-env && ~/lmpgran-env/bin/pip install ./{wheel_file}
       export PATH=~/lmpgran-env/bin:$PATH     # or: LMPGRAN=~/lmpgran-env/bin/lmpgran sbatch {SBATCH_FILE}
   (pip takes its dependencies from the package index; where the cluster has none, add --no-deps in
   an environment that has numpy, scipy, pandas, pyarrow, jinja2 and tqdm). The task writes
   status.json, manifest.json, log.lammps, series.dat and restart files in runs/<run id>/, and its
   stdout/stderr to {LOG_DIR}/.  Resubmitting skips complete points and resumes the others from
   their latest restart file.
4. Copy this directory back and collect the results (lmpgran needed there):
       lmpgran sweep collect DIR      # or: python -c "from lmpgran.campaign import slurm; slurm.collect('DIR')"
   -> sweep_summary.parquet and sweep_summary.csv in DIR.

Files: {SWEEP_FILE} (the sweep), points.csv (point, run id, swept values), {POINTS_LIST} (task i ->
line i+1), runs/<run id>/ (params.json, bed.data, {deck.DECK_NAME}), {PLUGIN_DIR}/ (plugin source).
A single point also runs by hand: cd runs/<run id> && lmp -in {deck.DECK_NAME} -var plugin_file PATH
"""
