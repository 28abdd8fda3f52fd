"""Adversarial cases of issue #23 against study and preset directories: every file that ``lmpgran
boundary`` or ``lmpgran reproduce --report-only`` reads back, made corrupt, empty, of the wrong kind or
of the wrong type (a directory for a file, a file for a directory), deleted, or locked by another
process.  Each is refused with the CLI's error exit code and one ``lmpgran: error:`` line naming the
file, no traceback, and the directory tree unchanged.

One tiny boundary study and the smoke preset are run once; each case changes a copy of them.
"""

import fcntl
import json
import shutil
from pathlib import Path

import pytest
from conftest import file_tree

from lmpgran import cli
from lmpgran.campaign import boundary
from lmpgran.campaign.stopping import StoppingRule

pytestmark = pytest.mark.lammps        # runs LAMMPS

#: exit code of every refusal
ERROR_EXIT = 2
#: 36-72 disks, runs of at most 60 tau (tests/campaign/test_boundary.py's tiny study)
TINY = boundary.Study(name="tiny", lines=((6.0, 2.0),), base={"sample_interval": 0.1, "restart_interval": 10.0},
                      narrow_width=3.0, cm_ratio=1.0, calibration_times=(10.0, 30.0), calibration_tolerance=0.5,
                      max_probes=2, min_width=2.0, max_width=12.0, segment_time=20.0, cap_time=60.0,
                      rule=StoppingRule(transient_time=10.0, min_time=20.0, rel_error=0.5))
BOUNDARY = ["boundary", "tiny.toml", "--root", "st", "--workers", "1"]
REPORT = ["reproduce", "--smoke", "--report-only", "--root", "rp"]


def _write(path: Path, data) -> None:
    """``data`` into ``path``: bytes as they are, anything else as JSON."""
    path.write_bytes(data if isinstance(data, bytes) else json.dumps(data).encode())


def _edit(path: Path, change) -> None:
    """The JSON record of ``path`` changed by ``change`` (a function of the record that changes it)."""
    record = json.loads(path.read_text())
    change(record)
    _write(path, record)


def _a_directory(path: Path) -> None:
    """A directory where the file ``path`` was."""
    shutil.rmtree(path) if path.is_dir() else path.unlink()
    path.mkdir()
    (path / "x").write_text("x")


def _runs(directory: Path) -> list[Path]:
    """The run directories directly under ``directory``, by name."""
    return sorted(p for p in directory.iterdir() if (p / "params.json").exists())


# ----- the study ------------------------------------------------------------------------------

def _width(study: Path) -> Path:
    return _runs(study / "runs")[0]


def _probe(study: Path) -> Path:
    return _runs(study / "runs" / "calibration")[0]


def _held_lock(path: Path):
    """Hold the lock of ``path`` (as another lmpgran process would) until the case ends."""
    handle = open(path, "a")
    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    _held_lock.handles.append(handle)


_held_lock.handles = []

def _with_gravity_text(directory: Path) -> bytes:
    """The calibration table of ``directory`` with its first row's g a word."""
    header, row, *rest = (directory / "calibrations.csv").read_bytes().split(b"\n")
    cells = row.split(b",")
    cells[header.split(b",").index(b"gravity")] = b"heavy"
    return b"\n".join([header, b",".join(cells), *rest])


