"""Adversarial cases of issue #23 against the lower layers (engines, launchers, environment,
permissions): each is refused with the CLI's error exit code and one ``lmpgran: error:`` line, no
traceback; where the refusal comes before any work, nothing is written, and where a run had started,
it is marked failed.

Each case runs in a directory of its own holding FILES (and the case's files); ``{cwd}`` in a
case's argv or expected text stands for that directory.
"""

import json
import os
import shutil
import subprocess

import pytest
from conftest import file_tree

from lmpgran import cli
from lmpgran.engines.lammps import plugin
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import MAX_DISKS_VARIABLE, SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS

#: exit code of every refusal
ERROR_EXIT = 2
#: a bed of 18 disks for 1 tau: a run of well under a second
TINY = dict(width=3.0, bed_height=6.0, k=500.0, gravity=0.05, run_time=1.0, sample_interval=0.1)
#: a program that exits 0 without doing anything, as a launcher or an executable that lie
SAYS_DONE = b"#!/bin/sh\nexit 0\n"
FILES = {
    "tiny.toml": "".join(f"{name} = {value}\n" for name, value in TINY.items()).encode(),
    "bin/says-done": SAYS_DONE,
    "afile": b"",
}
LMP = ["run", "tiny.toml", "--no-progress", "--engine", "lmp"]
CACHE = plugin.CACHE_VARIABLE

