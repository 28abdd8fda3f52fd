"""The Python API of ``import lmpgran``, README's "From Python" example, and the examples/ files."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import lmpgran
from lmpgran.campaign.sweep import Sweep
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

REPOSITORY = Path(__file__).resolve().parents[1]
#: README's example simulates 3000 tau (about a minute); the test runs it for 20 tau (~2 s)
README_RUN_TIME, TEST_RUN_TIME = "run_time=3000.0", "run_time=20.0"


def readme_python_example() -> str:
    """The first ```python block of README's "From Python" section."""
    section = (REPOSITORY / "README.md").read_text().split("\n## From Python\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.mark.parametrize("name", lmpgran.__all__)
def test_every_public_name_is_the_object_of_its_module(name):
    if name == "__version__":
        assert lmpgran.__version__ == metadata.version("lmpgran")
        return
    module = importlib.import_module(lmpgran._EXPORTS[name])
    assert getattr(lmpgran, name) is getattr(module, name)
    assert name in dir(lmpgran)


def test_the_names_the_lead_relies_on_are_public():
    # run and RunResult come from lifecycle.runner (the lifecycle is being rewritten behind them)
    assert {"SimulationParams", "run", "RunResult", "RunDirectory", "analyze_run", "Sweep", "run_sweep",
            "calibrate", "LmpgranError", "ParameterError"} <= set(lmpgran.__all__)
    assert lmpgran._EXPORTS["run"] == lmpgran._EXPORTS["RunResult"] == "lmpgran.lifecycle.runner"


def test_unknown_names_raise_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulate'"):
        lmpgran.simulate


def test_import_lmpgran_loads_none_of_its_modules(tmp_path):
    code = "import sys, lmpgran; print(*sorted(m for m in sys.modules if m.startswith('lmpgran.') or m == 'numpy'))"
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert result.stdout.split() == []


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    code = readme_python_example()
    assert code.count(README_RUN_TIME) == 1
    monkeypatch.chdir(tmp_path)                      # its runs/ goes here
    namespace = {}
    exec(compile(code.replace(README_RUN_TIME, TEST_RUN_TIME), "README.md", "exec"), namespace)
    params, series, summary = namespace["params"], namespace["series"], namespace["summary"]
    assert params.run_time == 20.0
    # one sample every sample_every steps, from step 0 up to n_steps
    assert len(series) == params.n_steps // params.sample_every + 1
    assert list((tmp_path / "runs" / params.run_id / "analysis").glob("*/summary.json"))
    assert summary["state"] in ("1D", "2D", "bistable")
    # e'b' with the e' measured in LAMMPS: within 1 % of the closed form (docs/model.md §2)
    assert summary["eb"] == pytest.approx(params.inelasticity_times_height, rel=0.01)
    out = capsys.readouterr().out
    assert f"{params.run_id}: <CM_y> = " in out and "state of the second half: " in out
    # the example sets the demo's dump interval: the solid structure is measured, not left out
    assert params.dump_interval == 10.0 and summary["solid_fraction"] is not None
    assert summary["structure_source"] == "dump"


@pytest.mark.parametrize("name", __import__("lmpgran.analysis").analysis.__all__)
def test_every_analysis_name_is_the_object_of_its_submodule(name):
    import lmpgran.analysis

    module = importlib.import_module(lmpgran.analysis._EXPORTS[name])
    assert getattr(lmpgran.analysis, name) is getattr(module, name) and name in dir(lmpgran.analysis)


def test_the_analysis_names_readme_shows_import_from_lmpgran_analysis():
    names = re.findall(r"`(\w+)`", (REPOSITORY / "README.md").read_text().split("\n## From Python\n", 1)[1])
    assert {"OrderParameter", "DimensionState", "PackingProfile"} <= set(names)
    import lmpgran.analysis
    assert {"OrderParameter", "DimensionState", "PackingProfile"} <= set(lmpgran.analysis.__all__)


def test_example_files_parse():
    params = SimulationParams.from_toml(REPOSITORY / "examples" / "params.toml")
    assert (params.width, params.bed_height, params.eta, params.run_time) == (12.0, 30.0, 1.0, 2000.0)
    sweep = Sweep.from_toml(REPOSITORY / "examples" / "sweep.toml")
    assert sweep.name == "example-narrow-wide"
    assert [(p.eta, p.width) for p in sweep.points] == [(0.38, 9.0), (0.38, 40.0), (1.0, 9.0), (1.0, 40.0)]
    # the Fig. 5 sweeps of docs/results.md §5: the widths of its table, b' = 20
    below = Sweep.from_toml(REPOSITORY / "examples" / "fig5-below.toml")
    above = Sweep.from_toml(REPOSITORY / "examples" / "fig5-above.toml")
    assert [p.width for p in below.points] == [13.0, 16.0, 19.0, 22.0, 26.0]
    assert [p.width for p in above.points] == [10.0, 13.0, 15.0, 17.0, 18.0, 19.0, 20.0, 23.0, 26.0]
    assert {(p.bed_height, p.eta) for p in below.points + above.points} == {(20.0, 1.591623), (20.0, 2.8)}


def test_a_parameter_error_survives_pickling():
    """A worker process's ParameterError reaches the caller whole (concurrent.futures pickles it)."""
    import pickle

    error = lmpgran.ParameterError("eta", 128.0, "a number below sqrt(2k)")
    again = pickle.loads(pickle.dumps(error))
    assert (type(again), str(again), again.field, again.value) == (type(error), str(error), "eta", 128.0)


def test_user_facing_objects_print_what_they_are(tmp_path):
    run_dir = lmpgran.RunDirectory(tmp_path / "nowhere")
    assert repr(run_dir) == f"RunDirectory({str(tmp_path / 'nowhere')!r}, state='new')"
    (tmp_path / "nowhere").mkdir()
    (tmp_path / "nowhere" / "status.json").write_text("garbage")
    assert repr(run_dir).endswith("state='unreadable')")          # a repr never raises
    sweep = Sweep.from_toml(REPOSITORY / "examples" / "sweep.toml")
    assert repr(sweep) == "Sweep('example-narrow-wide', 4 points, grid: eta=[0.38, 1.0], width=[9.0, 40.0])"
