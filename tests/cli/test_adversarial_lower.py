"""Adversarial cases of issue #23 against the lower layers (engines, launchers, environment,
permissions): each is refused with the CLI's error exit code and one ``lmpgran: error:`` line, no
traceback; where the refusal comes before any work, nothing is written, and where a run had started,
it is marked failed.

Each case runs in a directory of its own holding FILES (and the case's files); ``{cwd}`` in a
case's argv or expected text stands for that directory.
"""

import json

import pytest
from conftest import file_tree

from lmpgran import cli
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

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
}
LMP = ["run", "tiny.toml", "--no-progress", "--engine", "lmp"]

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
]


def _prepare(tmp_path, monkeypatch, files: dict, env: dict) -> None:
    for name, data in {**FILES, **files}.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    (tmp_path / "bin/says-done").chmod(0o755)
    monkeypatch.chdir(tmp_path)
    for name, value in env.items():
        monkeypatch.setenv(name, value.format(cwd=tmp_path))


@pytest.mark.parametrize("argv,files,env,expected,leaves", [pytest.param(*case[1:], id=case[0]) for case in CASES])
def test_adversarial_case_is_refused_in_one_line(tmp_path, monkeypatch, capsys, argv, files, env, expected, leaves):
    _prepare(tmp_path, monkeypatch, files, env)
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

