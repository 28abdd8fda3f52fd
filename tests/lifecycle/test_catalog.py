"""The table of runs under a directory (lmpgran.lifecycle.catalog); no LAMMPS needed.

Run directories are written as the runner writes them (RunDirectory.write_params, set_status,
analysis/index.json naming the latest analysis); the expected rows are those parameters.
"""

import json
import math

import pandas as pd
import pytest

import lmpgran
from lmpgran.analysis import run_analysis
from lmpgran.errors import ParameterError
from lmpgran.lifecycle import catalog
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

NARROW = SimulationParams(width=9.0, eta=1.0, gravity=0.004, run_time=100.0)
WIDE = SimulationParams(width=20.0, eta=0.5, gravity=0.004, run_time=100.0, seed=2)


def _run(root, params, state=None, step=None, analysed=None) -> RunDirectory:
    run_dir = RunDirectory.for_params(params, root)
    run_dir.write_params(params)
    if state:
        run_dir.set_status(state, step=step)
    if analysed:
        (run_dir / "analysis" / "k1").mkdir(parents=True)
        (run_dir / "analysis" / "index.json").write_text(json.dumps({"latest": "k1", "analyses": {"k1": {}}}))
        (run_dir / "analysis" / "k1" / "summary.json").write_text(json.dumps({"state": analysed}))
    return run_dir


@pytest.fixture
def root(tmp_path):
    root = tmp_path / "runs"
    _run(root, NARROW, "complete", NARROW.n_steps, analysed="1D")
    _run(root, WIDE, "stopped", 1000)
    return root


def test_the_table_holds_each_runs_parameters_status_time_and_state(root):
    table = lmpgran.runs_table(root)
    assert list(table.columns) == list(catalog.COLUMNS)
    narrow, wide = (table.set_index("id").loc[p.run_id] for p in (NARROW, WIDE))
    assert (narrow["status"], narrow["state"], narrow["width"], narrow["eta"]) == ("complete", "1D", 9.0, 1.0)
    assert narrow["time_done"] == pytest.approx(NARROW.run_time, rel=1e-4)       # n_steps x dt
    assert (wide["status"], wide["seed"], wide["k"]) == ("stopped", 2, 8000.0)
    assert wide["time_done"] == 1000 * WIDE.time_step and pd.isna(wide["state"])          # not analysed


@pytest.mark.parametrize("where, expected", [
    ({"eta": 1}, [NARROW]), ({"eta": 1.0}, [NARROW]), (["eta=1"], [NARROW]), (["eta=1.000"], [NARROW]),
    (["gravity=0.004"], [NARROW, WIDE]), (["status=stopped"], [WIDE]), (["state=1D"], [NARROW]),
    (["width=20", "seed=2"], [WIDE]), (["width=20", "seed=1"], []), ({"dump_interval": 0}, [NARROW, WIDE]),
])
def test_where_matches_numbers_as_numbers(root, where, expected):
    assert sorted(lmpgran.runs_table(root, where)["id"]) == sorted(p.run_id for p in expected)


@pytest.mark.parametrize("where, message", [
    (["etaa=1"], "parameter '--where' = 'etaa=1' is refused: expected NAME=VALUE, NAME one of status, state, width"),
    (["eta"], "parameter '--where' = 'eta' is refused"),
    (["eta=abc"], r"parameter '--where eta' = 'abc' is refused: expected a finite number \[1/tau\]"),
    (["eta=nan"], "a finite number"), (["seed=1.5"], "a whole number"),
    ({"bed_layout": "hex"}, "one of square, triangular"),
])
def test_unknown_names_and_unparsable_values_are_refused(root, where, message):
    with pytest.raises(ParameterError, match=message):
        lmpgran.runs_table(root, where)


def test_unreadable_directories_are_listed_with_the_reason_and_others_are_searched(root):
    corrupt = _run(root / "calibration", SimulationParams(width=5.0))
    (corrupt / "status.json").write_text("{not json")
    (root / "0123456789abcdef").mkdir()                   # named like a run, nothing in it
    (root / "notes").mkdir()                              # neither: searched, not listed
    table = catalog.runs_table(root).set_index("id")
    assert len(table) == 4
    bad = table.loc[f"calibration/{corrupt.path.name}"]
    assert bad["status"] == "unreadable" and "status.json: not readable as JSON" in bad["note"]
    assert math.isnan(bad["width"])
    assert table.loc["0123456789abcdef", "note"] == "named like a run but holds no params.json"
    # they cannot be ruled out by a parameter, but they are not complete
    assert set(catalog.runs_table(root, ["width=9"])["status"]) == {"complete", "unreadable"}
    assert list(catalog.runs_table(root, ["status=complete"])["id"]) == [NARROW.run_id]
    text = catalog.format_table(catalog.runs_table(root))
    count = next(line for line in text.splitlines() if line.startswith("4 runs: "))
    assert sorted(count.removeprefix("4 runs: ").split(", ")) == ["1 complete", "1 stopped", "2 unreadable"]
    assert f"note: calibration/{corrupt.path.name}: " in text


def test_a_run_directory_as_root_lists_itself(root):
    table = catalog.runs_table(root / NARROW.run_id)
    assert list(table["id"]) == [NARROW.run_id]


def test_a_root_that_is_no_directory_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="parameter 'ROOT'"):
        catalog.runs_table(tmp_path / "nowhere")


def test_the_analysis_files_are_the_analyses():
    """catalog names the analysis files without importing run_analysis; they must be the same."""
    assert (catalog.ANALYSIS_DIR, catalog.INDEX_FILE, catalog.SUMMARY_FILE) == (
        run_analysis.ANALYSIS_DIR, run_analysis.INDEX_FILE, run_analysis.SUMMARY_FILE)
