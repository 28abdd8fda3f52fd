"""The reproduction pipeline end to end on the smoke preset, and the presets' plans."""

import json
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd
import pytest

from lmpgran import cli
from lmpgran.campaign import archive, boundary, calibrate, store, sweep
from lmpgran.campaign.executors import LocalWorkers
from lmpgran.campaign.stopping import StoppingRule
from lmpgran.errors import LmpgranError
from lmpgran.paper import claims, figures, report, reproduce, solid_transition

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

SMOKE = reproduce.PRESETS["smoke"]


def _status_mtimes(root: Path) -> dict[str, int]:
    return {str(p): p.stat().st_mtime_ns for p in root.rglob("status.json")}


@pytest.fixture(scope="module")
def smoke(smoke_preset):
    """The smoke preset run once through the command line: (preset directory, its report text)."""
    return smoke_preset, (smoke_preset / "report.md").read_text()


def _claims_table(text: str) -> list[list[str]]:
    section = text.split("## The paper's claims")[1].split("\n\n")[1]
    rows = [line for line in section.splitlines() if line.startswith("| ")][1:]      # the header row dropped
    return [[cell.strip() for cell in re.split(r"(?<!\\)\|", row)[1:-1]] for row in rows]


def test_report_and_every_figure_exist(smoke):
    directory, text = smoke
    for name, (_, caption) in figures.FIGURES.items():
        for fmt in figures.FORMATS:
            assert (directory / "figures" / f"{name}.{fmt}").stat().st_size > 0
        assert f"![{caption}](figures/{name}.png)" in text     # embedded by relative path, with its caption
    for target in re.findall(r"\]\(([^)]+\.(?:png|svg))\)", text):
        assert (directory / target).exists()


def test_every_figure_of_the_smoke_preset_is_labelled_with_units(smoke, tmp_path, monkeypatch):
    """The paper's figures redrawn from the smoke run's results, and the figures of its runs' analyses:
    every axis labelled, with a unit where its quantity has one; each a 200 dpi PNG with an SVG."""
    from figure_checks import check_written, keep_figures, label_problems

    directory, _ = smoke
    results = pd.read_parquet(directory / reproduce.RESULTS_FILE)
    searches = solid_transition.stored_searches(SMOKE, directory)
    measured = solid_transition.TransitionResults(
        searches, solid_transition.points_table(SMOKE, directory, searches, analyse=False))
    kept = keep_figures(monkeypatch, figures)
    drawn = figures.draw_all(results, _resolved(directory), tmp_path, measured)
    assert len(kept) == len(drawn) == len(figures.FIGURES)
    for (name, files), (figure, _) in zip(drawn.items(), kept):
        check_written(files.paths)
        assert label_problems(figure) == [], name
    for run in results.dropna(subset=["analysis_dir"]).itertuples():
        summary = json.loads((Path(run.run_path) / run.analysis_dir / "summary.json").read_text())
        for png in map(Path, summary["figures"].values()):
            check_written([png, png.with_suffix(".svg")])


def test_claims_table_has_one_row_per_claim(smoke):
    directory, text = smoke
    rows = _claims_table(text)
    assert len(rows) == len(claims.CLAIMS) and all(len(row) == 5 for row in rows)
    stored = json.loads((directory / "claims.json").read_text())
    assert [c["id"] for c in stored] == list(claims.CLAIMS)


