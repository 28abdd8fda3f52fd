"""``lmpgran runs``: the table of a runs tree, and refusals in the CLI's one-line style; no LAMMPS needed."""

import pytest

from lmpgran import cli
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

#: exit code of every refusal (LmpgranError and argparse's usage errors alike)
ERROR_EXIT = 2
PARAMS = SimulationParams(width=9.0, eta=1.0, gravity=0.004, run_time=100.0)


@pytest.fixture
def root(tmp_path):
    run_dir = RunDirectory.for_params(PARAMS, tmp_path / "runs")
    run_dir.write_params(PARAMS)
    run_dir.set_status("complete", step=PARAMS.n_steps)
    return tmp_path / "runs"


def test_runs_prints_one_line_per_run(root, capsys):
    assert cli.main(["runs", str(root), "--where", "eta=1", "--where", "width=9.0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["id", "status", "width", "bed_height", "eta", "k", "gravity", "seed", "run_time",
                                "time_done", "state"]
    assert lines[1].split() == [PARAMS.run_id, "complete", "9", "30", "1", "8000", "0.004", "1", "100", "100", "-"]
    assert lines[2] == "1 run: 1 complete"


def test_runs_defaults_to_runs_and_says_when_none_match(root, capsys, monkeypatch):
    monkeypatch.chdir(root.parent)
    assert cli.main(["runs", "--where", "eta=2"]) == 0
    assert capsys.readouterr().out == "no runs\n"


@pytest.mark.parametrize("argv, message", [
    (["--where", "colour=red"], "parameter '--where' = 'colour=red' is refused: expected NAME=VALUE"),
    (["--where", "eta=fast"], "parameter '--where eta' = 'fast' is refused: expected a finite number [1/tau]"),
    (["--where", "eta"], "parameter '--where' = 'eta' is refused"),
])
def test_bad_conditions_are_one_error_line(root, capsys, argv, message):
    assert cli.main(["runs", str(root), *argv]) == ERROR_EXIT
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == [captured.err.strip()] and captured.err.startswith("lmpgran: error: ")
    assert message in captured.err


def test_a_missing_root_is_one_error_line(tmp_path, capsys):
    assert cli.main(["runs", str(tmp_path / "nowhere")]) == ERROR_EXIT
    assert capsys.readouterr().err.startswith("lmpgran: error: parameter 'ROOT'")