# (id, change of the study directory st/tiny, text the message must hold)
STUDY_CASES = [
    ("plan-garbage", lambda d: _write(d / "plan.json", b"garbage"), "plan.json: not readable as JSON (Expecting value"),
    ("plan-empty", lambda d: _write(d / "plan.json", b""), "plan.json: is empty, not a JSON record; delete it and run "
     "the study again (its runs are kept and reused)"),
    ("plan-binary", lambda d: _write(d / "plan.json", b"\xff\xfe\x00\x01"), "plan.json: not readable as JSON ("),
    ("plan-a-list", lambda d: _write(d / "plan.json", []), "plan.json: holds a list, expected an object"),
    ("plan-no-lines", lambda d: _write(d / "plan.json", {}), "plan.json: 'lines' is missing, expected an object"),
    ("plan-lines-a-list", lambda d: _edit(d / "plan.json", lambda r: r.update(lines=[1])),
     "plan.json: 'lines' is a list, expected an object"),
    ("plan-no-g-start", lambda d: _edit(d / "plan.json", lambda r: r["lines"]["b6-eta2"].pop("g_start")),
     "plan.json: 'lines.b6-eta2.g_start' is missing, expected a number"),
    ("plan-g-start-text", lambda d: _edit(d / "plan.json", lambda r: r["lines"]["b6-eta2"].update(g_start="0.01")),
     "plan.json: 'lines.b6-eta2.g_start' is a string, expected a number"),
    ("plan-g-start-null", lambda d: _edit(d / "plan.json", lambda r: r["lines"]["b6-eta2"].update(g_start=None)),
     "plan.json: 'lines.b6-eta2.g_start' is null, expected a number"),
    ("plan-a-directory", lambda d: _a_directory(d / "plan.json"), "plan.json: is a directory, not a JSON file"),
    ("timing-garbage", lambda d: _write(d / "timing.json", b"{garbage"), "timing.json: not readable as JSON"),
    ("timing-empty", lambda d: _write(d / "timing.json", b"\n"), "timing.json: is empty, not a JSON record"),
    ("timing-no-invocations", lambda d: _write(d / "timing.json", {}),
     "timing.json: 'invocations' is missing, expected a list"),
    ("timing-invocations-a-number", lambda d: _write(d / "timing.json", {"invocations": 3}),
     "timing.json: 'invocations' is the int 3, expected a list"),
    ("timing-wall-time-text", lambda d: _edit(d / "timing.json", lambda r: r["invocations"][0].update(wall_time_s="1")),
     "timing.json: 'invocations[0].wall_time_s' is a string, expected a number"),
    ("timing-a-directory", lambda d: _a_directory(d / "timing.json"), "timing.json: is a directory, not a JSON file"),
    ("manifest-garbage", lambda d: _write(_width(d) / "manifest.json", b"garbage"),
     "manifest.json: not readable as JSON (Expecting value: line 1 column 1 (char 0)); restore it, or delete the "
     "run directory to run the run again"),
    ("manifest-empty-object", lambda d: _write(_width(d) / "manifest.json", {}),
     "manifest.json: 'n_atoms' is missing, expected a whole number >= 0"),
    ("manifest-empty-file", lambda d: _write(_width(d) / "manifest.json", b""), "manifest.json: is empty"),
    ("manifest-a-list", lambda d: _write(_width(d) / "manifest.json", [1]), "manifest.json: holds a list"),
    ("manifest-atoms-text", lambda d: _edit(_width(d) / "manifest.json", lambda r: r.update(n_atoms="36")),
     "manifest.json: 'n_atoms' is a string, expected a whole number >= 0"),
    ("manifest-segments-missing", lambda d: _edit(_width(d) / "manifest.json", lambda r: r.pop("segments")),
     "manifest.json: 'segments' is missing, expected a list"),
    ("manifest-segment-steps-negative",
     lambda d: _edit(_width(d) / "manifest.json", lambda r: r["segments"][0].update(steps=-5)),
     "manifest.json: 'segments[0].steps' is the int -5, expected a whole number >= 0"),
    ("manifest-of-a-probe", lambda d: _write(_probe(d) / "manifest.json", {}), "manifest.json: 'n_atoms' is missing"),
    ("manifest-a-directory", lambda d: _a_directory(_width(d) / "manifest.json"),
     "manifest.json: is a directory, not a JSON file"),
    ("status-without-step", lambda d: _edit(_width(d) / "status.json", lambda r: r.pop("step")),
     "status.json: 'step' is missing, expected a whole number >= 0; delete it; running the same command again "
     "resumes the run"),
    ("status-step-text", lambda d: _edit(_width(d) / "status.json", lambda r: r.update(step="100")),
     "status.json: 'step' is a string, expected a whole number >= 0"),
    ("status-step-fraction", lambda d: _edit(_width(d) / "status.json", lambda r: r.update(step=1.5)),
     "status.json: 'step' is the float 1.5, expected a whole number >= 0"),
    ("status-state-unknown", lambda d: _edit(_width(d) / "status.json", lambda r: r.update(state="done")),
     "status.json: 'state' is a string, expected one of 'running', 'interrupted', 'failed', 'stopped', 'complete'"),
    ("status-garbage", lambda d: _write(_width(d) / "status.json", b"garbage"), "status.json: not readable as JSON"),
    ("status-of-a-probe-without-step", lambda d: _edit(_probe(d) / "status.json", lambda r: r.pop("step")),
     "status.json: 'step' is missing"),
    ("calibration-table-garbage", lambda d: _write(d / "calibrations.csv", b"garbage\n"),
     "calibrations.csv: column 'eta' is missing, expected numbers"),
    ("calibration-table-gravity-text", lambda d: _write(d / "calibrations.csv", _with_gravity_text(d)),
     "calibrations.csv: column 'gravity' is of type "),
    ("locked-by-another-process", lambda d: _held_lock(d / "study.lock"),
     "st/tiny: the study is being run by another process; wait for it to end, or stop it"),
]


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory) -> Path:
    """The tiny study run to its end through the command line: the directory holding tiny.toml and st/tiny."""
    directory = tmp_path_factory.mktemp("study")
    (directory / "tiny.toml").write_text(boundary.study_toml(TINY))
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(directory)
        assert cli.main(BOUNDARY) == 0
    return directory