def test_claim_numbers_come_from_the_runs_summaries(smoke):
    directory, text = smoke
    results = pd.read_parquet(directory / reproduce.RESULTS_FILE)
    stored = {c["id"]: c for c in json.loads((directory / "claims.json").read_text())}
    row = _claims_table(text)[list(claims.CLAIMS).index("narrow_1d_wide_2d")]
    for point in stored["narrow_1d_wide_2d"]["values"]["narrow"]:
        run = results.set_index("run_id").loc[point["run_id"]]
        summary = json.loads((Path(run["run_path"]) / run["analysis_dir"] / "summary.json").read_text())
        assert point["alpha"] == summary["alpha"] and point["state"] == summary["state"]
        assert f"eta {point['eta']:g}: {summary['state']} (α = {summary['alpha']:.3g})" in row[2]
    # e' measured in LAMMPS, as the restitution table prints it, is the summary's
    first = results.dropna(subset=["inelasticity_measured"]).iloc[0]
    summary = json.loads((Path(first["run_path"]) / first["analysis_dir"] / "summary.json").read_text())
    assert f"| {summary['inelasticity_measured']:.5g} |" in text


def _resolved(directory: Path) -> reproduce.Preset:
    """The smoke preset with the sweep etas its transition stage chose."""
    return SMOKE.with_sweep_etas(solid_transition.stored_searches(SMOKE, directory))


def test_every_point_has_its_solid_structure(smoke):
    """The smoke preset dumps every 10 tau of its 120 tau runs: each analysis measures the structure."""
    directory, _ = smoke
    results = pd.read_parquet(directory / reproduce.RESULTS_FILE)
    complete = results[results["status"] == "complete"]
    assert len(complete) == _resolved(directory).n_points()
    assert complete["flat_region"].notna().all() and complete["solid_fraction"].between(0, 1).all()


def test_the_transition_stage_sets_the_sweep_etas_and_the_eta_star_claims(smoke):
    directory, text = smoke
    search = json.loads((solid_transition.search_dir(directory, 10.0) / "transition.json").read_text())
    low, high = search["eta_bracket"]
    assert 0 < low < high < math.inf                     # the smoke's start bracket brackets eta*
    # the sweep etas are the preset's multiples of the bracket's geometric middle, to 3 significant digits
    expected = sorted(float(f"{m * math.sqrt(low * high):.3g}") for m in SMOKE.eta_multiples)
    assert list(_resolved(directory).etas_for(10.0)) == expected
    results = pd.read_parquet(directory / reproduce.RESULTS_FILE)
    assert sorted(results["eta"].unique()) == expected
    stored = {c["id"]: c for c in json.loads((directory / "claims.json").read_text())}
    assert stored["eb_star"]["values"]["10"] == search["eb_bracket"]
    assert stored["eta_star"]["values"]["10"]["eta_bracket"] == [low, high]
    assert f"| 10 | ({low:.4g}, {high:.4g}] |" in text                  # the report's solid-transition table
    points = pd.read_parquet(directory / solid_transition.POINTS_TABLE)
    assert points["run_id"].tolist() == [p["run_id"] for p in search["points"]]
    assert points["analysis_dir"].notna().all()                  # analysed: Fig. 3 draws their profiles
    # over the window the verdict was read from, so with the search's h and solid fraction; the
    # analysis starts at the first series sample from window_start on, which can leave out the one
    # dump frame at window_start (series and dumps are sampled on different step grids): one frame
    # of the window's 23-41 moves the solid fraction by a few per cent and h by a fraction of a row
    by_id = {p["run_id"]: p for p in search["points"]}
    for row in points.to_dict("records"):
        point = by_id[row["run_id"]]
        assert row["discard_time"] == pytest.approx(point["window_start"])
        assert row["solid_fraction"] == pytest.approx(point["solid_fraction"], rel=0.05, abs=1e-9)
        assert row["h"] == pytest.approx(point["h"], abs=0.1)