# (id, argv, files of the case, environment, text the message must hold, what the case leaves:
#  None nothing written, "failed" a run directory marked failed)
CASES = [
    # ---- launchers and executables that are missing or lie --------------------------------------
    ("launcher-missing", LMP + ["--launcher", "/nonexistent/srun"], {}, {},
     "parameter 'launcher' = '/nonexistent/srun' is refused: expected a command whose program can be run "
     "(no executable file /nonexistent/srun)", None),
    ("launcher-missing-with-words", LMP + ["--launcher", "/nonexistent/srun --mpi=pmi2 -n 2"], {}, {},
     "(no executable file /nonexistent/srun)", None),
    ("lmp-relative-missing", LMP + ["--lmp", "./x"], {}, {}, "(no executable file {cwd}/x)", None),
    ("lmp-not-on-path", LMP + ["--lmp", "no-such-lmp"], {}, {}, "(no 'no-such-lmp' on PATH)", None),
    ("lmp-a-directory", LMP + ["--lmp", "./bin"], {}, {}, "(no executable file {cwd}/bin)", None),
    ("lmp-not-executable", LMP + ["--lmp", "./tiny.toml"], {}, {}, "(no executable file {cwd}/tiny.toml)", None),
    ("launcher-true", LMP + ["--launcher", "true"], {}, {},
     "exited with code 0, but LAMMPS produced no output (no log log.lammps): the launcher or the executable ran, "
     "but not LAMMPS", "failed"),
    ("lmp-true", LMP + ["--lmp", "true"], {}, {}, "true exited with code 0, but LAMMPS produced no output", "failed"),
    ("lmp-relative-liar", LMP + ["--lmp", "bin/says-done"], {}, {},
     "{cwd}/bin/says-done exited with code 0, but LAMMPS produced no output", "failed"),
    ("launcher-relative-liar", LMP + ["--launcher", "./bin/says-done"], {}, {},
     "{cwd}/bin/says-done ", "failed"),
    # ---- the cache directory ($LMPGRAN_CACHE) that cannot hold the plugin ------------------------
    ("cache-a-file", ["run", "tiny.toml"], {}, {CACHE: "{cwd}/afile"},
     "parameter 'LMPGRAN_CACHE' = '{cwd}/afile' is refused: expected a directory lmpgran can make and write files "
     "in ({cwd}/afile/plugins/", None),
    ("cache-under-a-file", ["run", "tiny.toml"], {}, {CACHE: "{cwd}/afile/sub"},
     "parameter 'LMPGRAN_CACHE' = '{cwd}/afile/sub'", None),
    ("cache-proc", ["run", "tiny.toml"], {}, {CACHE: "/proc"},
     "parameter 'LMPGRAN_CACHE' = '/proc' is refused: expected a directory lmpgran can make and write files in "
     "(/proc/plugins: No such file or directory); set LMPGRAN_CACHE to one, or unset it for ~/.cache/lmpgran", None),
    ("cache-dev-null", ["run", "tiny.toml"], {}, {CACHE: "/dev/null"}, "parameter 'LMPGRAN_CACHE' = '/dev/null'", None),
    ("cache-proc-render", ["render", "tiny.toml", "-o", "out"], {}, {CACHE: "/proc"},
     "parameter 'LMPGRAN_CACHE' = '/proc'", None),
    ("cache-proc-lmp", LMP, {}, {CACHE: "/proc"}, "parameter 'LMPGRAN_CACHE' = '/proc'", None),
    ("cache-proc-analyze", ["analyze", "run"], {}, {CACHE: "/proc"}, "parameter 'LMPGRAN_CACHE' = '/proc'", None),
    # ---- output directories that cannot be made or written -----------------------------------------
    ("render-output-under-proc", ["render", "tiny.toml", "-o", "/proc/out"], {}, {},
     "/proc/out: cannot be written (No such file or directory); params.json is written there: make it writable, "
     "or choose another directory (-o, --runs-root)", None),
    ("render-output-under-sys", ["render", "tiny.toml", "-o", "/sys/out/deep"], {}, {},
     "/sys/out/deep: cannot be written (/sys/out: Operation not permitted)", None),
    ("run-runs-root-under-proc", ["run", "tiny.toml", "--runs-root", "/proc/runs"], {}, {},
     "cannot be written (/proc/runs: No such file or directory); a run writes its outputs there", None),
    ("run-runs-root-under-sys-lmp", LMP + ["--runs-root", "/sys/runs"], {}, {},
     "cannot be written (/sys/runs: Operation not permitted)", None),
    # ---- a run beyond this session's limits --------------------------------------------------------
    ("max-disks-analyze", ["analyze", "run"], {}, {MAX_DISKS_VARIABLE: "10"},
     "run/params.json: its run is beyond a limit set for this session, not faulty: parameter 'bed_height' = 6.0 is "
     "refused: expected a bed of at most 10 disks (LMPGRAN_MAX_DISKS)", None),
    ("max-disks-run-dir", ["run", "run"], {}, {MAX_DISKS_VARIABLE: "10"}, "raise the limit (or unset its variable)",
     None),
]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A complete run of TINY for 20 tau (enough samples to analyse), its series cached as Parquet."""
    run_dir = runner.run(SimulationParams(**{**TINY, "run_time": 20.0}), tmp_path_factory.mktemp("finished"),
                         progress=False).run_dir
    run_dir.series()
    return run_dir.path


def _prepare(tmp_path, monkeypatch, finished_run, files: dict, env: dict) -> None:
    shutil.copytree(finished_run, tmp_path / "run")
    for name, data in {**FILES, **files}.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    (tmp_path / "bin/says-done").chmod(0o755)
    monkeypatch.chdir(tmp_path)
    for name, value in env.items():
        monkeypatch.setenv(name, value.format(cwd=tmp_path))


@pytest.mark.parametrize("argv,files,env,expected,leaves", [pytest.param(*case[1:], id=case[0]) for case in CASES])
def test_adversarial_case_is_refused_in_one_line(tmp_path, monkeypatch, capsys, finished_run, argv, files, env,
                                                 expected, leaves):
    _prepare(tmp_path, monkeypatch, finished_run, files, env)
    before = file_tree(tmp_path)
    code = cli.main([word.format(cwd=tmp_path) for word in argv])
    err = capsys.readouterr().err
    assert code == ERROR_EXIT
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("lmpgran: error: "), err
    assert expected.format(cwd=tmp_path) in lines[0]
    if leaves is None:
        assert file_tree(tmp_path) == before
    else:
        run_dir = RunDirectory(tmp_path / "runs" / SimulationParams(**TINY).run_id)
        status = run_dir.status()
        assert status["state"] == leaves and status["error"] in lines[0]


def test_a_resume_with_an_executable_that_is_not_lammps_keeps_the_checkpoints(tmp_path, monkeypatch, capsys):
    """An executable that fails on everything must not have the checkpoints it cannot read renamed
    ``*.unreadable`` (the run would then start afresh): it is refused as not LAMMPS."""
    params = SimulationParams(**{**TINY, "run_time": 2.0, "restart_interval": 0.5})
    run_dir = runner.run(params, tmp_path / "runs", progress=False, until=1.0).run_dir
    restarts = sorted(path.name for path in run_dir.path.glob("restart.*"))
    status = run_dir.status()
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(run_dir.path), "--no-progress", "--engine", "lmp", "--lmp", "false"]) == ERROR_EXIT
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "false exited with code 1, but LAMMPS produced no output" in err
    assert sorted(path.name for path in run_dir.path.glob("restart.*")) == restarts
    assert json.loads((run_dir / "status.json").read_text()) == status



@pytest.fixture
def unwritable():
    """``unwritable(path)`` makes a directory one no file can be made in: by its mode bits, or for root
    (whom mode bits do not stop) by the immutable attribute; undone at the end."""
    made = []

    def make(path):
        if os.geteuid() != 0:
            path.chmod(0o555)
        elif subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode != 0:
            pytest.skip("run as root, whom mode bits do not stop, where chattr +i is not available")
        made.append(path)

    yield make
    for path in made:
        if os.geteuid() != 0:
            path.chmod(0o755)
        else:
            subprocess.run(["chattr", "-i", str(path)], check=True)


@pytest.mark.parametrize("argv,expected", [
    pytest.param(["analyze", "run"], "the analysis writes analysis/ there: make it writable, or analyse a copy",
                 id="analyze-complete-run"),
    pytest.param(["run", "stopped", "--no-progress"], "a run writes its outputs there: make it writable",
                 id="continue-stopped-run"),
])
def test_a_run_directory_that_cannot_be_written_is_refused_in_one_line(tmp_path, monkeypatch, capsys, finished_run,
                                                                       unwritable, argv, expected):
    _prepare(tmp_path, monkeypatch, finished_run, {}, {})
    stopped = runner.run(SimulationParams(**{**TINY, "run_time": 2.0, "restart_interval": 0.5}), tmp_path,
                         progress=False, until=1.0).run_dir.path
    stopped.rename(tmp_path / "stopped")
    unwritable(tmp_path / argv[1])
    before = file_tree(tmp_path)
    code = cli.main(argv)
    lines = capsys.readouterr().err.splitlines()
    assert code == ERROR_EXIT
    assert len(lines) == 1 and lines[0].startswith(f"lmpgran: error: {tmp_path / argv[1]}: cannot be written ("), lines
    assert expected in lines[0]
    assert file_tree(tmp_path) == before


def test_a_read_only_cache_without_the_plugin_is_refused_in_one_line(tmp_path, monkeypatch, capsys, finished_run,
                                                                     unwritable):
    _prepare(tmp_path, monkeypatch, finished_run, {}, {CACHE: "{cwd}/cache"})
    (tmp_path / "cache").mkdir()
    unwritable(tmp_path / "cache")
    before = file_tree(tmp_path)
    assert cli.main(["run", "tiny.toml"]) == ERROR_EXIT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"lmpgran: error: parameter 'LMPGRAN_CACHE' = '{tmp_path}/cache' "
                                                   "is refused: expected a directory lmpgran can make and write "
                                                   f"files in ({tmp_path}/cache/plugins: "), lines
    assert file_tree(tmp_path) == before