def _refused(capsys, argv: list[str], tree_root: Path) -> str:
    """Run ``argv``: the one line of its refusal, after checking the exit code and that ``tree_root``'s
    tree is unchanged."""
    capsys.readouterr()
    before = file_tree(tree_root)
    try:
        code = cli.main(argv)
    finally:
        for handle in _held_lock.handles:
            handle.close()
        _held_lock.handles.clear()
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert code == ERROR_EXIT, captured
    assert len(lines) == 1 and lines[0].startswith("lmpgran: error: "), captured.err
    assert "Traceback" not in captured.err + captured.out
    assert file_tree(tree_root) == before
    return lines[0]


@pytest.mark.parametrize("change,expected", [pytest.param(*case[1:], id=case[0]) for case in STUDY_CASES])
def test_a_corrupt_study_directory_is_refused_in_one_line(tmp_path, monkeypatch, capsys, tiny_study, change, expected):
    shutil.copytree(tiny_study, tmp_path, dirs_exist_ok=True)
    monkeypatch.chdir(tmp_path)
    change(tmp_path / "st" / "tiny")
    line = _refused(capsys, BOUNDARY, tmp_path)
    assert expected in line, line


@pytest.mark.parametrize("change,expected", [pytest.param(*case[1:], id="plan-" + case[0]) for case in STUDY_CASES
                                             if case[0].startswith("plan-")])
def test_the_plan_of_a_corrupt_study_is_refused_in_one_line(tmp_path, monkeypatch, capsys, tiny_study, change,
                                                            expected):
    shutil.copytree(tiny_study, tmp_path, dirs_exist_ok=True)
    monkeypatch.chdir(tmp_path)
    change(tmp_path / "st" / "tiny")
    line = _refused(capsys, BOUNDARY[:2] + ["--plan", "--root", "st"], tmp_path)
    assert expected in line, line


def test_a_study_directory_read_back_whole_still_resumes_to_the_same_boundary(tmp_path, monkeypatch, capsys,
                                                                             tiny_study):
    """The checks refuse nothing that lmpgran writes itself: a rerun of the finished study replays it."""
    shutil.copytree(tiny_study, tmp_path, dirs_exist_ok=True)
    monkeypatch.chdir(tmp_path)
    result = json.loads((tmp_path / "st" / "tiny" / "boundary.json").read_text())
    assert cli.main(BOUNDARY) == 0
    assert json.loads((tmp_path / "st" / "tiny" / "boundary.json").read_text()) == result


# ----- the preset ---------------------------------------------------------------------------

def _sweep_run(preset: Path) -> Path:
    return _runs(preset / "runs")[0]


def _summary(run: Path, name: str = "summary.json") -> Path:
    (found,) = run.glob(f"analysis/*/{name}")
    return found


def _transition_run(preset: Path) -> Path:
    return _runs(preset / "transition" / "runs")[0]


def _search(preset: Path) -> Path:
    return preset / "transition" / "b10" / "transition.json"