def test_claim_two_long_runs_repeat_the_ends_of_a_stars_bracket_for_longer(smoke):
    """Each long run is a width run of the sweeps made longer (same b, eta, a), complete, drawn, and
    read by the claims of claim II on its side of eta*.  The smoke's long runs never go on (max_run_time is
    their run_time): each has reached its run_time, to a time step."""
    directory, text = smoke
    long = pd.read_csv(directory / reproduce.long_runs.LONG_CSV)
    results = pd.read_csv(directory / "results.csv")
    assert len(long) >= 1 and set(long["status"]) == {"complete"}
    assert long["run_time"].to_numpy() == pytest.approx(SMOKE.long_runs.run_time, abs=1e-3)
    for row in long.itertuples():
        short = results[results["run_id"] == row.repeats].iloc[0]
        assert (short.bed_height, short.eta, short.width) == (row.bed_height, row.eta, row.width)
        assert (directory / "figures" / f"claim2_b{row.bed_height:g}_eta{row.eta:g}_a{row.width:g}.png").stat().st_size > 0
    assert "## Claim II: long runs beside a*" in text
    entries = {c["id"]: c for c in json.loads((directory / "claims.json").read_text())}
    for side, claim in (("above", "coexistence_above"), ("below", "continuous_below")):
        assert set(long.loc[long["side"] == side, "run_id"]) <= set(entries[claim]["runs"])


def test_rerun_skips_everything_and_report_only_runs_nothing(smoke):
    directory, _ = smoke
    before = _status_mtimes(directory)
    assert cli.main(["reproduce", "--smoke", "--root", str(directory.parent), "--no-progress"]) == 0
    (directory / "report.md").unlink()
    for path in (directory / "figures").iterdir():
        path.unlink()
    assert cli.main(["reproduce", "--smoke", "--report-only", "--root", str(directory.parent)]) == 0
    assert _status_mtimes(directory) == before     # no transition point, probe or sweep point was started again
    n_long = len(pd.read_csv(directory / reproduce.long_runs.LONG_CSV))     # each long run's figure, PNG and SVG
    assert (directory / "report.md").exists() and len(list((directory / "figures").iterdir())) == 14 + 2 * n_long
    invocations = json.loads((directory / store.TIMING_FILE).read_text())["invocations"]
    assert [i["mode"] for i in invocations] == ["run", "run", "report"]
    assert "transition" in invocations[0]["stages"] and "transition" not in invocations[2]["stages"]


def test_a_packed_reproduction_goes_on_where_it_is_unpacked_without_running_anything(smoke, tmp_path):
    """lmpgran pack of the smoke root, unpacked elsewhere: every run of it analysed (its dump cut to one
    frame, profiles dropped), the preset run again there replays every stage (transition points, probes,
    sweep points, long runs) without starting a run or analysing one afresh -- a packed run refuses
    that -- and claims the same verdicts with the same numbers as where it ran."""

    directory, _ = smoke
    packed = archive.pack(directory.parent, tmp_path / "smoke.tar.xz")
    assert packed.thinned > 0 and packed.running == 0
    into = tmp_path / "into"
    archive.unpack([packed.archive], into)
    assert any((into / "smoke").rglob("packed.json"))
    before = _status_mtimes(into)
    assert cli.main(["reproduce", "--smoke", "--root", str(into), "--no-progress"]) == 0
    assert _status_mtimes(into) == before
    here, there = (json.loads((d / "claims.json").read_text()) for d in (directory, into / "smoke"))
    assert [(c["id"], c["verdict"], c["ours"], c["values"]) for c in there] == \
        [(c["id"], c["verdict"], c["ours"], c["values"]) for c in here]


def _stored_search(directory: Path, preset, bed_height: float, eta_bracket, eb_bracket) -> None:
    """A transition.json as the transition stage writes it, without its points."""
    path = solid_transition.search_dir(directory, bed_height) / "transition.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"target_cm": 7.5, "eta_bracket": eta_bracket, "eb_bracket": eb_bracket, "points": [],
                                "monotonic": True, "converged": True,
                                "settings": solid_transition._stored_settings(preset)}))


