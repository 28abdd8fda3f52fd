"""The Python API refuses arguments of the wrong kind with an LmpgranError of one line that names the
argument, what is wrong and what would be accepted, before anything is written (issue #23)."""

import json
import pickle

import pytest

import lmpgran
from lmpgran.engines.lammps import plugin, restitution
from lmpgran.errors import ParameterError
from lmpgran.lifecycle import runner
from lmpgran.model.params import SimulationParams

#: a bed of 18 disks for 20 tau (202 samples), well under a second
TINY = SimulationParams(width=3.0, bed_height=6.0, k=500.0, gravity=0.05, run_time=20.0, sample_interval=0.1)

# (id, call, text the message must hold)
CASES = [
    ("run-a-toml-path", lambda: lmpgran.run("p.toml"),
     "parameter 'params' = 'p.toml' is refused: expected a SimulationParams, e.g. SimulationParams(width=9.0) "
     "(SimulationParams.from_toml(path) reads one from a TOML file"),
    ("run-none", lambda: lmpgran.run(None), "parameter 'params' = None is refused: expected a SimulationParams"),
    ("run-runs-root-number", lambda: lmpgran.run(TINY, runs_root=5),
     "parameter 'runs_root' = 5 is refused: expected the directory of run directories: a str or a pathlib.Path"),
    ("run-runs-root-empty", lambda: lmpgran.run(TINY, runs_root=""), "parameter 'runs_root' = ''"),
    ("run-directory-none", lambda: lmpgran.run_directory(None),
     "parameter 'path' = None is refused: expected the path of a run directory"),
    ("analyze-number", lambda: lmpgran.analyze_run(123),
     "parameter 'path' = 123 is refused: expected the path of a run directory: a str or a pathlib.Path"),
    ("run-directory-object-number", lambda: lmpgran.RunDirectory(5.0), "parameter 'path' = 5.0"),
    ("params-misspelt", lambda: SimulationParams(widht=9),
     "parameter 'widht' = 9 is refused: expected one of the known parameters: bed_height, "),
    ("params-misspelt-names-the-close-one", lambda: SimulationParams(widht=9), "(the closest: width)"),
    ("params-two-close", lambda: SimulationParams(sample_intervall=1.0),
     "(the closest: sample_interval, dump_interval, profile_interval)"),
    ("mapping-misspelt", lambda: SimulationParams.from_mapping({"bed_hieght": 9}), "(the closest: bed_height)"),
    ("inelasticity-string", lambda: lmpgran.cached_inelasticity("x"),
     "parameter 'params' = 'x' is refused: expected a SimulationParams"),
]


@pytest.mark.parametrize("call,expected", [pytest.param(*case[1:], id=case[0]) for case in CASES])
def test_a_wrong_argument_is_a_one_line_lmpgran_error_and_writes_nothing(tmp_path, monkeypatch, call, expected):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(lmpgran.LmpgranError) as refused:
        call()
    message = str(refused.value)
    assert isinstance(refused.value, ParameterError) and len(message.splitlines()) == 1
    assert expected in message
    assert not any(tmp_path.iterdir())


def test_an_unknown_parameter_far_from_every_name_lists_the_known_ones_only():
    with pytest.raises(ParameterError) as refused:
        SimulationParams(colour=3)
    assert str(refused.value).endswith(", width")


def test_parameters_still_pickle_copy_and_replace():
    """SimulationParams refuses unknown keywords in __new__: pickling (which calls it without any) and
    replace() (which calls it with every field) still work."""
    assert pickle.loads(pickle.dumps(TINY)) == TINY
    assert TINY.replace(width=4.0).width == 4.0


@pytest.mark.lammps
def test_a_discard_time_past_the_series_says_how_many_samples_the_run_has(tmp_path):
    """analyze_run(discard=1e9) is refused naming the discard and the run's samples, not a 'frames'
    setting; no analysis directory is left behind."""
    run_dir = runner.run(TINY, tmp_path, progress=False).run_dir
    with pytest.raises(ParameterError) as refused:
        lmpgran.analyze_run(run_dir.path, discard=1e9)
    message = str(refused.value)
    assert message.startswith("parameter 'discard' = 1000000000.0 is refused: expected a number of tau in [0, ")
    times = run_dir.series()["time"]
    assert (f"leaving the >= 10 samples an analysis needs (the run has {len(times)}, the last at {times.iloc[-1]:g} "
            "tau)") in message
    assert not (run_dir / "analysis").exists()


@pytest.fixture
def measured(monkeypatch):
    """e' measurements counted and stubbed at 0.125 (no LAMMPS)."""
    calls = []

    def measure(params, plugin_file=None):
        calls.append(params)
        return 0.125

    monkeypatch.setattr(restitution, "measured_inelasticity", measure)
    return calls


@pytest.mark.parametrize("entry", [{"inelasticity": "x"}, {"inelasticity": None}, {"inelasticity": 1.5},
                                   {"inelasticity": True}, [0.1], "0.1", {}],
                         ids=["text", "null", "above-1", "bool", "list", "string", "empty"])
def test_a_bad_entry_of_the_inelasticity_cache_is_measured_again_and_rewritten(tmp_path, monkeypatch, measured,
                                                                              entry):
    monkeypatch.setenv(plugin.CACHE_VARIABLE, str(tmp_path))
    key = restitution.inelasticity_key(TINY)
    (tmp_path / restitution.CACHE_FILE).write_text(json.dumps({key: entry}))
    assert lmpgran.cached_inelasticity(TINY) == 0.125 and len(measured) == 1
    assert json.loads((tmp_path / restitution.CACHE_FILE).read_text())[key]["inelasticity"] == 0.125


@pytest.mark.parametrize("cache", ["/proc", "{tmp}/afile", "{tmp}/afile/sub"], ids=["proc", "a-file", "under-a-file"])
def test_an_inelasticity_cache_that_cannot_be_written_gives_the_value_with_a_warning(tmp_path, monkeypatch, measured,
                                                                                     cache):
    (tmp_path / "afile").write_text("")
    monkeypatch.setenv(plugin.CACHE_VARIABLE, cache.format(tmp=tmp_path))
    with pytest.warns(UserWarning, match=r"e' is not cached: parameter 'LMPGRAN_CACHE' = .* is refused: expected a "
                                         r"directory lmpgran can make and write files in"):
        assert lmpgran.cached_inelasticity(TINY) == 0.125
    assert (tmp_path / "afile").read_text() == ""


@pytest.mark.parametrize("cache", ["/proc", "{tmp}/afile"], ids=["proc", "a-file"])
def test_a_plugin_cache_that_cannot_be_written_is_a_one_line_error_naming_the_variable(tmp_path, monkeypatch, cache):
    (tmp_path / "afile").write_text("")
    monkeypatch.setenv(plugin.CACHE_VARIABLE, cache.format(tmp=tmp_path))
    with pytest.raises(ParameterError) as refused:
        plugin.ensure_wheel_plugin()
    message = str(refused.value)
    assert message.startswith("parameter 'LMPGRAN_CACHE' = ") and len(message.splitlines()) == 1
    assert "set LMPGRAN_CACHE to one, or unset it for ~/.cache/lmpgran" in message