# (id, change of the preset directory rp/smoke, text the message must hold)
PRESET_CASES = [
    ("timing-garbage", lambda d: _write(d / "timing.json", b"garbage"),
     "timing.json: not readable as JSON (Expecting value: line 1 column 1 (char 0)); delete it and run the preset "
     "again (its runs are kept and reused)"),
    ("timing-empty", lambda d: _write(d / "timing.json", b""), "timing.json: is empty, not a JSON record"),
    ("timing-no-invocations", lambda d: _write(d / "timing.json", {"runs": []}),
     "timing.json: 'invocations' is missing, expected a list"),
    ("timing-invocation-empty", lambda d: _write(d / "timing.json", {"invocations": [{}]}),
     "timing.json: 'invocations[0].started' is missing, expected a string"),
    ("timing-stage-text", lambda d: _edit(d / "timing.json", lambda r: r["invocations"][0]["stages"].update(sweeps="9")),
     "timing.json: 'invocations[0].stages.sweeps' is a string, expected a number"),
    ("timing-workers-negative", lambda d: _edit(d / "timing.json", lambda r: r["invocations"][0].update(workers=-1)),
     "timing.json: 'invocations[0].workers' is the int -1, expected a whole number >= 0 or null"),
    ("timing-a-directory", lambda d: _a_directory(d / "timing.json"),
     "timing.json: is a directory, not a file; the preset rewrites it: move it away"),
    ("calibrations-garbage", lambda d: _write(d / "calibrations.csv", b"garbage\n1,2\n"),
     "calibrations.csv: has no column 'eta'; delete it and run the preset again"),
    ("calibrations-empty", lambda d: _write(d / "calibrations.csv", b""),
     "calibrations.csv: cannot be read as a table (No columns to parse from file)"),
    ("calibrations-binary", lambda d: _write(d / "calibrations.csv", b"\xff\xfe\x00garbage\x00"),
     "calibrations.csv: "),
    ("calibrations-gravity-text", lambda d: _write(d / "calibrations.csv", _with_gravity_text(d)),
     "calibrations.csv: column 'gravity' holds"),
    ("calibrations-a-directory", lambda d: _a_directory(d / "calibrations.csv"),
     "calibrations.csv: is a directory, not a table"),
    ("calibrations-other-preset", lambda d: _write(d / "calibrations.csv", (d / "calibrations.csv").read_bytes()
                                                   .split(b"\n")[0] + b"\n"),
     "calibrations.csv has no calibration for b = 10, eta = 7.07"),
    ("layout-garbage", lambda d: _write(d / "layout.json", b"garbage"), "layout.json: not readable as JSON"),
    ("layout-empty", lambda d: _write(d / "layout.json", b" "), "layout.json: is empty, not a JSON record"),
    ("layout-mode-unknown", lambda d: _write(d / "layout.json", {"mode": "elsewhere"}),
     "layout.json: 'mode' is a string, expected one of 'local', 'exported', 'search'"),
    ("layout-a-list", lambda d: _write(d / "layout.json", ["local"]), "layout.json: holds a list"),
    ("layout-exported-nowhere", lambda d: _write(d / "layout.json", {"mode": "exported"}),
     "layout.json: an exported layout without its 'export_dir'"),
    ("layout-export-dir-a-number", lambda d: _write(d / "layout.json", {"mode": "exported", "export_dir": 3}),
     "layout.json: 'export_dir' is the int 3, expected a string"),
    ("layout-missing", lambda d: (d / "layout.json").unlink(), "holds no sweeps or search yet (no layout.json)"),
    ("layout-a-directory", lambda d: _a_directory(d / "layout.json"), "layout.json: is a directory"),
    ("transition-garbage", lambda d: _write(_search(d), b"garbage"), "transition.json: not readable as JSON"),
    ("transition-empty", lambda d: _write(_search(d), b""), "transition.json: is empty"),
    ("transition-bracket-text", lambda d: _edit(_search(d), lambda r: r.update(eta_bracket="10-20")),
     "transition.json: 'eta_bracket' is a string, expected a list of two numbers"),
    ("transition-bracket-one-end", lambda d: _edit(_search(d), lambda r: r.update(eb_bracket=[1.0])),
     "transition.json: 'eb_bracket' is a list, expected a list of two numbers"),
    ("transition-no-points", lambda d: _edit(_search(d), lambda r: r.pop("points")),
     "transition.json: 'points' is missing, expected a list"),
    ("transition-run-id-a-number", lambda d: _edit(_search(d), lambda r: r["points"][0].update(run_id=7)),
     "transition.json: 'points[0].run_id' is the int 7, expected a string"),
    ("transition-flat-text", lambda d: _edit(_search(d), lambda r: r["points"][1].update(flat="yes")),
     "transition.json: 'points[1].flat' is a string, expected true or false"),
    ("transition-missing", lambda d: _search(d).unlink(), "no transition search"),
    ("transition-other-settings", lambda d: _edit(_search(d), lambda r: r["settings"].update(max_points=99)),
     "was run with other transition settings than the preset's"),
    ("summary-garbage", lambda d: _write(_summary(_sweep_run(d)), b"garbage"),
     "summary.json: not readable as JSON (Expecting value: line 1 column 1 (char 0)); delete "),
    ("summary-empty", lambda d: _write(_summary(_sweep_run(d)), b""), "summary.json: is empty"),
    ("summary-a-list", lambda d: _write(_summary(_sweep_run(d)), []), "summary.json: holds a list"),
    ("summary-alpha-text", lambda d: _edit(_summary(_sweep_run(d)), lambda r: r.update(alpha="1.5")),
     "summary.json: 'alpha' is a string, expected a number, true, false or null"),
    ("summary-state-a-number", lambda d: _edit(_summary(_sweep_run(d)), lambda r: r.update(state=2)),
     "summary.json: 'state' is the int 2, expected a string or null"),
    ("summary-interval-three", lambda d: _edit(_summary(_sweep_run(d)), lambda r: r.update(alpha_interval=[1, 2, 3])),
     "summary.json: 'alpha_interval' is a list, expected two numbers or nulls, or null"),
    ("summary-field-missing", lambda d: _edit(_summary(_sweep_run(d)), lambda r: r.pop("mean_L")),
     "summary.json: 'mean_L' is missing"),
    ("summary-of-a-transition-run", lambda d: _write(_summary(_transition_run(d)), b"{"),
     "transition run "),
    ("analysis-settings-garbage", lambda d: _write(_summary(_sweep_run(d), "settings.json"), b"garbage"),
     "settings.json: not readable as JSON"),
    ("summary-a-directory", lambda d: _a_directory(_summary(_sweep_run(d))), "summary.json: is a directory"),
    ("analysis-deleted", lambda d: shutil.rmtree(_sweep_run(d) / "analysis"),
     "not analysed (or its analysis is older than the run)); run lmpgran reproduce --smoke without --report-only"),
    ("run-deleted", lambda d: shutil.rmtree(_sweep_run(d)), "1 of 7 runs have no analysis to report (first: width run"),
    ("every-run-deleted", lambda d: [shutil.rmtree(run) for run in _runs(d / "runs")],
     "4 of 7 runs have no analysis to report"),
    ("transition-run-deleted", lambda d: shutil.rmtree(_transition_run(d)),
     "have no analysis to report (first: transition run "),
    ("run-failed", lambda d: _edit(_sweep_run(d) / "status.json", lambda r: r.update(state="failed")),
     ": its run is failed); run lmpgran reproduce --smoke without --report-only to run and analyse them, or give "
     "--allow-missing to report without them"),
    ("run-status-garbage", lambda d: _write(_sweep_run(d) / "status.json", b"garbage"),
     "status.json: not readable as JSON"),
    ("run-status-without-step", lambda d: _edit(_sweep_run(d) / "status.json", lambda r: r.pop("step")),
     "status.json: 'step' is missing"),
    ("run-manifest-empty-object", lambda d: _write(_sweep_run(d) / "manifest.json", {}),
     "manifest.json: 'n_atoms' is missing"),
    ("run-manifest-garbage", lambda d: _write(_sweep_run(d) / "manifest.json", b"garbage"),
     "manifest.json: not readable as JSON"),
    ("report-a-directory", lambda d: _a_directory(d / "report.md"),
     "report.md: is a directory, not a file; the preset rewrites it: move it away"),
    ("claims-a-directory", lambda d: _a_directory(d / "claims.json"), "claims.json: is a directory, not a file"),
    ("results-a-directory", lambda d: _a_directory(d / "results.parquet"), "results.parquet: is a directory"),
    ("results-csv-a-directory", lambda d: _a_directory(d / "results.csv"), "results.csv: is a directory"),
    ("preset-json-a-directory", lambda d: _a_directory(d / "preset.json"), "preset.json: is a directory"),
    ("figures-a-file", lambda d: (shutil.rmtree(d / "figures"), _write(d / "figures", b"x")),
     "figures: is a file, not the directory of the figures; move it away"),
    ("figure-a-directory", lambda d: _a_directory(d / "figures" / "fig2_p_of_L.png"),
     "fig2_p_of_L.png: is a directory, not a figure"),
    ("preset-missing", lambda d: shutil.rmtree(d),
     "rp/smoke: no such preset directory; run lmpgran reproduce --smoke first (--root says where)"),
    ("locked-by-another-process", lambda d: _held_lock(d / "preset.lock"),
     "rp/smoke: the preset is being reproduced by another process; wait for it to end, or stop it"),
]