def test_export_writes_one_job_array_per_sweep_and_collect_reads_them_back(tmp_path):
    _stored_search(tmp_path / "root" / "smoke", SMOKE, 10.0, [4.0, 9.0], [1.0, 2.0])     # eta* ~ 6
    smoke = SMOKE.with_sweep_etas(solid_transition.stored_searches(SMOKE, tmp_path / "root" / "smoke"))
    assert smoke.etas_for(10.0) == (3.0, 12.0)             # 0.5 and 2 x sqrt(4 x 9)
    gravities = {key: 0.01 for key in smoke.sweep_keys()}
    export = reproduce.export_full(smoke, tmp_path / "root", tmp_path / "cluster", gravities, "lmp", "pmi2",
                                   None, "00:10:00")
    names = sorted(p.name for p in export.iterdir() if p.is_dir())
    assert names == sorted(smoke.sweep_name(*key) for key in gravities)
    for name in names:
        assert "--array=0-1" in (export / name / "submit.sbatch").read_text()      # two widths per sweep
    for swept in reproduce.sweeps_of(smoke, gravities).values():   # the sweep file the cluster side reads
        assert sweep.Sweep.from_toml(export / swept.name / sweep.SWEEP_FILE) == swept
    assert all(name in (export / "submit_all.sh").read_text() for name in names)
    for (b, eta), g in gravities.items():         # a calibration table, as the export stage writes it
        key = {"eta": eta, "bed_height": b, "k": smoke.k, "bottom_velocity": 2.0, "diameter": 1.0,
               "width": smoke.narrow_width}
        calibrate.append_to_table(calibrate.Calibration(key, smoke.target_cm_for(b), g, 12.0, 0.1, True, []),
                                  tmp_path / "root" / "smoke" / reproduce.TABLE_FILE)
    reproduce.collect_full(smoke, tmp_path / "root", export)
    results = reproduce.collect_results(smoke, tmp_path / "root")
    assert len(results) == smoke.n_points() and set(results["status"]) == {"new"}    # exported, not run
    assert all(Path(p).parent.parent.parent == export for p in results["run_path"])
    # nothing ran yet: every figure is still drawn and every claim is "not tested"
    directory = tmp_path / "root" / "smoke"
    measured = solid_transition.TransitionResults(solid_transition.stored_searches(smoke, directory),
                                                  solid_transition.TransitionResults.empty().points)
    drawn = figures.draw_all(results, smoke, directory / "figures", measured)
    assert all(path.exists() for figure in drawn.values() for path in figure.paths)
    report.write_report(results, smoke, directory, drawn, measured)
    assert {c["verdict"] for c in json.loads((directory / "claims.json").read_text())} == {"not tested"}


def test_commands_refuse_cluster_options_out_of_place(capsys):
    assert cli.main(["reproduce", "--quick", "--export", "x"]) == 2
    assert cli.main(["reproduce", "--smoke", "--collect", "x"]) == 2
    assert "go with --full" in capsys.readouterr().err


#: the smoke preset with a search of a* instead of its grid: b' = 10, first width 9 d, widths 6-20 d,
#: runs judged from 60 tau on (20 tau transient), 20 tau segments, capped at the 120 tau run time
SMOKE_SEARCH = replace(SMOKE, name="smoke-search", search={
    "first_width": 0.9, "min_width": 6.0, "max_width": 20.0, "segment_time": 20.0,
    "rule": StoppingRule(transient_time=20.0, min_time=40.0, rel_error=0.5)})


class _CutOff(Exception):
    """The end of a session, as a test makes it."""


@dataclass(frozen=True)
class _EndsAfter:
    """One local worker whose stage is cut off once ``tasks`` of its tasks have ended and the stage
    has looked at what they did."""

    tasks: int
    mode = "local"
    cores = 1

    def run(self, look, on_done, directory, say=print) -> None:
        ended = []

        def looked(running: set[str]):
            tasks = look(running)
            if len(ended) >= self.tasks:
                raise _CutOff
            return tasks

        LocalWorkers(1).run(looked, lambda task, error: (on_done(task, error), ended.append(task)), directory, say)


def test_a_preset_with_a_search_measures_its_widths_by_the_search(smoke, tmp_path):
    """The smoke preset's eta* and calibrations (copied: same settings, same run ids), then the search
    of a* per (b, eta) in place of the grid: the results are the search's runs (its narrow pipe, run
    to the end, and the widths it measured, with the search's states), the report has the brackets of
    boundary.json, every figure is drawn, and a rerun starts no run.  Cut off in the search first,
    the study packs every run the search has judged thin (each was analysed as it was judged) and
    goes on from there."""
    import shutil
    import tarfile

    directory = tmp_path / SMOKE_SEARCH.name
    for name in ("transition", "calibration", reproduce.TABLE_FILE):
        copy = shutil.copytree if (smoke[0] / name).is_dir() else shutil.copy
        copy(smoke[0] / name, directory / name)
    with pytest.raises(_CutOff):
        reproduce.reproduce(SMOKE_SEARCH, tmp_path, executor=_EndsAfter(4), progress=False)
    preset = SMOKE_SEARCH.with_sweep_etas(solid_transition.stored_searches(SMOKE_SEARCH, directory))
    study = preset.search_study(reproduce.stored_gravities(preset, tmp_path))
    lines = boundary.replay(study, directory)
    judged = {run_dir.path.relative_to(directory).as_posix(): kind for line in lines
              for kind, _, run_dir, _ in boundary.line_runs(study, line, directory / "search" / "runs")}
    assert "width" in judged.values() and not all(line.done for line in lines)
    packed = archive.pack(directory, tmp_path / "cut.tar.xz")
    with tarfile.open(packed.archive) as tar:
        thinned = {name.removesuffix("/packed.json") for name in tar.getnames() if name.endswith("/packed.json")}
    searched = {path.parent.relative_to(directory).as_posix() for path in (directory / "search").rglob("status.json")}
    assert thinned & searched == set(judged)        # the runs still to be judged go whole, to resume
    reproduce.reproduce(SMOKE_SEARCH, tmp_path, progress=False)
    results = pd.read_parquet(directory / reproduce.RESULTS_FILE)
    record = json.loads((directory / "search" / "boundary.json").read_text())
    assert len(record["lines"]) == 2                    # 0.5 and 2 x eta*
    settled = 0
    for line in record["lines"]:
        rows = results[(results["bed_height"] == line["bed_height"]) & (results["eta"] == line["eta"])]
        narrow = rows[rows["width"] == SMOKE.narrow_width]
        assert list(narrow["run_id"]) == [line["narrow"]["run_id"]] and list(narrow["status"]) == ["complete"]
        widths = rows[rows["width"] != SMOKE.narrow_width].sort_values("width")
        assert widths["width"].tolist() == [w["width"] for w in line["widths"]]
        assert widths["search_state"].tolist() == [w["state"] for w in line["widths"]]
        assert set(widths["status"]) <= {"stopped", "complete"} and rows["analysis_dir"].notna().all()
        # each run is averaged over the window its verdict was read from, where its bed had settled
        for w, analysed_from in zip(line["widths"], widths["discard_time"]):
            start = w["verdict"]["window_start"]
            if start is not None and math.isfinite(start):
                assert analysed_from == pytest.approx(start)
                settled += 1
        low, high = line["a_star"]
        assert f"| {line['bed_height']:g} | {line['eta']:g} | " in (text := (directory / "report.md").read_text())
        assert f"[{low:g}, {high:g})" in text.split("## The search of a*")[1]
    assert settled                                      # the smoke search settles at 2 x eta*
    for name in [*figures.FIGURES, "fig7_search"]:
        assert (directory / "figures" / f"{name}.png").stat().st_size > 0
    # each line searches its own widths: a width one eta ran and another did not is no missing point
    # (the paper-size study crashed in Fig. 5 on it); drop one line's widest width to make it so
    line = record["lines"][-1]
    widest = (results["bed_height"] == line["bed_height"]) & (results["eta"] == line["eta"]) \
        & (results["width"] == max(w["width"] for w in line["widths"]))
    searches = solid_transition.stored_searches(SMOKE_SEARCH, directory)
    measured = solid_transition.TransitionResults(
        searches, solid_transition.points_table(SMOKE_SEARCH, directory, searches, analyse=False))
    uneven = figures.draw_all(results[~widest], SMOKE_SEARCH.with_sweep_etas(searches), tmp_path / "uneven", measured)
    assert all(drawn.paths[0].stat().st_size > 0 for drawn in uneven.values())
    assert "![Fig. 7 by search: the a* bracket of each (b, eta)](figures/fig7_search.png)" in text
    before = _status_mtimes(directory)
    reproduce.reproduce(SMOKE_SEARCH, tmp_path, progress=False)
    assert _status_mtimes(directory) == before