@pytest.fixture
def preset_copy(tmp_path, monkeypatch, smoke_preset) -> Path:
    """A copy of the smoke preset at ``rp/smoke`` under the current directory (tmp_path)."""
    shutil.copytree(smoke_preset, tmp_path / "rp" / "smoke")
    monkeypatch.chdir(tmp_path)
    return tmp_path / "rp" / "smoke"


@pytest.mark.parametrize("change,expected", [pytest.param(*case[1:], id=case[0]) for case in PRESET_CASES])
def test_a_corrupt_preset_directory_is_refused_in_one_line(tmp_path, capsys, preset_copy, change, expected):
    change(preset_copy)
    line = _refused(capsys, REPORT, tmp_path)
    assert expected in line, line


def test_allow_missing_goes_with_report_only(tmp_path, capsys, preset_copy):
    line = _refused(capsys, ["reproduce", "--smoke", "--allow-missing", "--root", "rp"], tmp_path)
    assert "--allow-missing goes with --report-only" in line


def test_with_allow_missing_the_report_says_which_claims_lost_which_runs(capsys, preset_copy):
    """A run deleted and a corrupt summary.json: refused without --allow-missing (above); with it the
    report and claims.json name both runs and the claims that read them, and the claims of the
    transition searches lost none."""
    deleted, corrupt = _runs(preset_copy / "runs")[:2]
    shutil.rmtree(deleted)
    _write(_summary(corrupt), b"garbage")
    assert cli.main(REPORT + ["--allow-missing"]) == 0
    text = (preset_copy / "report.md").read_text()
    section = text.split("### Runs left out\n\n")[1].split("\n## ")[0]
    assert section.startswith("2 runs have no analysis")
    assert f"| `{deleted.name}` | width |" in section and "its run is missing" in section
    assert f"| `{corrupt.name}` | width |" in section and "summary.json: not readable as JSON" in section
    found = {c["id"]: c for c in json.loads((preset_copy / "claims.json").read_text())}
    assert sorted(found["a_star_sigma"]["lost_runs"]) == sorted([deleted.name, corrupt.name])
    assert found["eta_star"]["lost_runs"] == [] and found["eb_star"]["lost_runs"] == []
    assert f"- {found['a_star_sigma']['claim']}: lost " in section


def test_a_report_from_whole_inputs_lists_no_lost_runs_and_ignores_the_sweep_summaries(capsys, preset_copy):
    """The report reads each run's own status and analysis: corrupt sweep summaries (the sweeps'
    records) change nothing, and with every run there no claim lost one."""
    claims_before = (preset_copy / "claims.json").read_text()
    for summary in (preset_copy / "sweeps").rglob("*.parquet"):
        _write(summary, b"garbage")
    assert cli.main(REPORT) == 0
    assert (preset_copy / "claims.json").read_text() == claims_before
    assert all(c["lost_runs"] == [] for c in json.loads(claims_before))
    assert "### Runs left out" not in (preset_copy / "report.md").read_text()


def test_the_corpus_of_studies_and_presets_is_large_enough():
    """Issue #23 asks for at least 100 adversarial cases: these with test_adversarial_lower.py's."""
    from test_adversarial_lower import CASES

    assert len(STUDY_CASES) + len(PRESET_CASES) + len(CASES) >= 100