def test_a_search_runs_the_lines_its_long_runs_start_from_first_then_the_long_runs_then_the_rest(tmp_path, monkeypatch):
    """Three etas around eta* ~ 6 (1.5, 3 and 12): the lines beside eta*, 3 and 12, are searched
    first, then the long runs go, then the search of every line (the one left, 1.5); with only the
    lines beside eta* (the smoke search) the search comes first and the long runs last."""
    three = replace(SMOKE_SEARCH, name="smoke-three", eta_multiples=(0.25, 0.5, 2.0))
    stages = []
    monkeypatch.setattr(reproduce, "run_transition_stage", lambda *args: None)
    monkeypatch.setattr(reproduce, "run_calibrations", lambda preset, *args: dict.fromkeys(preset.sweep_keys(), 0.01))
    monkeypatch.setattr(reproduce, "run_search", lambda preset, root, gravities, executor, advance=None:
                        stages.append(("search", sorted(gravities), advance)))
    monkeypatch.setattr(reproduce, "run_long_stage", lambda *args: stages.append(("long runs",)))
    monkeypatch.setattr(reproduce, "read_inputs", lambda *args, **kwargs: (_ for _ in ()).throw(_CutOff()))
    for preset, expected in ((three, [("search", [(10.0, 1.5), (10.0, 3.0), (10.0, 12.0)], {(10.0, 3.0), (10.0, 12.0)}),
                                      ("long runs",), ("search", [(10.0, 1.5), (10.0, 3.0), (10.0, 12.0)], None)]),
                             (SMOKE_SEARCH, [("search", [(10.0, 3.0), (10.0, 12.0)], None), ("long runs",)])):
        _stored_search(tmp_path / preset.name / preset.name, preset, 10.0, [4.0, 9.0], [1.0, 2.0])
        stages.clear()
        with pytest.raises(_CutOff):
            reproduce.reproduce(preset, tmp_path / preset.name, progress=False)
        assert stages == expected


def test_a_presets_calibrations_hold_g_with_its_own_number_of_held_probes(tmp_path, monkeypatch):
    """The full preset continues more probes to its run time than calibrate's default, and both the
    calibrations and the plan's upper bound use the preset's number: each held probe more adds one run
    of the narrow pipe to the run time per (b, eta) to the bound."""
    full = replace(reproduce.PRESETS["full"], bed_heights=(20.0,), sweep_etas=((20.0, (1.0, 2.0)),))
    assert full.max_held_probes > calibrate.MAX_HELD_PROBES == reproduce.PRESETS["quick"].max_held_probes
    asked = {}
    monkeypatch.setattr(calibrate, "calibrate", lambda *args, **kwargs: asked.update(kwargs))
    reproduce.calibration_of(full, 20.0, 1.0, tmp_path)
    assert asked["max_held"] == full.max_held_probes and asked["hold_time"] == full.run_time
    one_more = replace(full, max_held_probes=full.max_held_probes + 1)
    held_runs = sum(full.calibration_base(b, eta).n_disks * full.calibration_base(b, eta).steps(full.run_time)
                    for b, eta in full.sweep_keys())
    assert one_more.most_calibration_atom_steps() - full.most_calibration_atom_steps() == pytest.approx(held_runs, rel=1e-9)


def test_presets_match_the_documented_plans():
    full = reproduce.PRESETS["full"]
    assert full.transition.bed_heights == full.bed_heights == (20.0, 30.0, 40.0)
    assert full.transition.average_time == 8000.0 and full.narrow_width == 9.0
    # the paper's protocol: "g(eta, b) with which CM ~ 60d is realized for all cases of a << b"
    assert full.cm_rule.target(20.0) == full.cm_rule.target(40.0) == 60.0
    assert reproduce.PRESETS["quick"].cm_rule.target(15.0) == 60.0
    # docs/sweeps.md: 18, 20 and 21 widths at b' = 20, 30, 40 (a' <= 5 b'), here plus the a = 9 d of Fig. 3
    assert [len(full.widths_for(b)) for b in full.bed_heights] == [19, 21, 22]
    resolved = replace(full, sweep_etas=tuple((b, (1.0, 2.0, 3.0, 4.0)) for b in full.bed_heights))
    assert resolved.n_points() == 4 * 62
    quick = reproduce.PRESETS["quick"]
    assert quick.transition.bed_heights == quick.bed_heights and quick.narrow_width in quick.widths
    quick = replace(quick, sweep_etas=((15.0, (2.0, 4.0)),))
    swept = reproduce.sweeps_of(quick, {(15.0, 4.0): 0.00625})[(15.0, 4.0)]
    assert [p.width for p in swept.points] == sorted(quick.widths, reverse=True)      # longest runs first
    assert {(p.gravity, p.eta, p.dump_interval) for p in swept.points} == {(0.00625, 4.0, quick.dump_interval)}
    # every run dumps often enough for its solid structure: >= 100 frames after the 10 % minimum transient
    for preset in reproduce.PRESETS.values():
        assert 0.9 * preset.run_time / preset.dump_interval >= (10 if preset.name == "smoke" else 100), preset.name
        # the searches measure at the narrow width of the sweeps, each averaged window with >= 50 frames
        assert preset.transition.average_time / preset.transition.dump_interval >= 50, preset.name
        # a long run's solid structure (the two-state model's second signal) is sampled at least as often
        # as its width run's, in situ or from the dump
        settings = preset.long_runs
        every = settings.structure_interval or settings.dump_interval or preset.dump_interval
        assert every <= preset.dump_interval, preset.name


def test_sweep_etas_need_a_bracket_of_eta_star():
    search = {"eta_bracket": [2.0, 8.0]}
    assert solid_transition.sweep_etas(search, (0.5, 0.8, 1.25, 2.0)) == (2.0, 3.2, 5.0, 8.0)   # x sqrt(16) = 4
    assert solid_transition.sweep_etas({"eta_bracket": [1.26, 1.361]}, (1.0,)) == (1.31,)       # 1.3095...
    for bracket, reason in (([3.0, math.inf], "no eta had a flat region"), ([0.0, 0.5], "every eta had")):
        with pytest.raises(LmpgranError, match=reason):
            solid_transition.sweep_etas({"eta_bracket": bracket}, (1.0,))
    with pytest.raises(LmpgranError, match="no sweep etas at b = 15"):
        reproduce.PRESETS["quick"].etas_for(15.0)


def test_a_search_run_with_other_settings_is_refused(tmp_path):
    _stored_search(tmp_path, replace(SMOKE, k=630.0), 10.0, [4.0, 9.0], [1.0, 2.0])
    with pytest.raises(LmpgranError, match="other transition settings"):
        solid_transition.stored_searches(SMOKE, tmp_path)
    with pytest.raises(LmpgranError, match="no transition search"):
        solid_transition.stored_searches(reproduce.PRESETS["quick"], tmp_path)
