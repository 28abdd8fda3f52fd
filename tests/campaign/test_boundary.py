"""The adaptive a* search: its width logic against oracles with a known a*, and one tiny study end to end."""

import json
import math
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lmpgran.campaign import boundary, calibrate, store
from lmpgran.campaign.boundary import Study, bracket, next_widths
from lmpgran.campaign.executors import LocalWorkers
from lmpgran.campaign.stopping import UNDECIDED, StoppingRule
from lmpgran.campaign.tasks import Pending, Task
from lmpgran.errors import ParameterError
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

STUDY = Study(name="logic", lines=((30.0, 1.0),))


def search(study, b, state_of, limit=40):
    """Run next_widths against an oracle ``state_of(width)``; the known states and the final note."""
    known = {}
    for _ in range(limit):
        todo, note = next_widths(study, b, known)
        if not todo:
            return known, note
        known.update({a: state_of(a) for a in todo})
    raise AssertionError(f"no end after {limit} rounds: {known}")


@settings(max_examples=60, deadline=None)
@given(a_star=st.floats(4.0, 150.0), first=st.floats(0.3, 3.0), per_round=st.integers(1, 4),
       above=st.sampled_from(["2D", "bistable"]))
def test_the_search_brackets_any_a_star_to_its_resolution(a_star, first, per_round, above):
    """Oracle: 1D up to a*, 2D (or bistable: the same side) above.  The bracket holds a* and is
    no wider than the resolution (1 d or 5 % of its low end), on the width grid."""
    study = Study(name="logic", lines=((30.0, 1.0),), first_width=first, per_round=per_round)
    known, note = search(study, 30.0, lambda a: "1D" if a <= a_star else above)
    low, high = bracket(known)
    assert low <= a_star < high and note in ("resolved", "resolved (on the width grid)")
    assert high - low <= max(study.resolution, study.rel_resolution * low) + 1e-9
    assert all(a == round(a) for a in known)
    # bisection from a first guess within a factor 3: a handful of rounds, not a grid
    assert len(known) <= per_round * (math.ceil(math.log2(150)) + 8)


def test_beyond_the_searched_widths_the_note_says_where_a_star_lies():
    known, note = search(STUDY, 30.0, lambda a: "1D")
    assert max(known) == STUDY.max_width and note == f"no 2D or bistable width up to {STUDY.max_width:g} d: a* >= 200 d"
    known, note = search(STUDY, 30.0, lambda a: "2D")
    assert min(known) == STUDY.min_width and note == "no 1D width down to 3 d: a* < 3 d"


def test_an_undecided_width_inside_the_bracket_is_listed_and_its_gaps_are_narrowed():
    """a* = 20.5 with the widths 21 and 22 undecided (at their cap): the line narrows the gaps on both
    sides of them to the resolution, brackets [20, 23) and lists them inside."""
    def state_of(a):
        return UNDECIDED if a in (21.0, 22.0) else ("1D" if a <= 20.5 else "2D")
    known, note = search(replace_study(first_width=0.8), 30.0, state_of)    # first guess 24 d
    assert note == "resolved; undecided at 21, 22 d inside the bracket"
    assert bracket(known) == (20.0, 23.0)


def replace_study(**changes):
    return replace(STUDY, **changes)


def test_bracket_ignores_undecided_widths_and_1d_widths_above_the_first_crossing():
    assert bracket({10.0: "1D", 12.0: UNDECIDED, 14.0: "bistable", 16.0: "1D", 18.0: "2D"}) == (10.0, 14.0)
    assert bracket({10.0: UNDECIDED}) == (0.0, math.inf)


def test_a_width_s_window_starts_where_its_verdict_says_and_nowhere_for_a_bed_that_never_settled():
    def result(verdict):
        return boundary.WidthResult(20.0, "r", "1D", 3000.0, verdict, 1e9, 1)
    assert result({"window_start": 2500.0}).window_start == 2500.0
    assert result({"window_start": math.nan}).window_start is None         # the bed never settled
    assert result({"window_start": None}).window_start is None              # NaN as JSON stores it
    assert result({}).window_start is None                                  # stored before the rule said


def test_gravity_guess_fits_the_table_and_falls_back_on_the_measured_fit(tmp_path):
    """Rows made from g = 0.02 eta^-0.7 b^-1.2 exactly: the fit through them gives that law at a new point;
    one row fixes only the prefactor (the measured exponents -0.790, -1.361 kept)."""
    table = tmp_path / "calibrations.csv"
    rows = []
    for eta, b in ((0.5, 20.0), (1.0, 20.0), (1.0, 40.0), (2.0, 30.0)):
        rows.append({"eta": eta, "bed_height": b, "k": 8000.0, "bottom_velocity": 2.0, "diameter": 1.0, "width": 9.0,
                     "target_cm": 2 * b, "gravity": 0.02 * eta ** -0.7 * b ** -1.2, "converged": True})
    rows.append({**rows[0], "k": 900.0, "gravity": 1.0})              # another k: not used
    pd.DataFrame(rows).to_csv(table, index=False)
    base = SimulationParams(width=9.0, bed_height=25.0, eta=1.5)
    assert calibrate.gravity_guess(table, base, 50.0) == pytest.approx(0.02 * 1.5 ** -0.7 * 25.0 ** -1.2, rel=1e-9)
    pd.DataFrame(rows[:1]).to_csv(table, index=False)
    c0, c1, c2 = calibrate.MEASURED_GRAVITY_FIT
    one = rows[0]["gravity"] * (1.5 / 0.5) ** c1 * (25.0 / 20.0) ** c2
    assert calibrate.gravity_guess(table, base, 50.0) == pytest.approx(one, rel=1e-9)
    assert calibrate.gravity_guess(None, base, 50.0) == pytest.approx(math.exp(c0) * 1.5 ** c1 * 25.0 ** c2)


@pytest.mark.parametrize("field, value", [("lines", []), ("lines", [[30.0, -1.0]]), ("lines", [[30.0]]),
                                          ("lines", "x"), ("expand", 1.0), ("expand", "1.5"), ("per_round", 0),
                                          ("per_round", 1.5), ("resolution", 0.5), ("narrow_width", 40.0),
                                          ("cap_time", 100.0), ("cm_ratio", 0.4), ("cm", 10.0), ("cm", -1.0),
                                          ("calibration_tolerance", 2.0),
                                          ("calibration_times", [1000.0]), ("calibration_times", [1000.0, 1.0]),
                                          ("base", 3), ("name", "../up"), ("segment_time", float("nan")),
                                          ("given_gravity", [[30.0, 2.0, 0.001]]), ("given_gravity", [[30.0, 1.0]]),
                                          ("given_gravity", [[30.0, 1.0, -0.001]]), ("narrow_runs", "yes"),
                                          # two g for one line (issue #23: accepted, the first one used)
                                          ("given_gravity", [[30.0, 1.0, 0.001], [30.0, 1.0, 0.002]]),
                                          ("replicates", 0), ("replicates", 1.5),
                                          # bounds that keep the search finite (issue #23: these were
                                          # accepted and the search then looped over 2^31 seeds or 1e9 widths)
                                          ("replicates", 2147483647), ("replicates", 1e30),
                                          ("per_round", 1000000000), ("max_probes", 10**6)])
def test_bad_study_settings_are_refused(field, value):
    with pytest.raises(ParameterError, match=field):
        Study(**{"name": "bad", "lines": ((30.0, 1.0),), field: value})


def test_a_study_file_round_trips_and_unknown_names_are_refused(tmp_path):
    study = Study(name="file", lines=((20.0, 2.8), (30.0, 1.2)), base={"k": 8000.0, "sample_interval": 0.25},
                  per_round=2, rule=StoppingRule(min_dwells=7), given_gravity=((30.0, 1.2, 0.0013),), narrow_runs=True,
                  replicates=2)
    path = tmp_path / "study.toml"
    path.write_text(boundary.study_toml(study))
    assert Study.from_toml(path) == study
    for wrong, name in (("per_round", "per_rounds"), ("min_dwells", "min_dwell")):
        path.write_text(boundary.study_toml(study).replace(wrong, name))
        with pytest.raises(ParameterError, match=name):
            Study.from_toml(path)


def test_the_calibration_rule_has_one_name_in_a_study_and_the_paper_s_by_default(tmp_path):
    default = Study(name="rule", lines=((20.0, 2.8), (40.0, 1.0)))
    # the paper: "g(eta, b) with which CM ~ 60d is realized for all cases of a << b"
    assert (default.cm, default.cm_ratio) == (60.0, None)
    assert default.cm_rule.target(20.0) == default.cm_rule.target(40.0) == 60.0
    assert "cm = 60.0\n" in boundary.study_toml(default) and "cm_ratio" not in boundary.study_toml(default)
    ratio = Study(name="rule", lines=((20.0, 2.8),), cm_ratio=2.0)
    assert ratio.cm_rule.target(20.0) == 40.0 and Study.from_toml(_written(tmp_path, ratio)) == ratio
    with pytest.raises(ParameterError, match="'cm_ratio' = 2.0 is refused: expected no value beside cm = 60"):
        Study(name="rule", lines=((20.0, 2.8),), cm=60.0, cm_ratio=2.0)
    path = tmp_path / "old.toml"
    path.write_text('name = "rule"\nlines = [[20.0, 2.8]]\ntarget_cm = 60.0\n')
    with pytest.raises(ParameterError, match="'target_cm' = 60.0 is refused: expected the calibration rule's own name"):
        Study.from_toml(path)


def _written(tmp_path, study: Study):
    path = tmp_path / f"{study.name}.toml"
    path.write_text(boundary.study_toml(study))
    return path


TINY = Study(name="tiny", lines=((6.0, 2.0),), base={"sample_interval": 0.1, "restart_interval": 10.0},
             narrow_width=3.0, cm_ratio=1.0, calibration_times=(10.0, 30.0), calibration_tolerance=0.5,
             max_probes=2, min_width=2.0, max_width=12.0, segment_time=20.0, cap_time=60.0,
             rule=StoppingRule(transient_time=10.0, min_time=20.0, rel_error=0.5))


@pytest.mark.lammps
def test_a_tiny_study_runs_in_waves_records_its_cost_and_a_rerun_runs_nothing(tmp_path):
    """36-72 disks, runs of at most 60 tau: the plumbing, not the physics.  Every width ends decided or
    at its cap, the bracket is that of the states, the calibration is in the table, timing.json counts
    the waves' atom-steps as the manifests do, and the same command again replays without running."""
    said, judged = [], []
    lines = boundary.run_study(TINY, tmp_path, say=said.append,
                               judged=lambda params, run_dir, _: judged.append((params.run_id, run_dir.status()["state"])))
    directory = tmp_path / "tiny"
    (line,) = lines
    # every run the search judged is handed over once, when it has ended (decided or at its cap)
    runs = boundary.line_runs(TINY, line, directory / "runs")
    assert sorted(run_id for run_id, _ in judged) == sorted(params.run_id for _, params, _, _ in runs)
    assert {state for _, state in judged} <= {"stopped", "complete"}
    assert [kind for kind, *_ in runs] == ["width"] * len(line.widths)
    assert line.done and line.gravity is not None and line.widths
    for w in line.widths:
        assert w.state != UNDECIDED or w.run_time == pytest.approx(TINY.cap_time)
        assert w.state == UNDECIDED or w.verdict["decided"]
    assert line.a_star == bracket({w.width: w.state for w in line.widths})
    table = calibrate.read_table(directory / "calibrations.csv")
    assert len(table) == 1 and table["gravity"].iloc[0] == line.gravity
    timing = json.loads((directory / "timing.json").read_text())
    (first,) = timing["invocations"]
    assert first["mode"] == "local" and first["tasks"]["calibration"] >= 1 and first["tasks"]["width"] >= len(line.widths)
    assert sum(first["atom_steps"].values()) == store.spent_atom_steps(directory / "runs") \
        == sum(timing["atom_steps"].values())
    assert first["atom_steps"]["calibration"] == store.spent_atom_steps(directory / "runs" / "calibration") > 0
    result = json.loads((directory / "boundary.json").read_text())["lines"][0]
    assert result["a_star"][0] == line.a_star[0] and len(result["widths"]) == len(line.widths)
    assert len(pd.read_csv(directory / "points.csv")) == len(line.widths)
    assert any(text.startswith("study tiny: 1 lines") for text in said)
    again = boundary.run_study(TINY, tmp_path, say=lambda text: None)
    assert again[0].a_star == line.a_star
    second = json.loads((directory / "timing.json").read_text())["invocations"][1]
    assert second["tasks"] == {"calibration": 0, "narrow": 0, "width": 0} and sum(second["atom_steps"].values()) == 0


@pytest.mark.lammps
def test_a_study_asked_to_advance_one_line_runs_only_it_and_records_every_line(tmp_path):
    """The tiny study with a second eta: advanced at its first line only, on one worker, which that
    line never leaves free, the other is calibrated and searched not at all (no run of its eta on
    disk) but is in boundary.json and plan.json, waiting; the same study run in full then searches it."""
    two = replace(TINY, name="two", lines=((6.0, 2.0), (6.0, 4.0)))
    first, second = boundary.run_study(two, tmp_path, LocalWorkers(1), say=lambda text: None, advance={(6.0, 2.0)})
    assert first.done and first.widths and not second.done and second.gravity is None and not second.widths
    etas = {RunDirectory(path.parent).params().eta for path in (tmp_path / "two" / "runs").rglob("params.json")}
    assert etas == {2.0}
    assert len(json.loads((tmp_path / "two" / "boundary.json").read_text())["lines"]) == 2
    assert set(json.loads((tmp_path / "two" / "plan.json").read_text())["lines"]) == {"b6-eta2", "b6-eta4"}
    assert all(line.done for line in boundary.run_study(two, tmp_path, say=lambda text: None))


@pytest.mark.lammps
def test_a_study_killed_mid_run_resumes_with_the_same_command(tmp_path):
    """SIGTERM to `lmpgran boundary` while a width's run is running: its worker dies with it (the run is
    marked interrupted, its lock freed), and the same command finishes the study, that run included."""
    # 90 disks, first look at 1010 tau: each width's run lasts seconds, long enough to be caught running
    study = replace(TINY, name="killed", lines=((10.0, 2.0),), cap_time=1200.0, max_width=14.0,
                    rule=replace(TINY.rule, min_time=1000.0))
    path = tmp_path / "killed.toml"
    path.write_text(boundary.study_toml(study))
    command = [sys.executable, "-m", "lmpgran.cli", "boundary", str(path), "--root", str(tmp_path), "--workers", "1"]
    output = open(tmp_path / "first.out", "w")
    proc = subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT, start_new_session=True,
                            cwd=tmp_path)         # not the checkout: import the installed package
    runs = tmp_path / "killed" / "runs"
    deadline, running = time.time() + 300, None
    while running is None and time.time() < deadline and proc.poll() is None:
        for status in runs.glob("*/status.json"):
            if json.loads(status.read_text()).get("state") == "running":
                running = RunDirectory(status.parent)
        time.sleep(0.02)
    assert running is not None, "no width run was caught running: " + (tmp_path / "first.out").read_text()[-2000:]
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    output.close()
    deadline = time.time() + 30
    while running.is_locked() and time.time() < deadline:
        time.sleep(0.1)
    assert not running.is_locked() and running.status()["state"] == "interrupted"
    again = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert again.returncode in (0, 1), again.stderr
    result = json.loads((tmp_path / "killed" / "boundary.json").read_text())["lines"][0]
    assert result["done"] and running.path.name in {w["run_id"] for w in result["widths"]}
    assert running.status()["state"] in ("stopped", "complete")     # resumed from its checkpoint, or afresh


@pytest.mark.lammps
def test_a_line_at_a_given_g_is_not_calibrated_and_its_narrow_pipe_runs_to_its_cap(tmp_path):
    """given_gravity: no probe is run and the line's g is the one given; narrow_runs: the narrow pipe
    (3 d) runs to cap_time whatever its state, is listed apart from the widths (not in the bracket),
    and its atom-steps are the timing's narrow stage."""
    study = replace(TINY, name="given", given_gravity=((6.0, 2.0, 0.3),), narrow_runs=True, min_width=4.0)
    (line,) = boundary.run_study(study, tmp_path, say=lambda text: None)
    directory = tmp_path / "given"
    assert line.done and line.gravity == 0.3 and line.calibration is None
    assert not (directory / "runs" / "calibration").exists() and not (directory / "calibrations.csv").exists()
    assert line.narrow is not None and line.narrow.width == study.narrow_width
    assert line.narrow.run_time == pytest.approx(study.cap_time)
    assert study.narrow_width not in {w.width for w in line.widths}
    points = pd.read_csv(directory / "points.csv")
    assert list(points.loc[points["kind"] == "narrow", "run_id"]) == [line.narrow.run_id]
    timing = json.loads((directory / "timing.json").read_text())["invocations"][0]
    assert timing["tasks"]["calibration"] == 0 and timing["tasks"]["narrow"] == 1
    assert timing["atom_steps"]["narrow"] == store.spent_atom_steps(directory / "runs" / "narrow") > 0
    record = json.loads((directory / "boundary.json").read_text())["lines"][0]
    assert record["narrow"]["run_id"] == line.narrow.run_id


def test_the_plan_counts_rounds_and_the_critical_path_that_k_section_shortens(tmp_path):
    """b' = 40, first width 36 d, expand 1.5, resolution max(1 d, 5 % = 1.8 d): the bracket to close is
    36 x 0.5 / 1.8 = 10 resolutions wide, so bisection needs ceil(log2 10) = 4 rounds after its first
    two widths and 8 widths a round need ceil(log9 10) = 2; the critical path is the probes and one
    width per round, the whole cost the probes, the narrow pipe and every width."""
    study = Study(name="plan", lines=((40.0, 1.1),), base={"k": 8000.0}, narrow_runs=True)
    line = boundary.plan(study, tmp_path)["lines"]["b40-eta1.1"]
    assert (line["first_width"], line["estimated_rounds"], line["estimated_widths"]) == (36.0, 6, 6)
    wide = boundary.plan(replace(study, name="plan8", per_round=8), tmp_path)
    line8 = wide["lines"]["b40-eta1.1"]
    assert (line8["estimated_rounds"], line8["estimated_widths"]) == (4, 2 + 2 * 8)
    probe = study.calibration_base(40.0, 1.1, line["g_start"])
    width = study.point_params(40.0, 1.1, line["g_start"], 36.0)
    mean = 0.5 * (1000.0 + 2000.0 + study.cap_time)
    probes = 2 * probe.n_disks * probe.steps(3000.0)
    assert line["critical_path_atom_steps"] == pytest.approx(probes + 6 * width.n_disks * probe.steps(mean))
    assert line8["critical_path_atom_steps"] == pytest.approx(probes + 4 * width.n_disks * probe.steps(mean))
    assert line["estimated_atom_steps"] == pytest.approx(
        probes + probe.n_disks * probe.steps(study.cap_time) + 6 * width.n_disks * probe.steps(mean))
    assert wide["critical_path_atom_steps"] == line8["critical_path_atom_steps"]


@pytest.mark.lammps
def test_a_width_run_that_a_worker_starts_to_continue_while_it_is_judged_is_pending(tmp_path, monkeypatch):
    """The replay judges runs while the workers advance them: a run stopped at its first look that
    turns running between two reads of its status (here: the second read says running) is pending,
    not judged on a series that is being rewritten (it raised TypeError on the paper-size study)."""
    params = TINY.point_params(6.0, 2.0, 0.02, 4.0)
    first = TINY.rule.transient_time + TINY.rule.min_time
    runner.run(params, tmp_path, progress=False, until=first)
    real = runner.reached_step
    calls = []

    def turns_running(run_dir):
        calls.append(run_dir)
        return real(run_dir) if len(calls) < 2 else None        # tasks.advanced, then running

    monkeypatch.setattr(boundary.runner, "reached_step", turns_running)
    with pytest.raises(Pending) as pending:
        boundary.judge_width(TINY, params, tmp_path)
    assert pending.value.tasks[0].params == params and len(calls) == 2
    monkeypatch.setattr(boundary.runner, "reached_step", real)      # settled again: judged
    try:
        result = boundary.judge_width(TINY, params, tmp_path)
    except Pending as later:                               # undecided: its next segment
        assert later.tasks[0].until >= first + TINY.segment_time
    else:
        assert result.verdict["decided"] and result.run_time >= first


def test_replicates_rerun_the_bracket_ends_with_other_seeds_and_say_whether_they_agree(monkeypatch):
    """An oracle judge: 1D up to 20 d, 2D above, for every seed but these: seed 2 at 20 d is 2D (the
    bracket is narrower than the scatter), seed 3 at 20 d still running, then undecided.  The first
    round runs both ends with seed 2; the verdicts then disagree at 20 d, so the second goes to the
    GLM's a*_0.5 = 20 d and below it (19 d).  The bracket stays the first seed's; the note says what
    the replicates found."""
    study = Study(name="reps", lines=((30.0, 1.0),), given_gravity=((30.0, 1.0, 0.002),), replicates=3)
    base_seed = study.point_params(30.0, 1.0, 0.002, 20.0).seed
    states = {(20.0, base_seed + 1): "2D", (20.0, base_seed + 2): None}      # None: running

    def oracle(study_, params, runs_root):
        state = states.get((params.width, params.seed), "1D" if params.width <= 20.0 else "2D")
        if state is None:
            raise Pending(Task(params, str(runs_root), 3000.0, "width"))
        return boundary.WidthResult(params.width, params.run_id, state, 3000.0, {}, 0.0, params.seed)

    monkeypatch.setattr(boundary, "judge_width", oracle)
    line = boundary.search_line(study, 30.0, 1.0, 0.002, Path("runs"))
    assert line.a_star == (20.0, 21.0) and not line.done
    assert line.note == "resolved; replicates running (1)"
    assert [(t.params.width, t.params.seed) for t in line.pending] == [(20.0, base_seed + 2)]
    assert f"running 20 seed {base_seed + 2} (queued)" in boundary.progress_text([line], running=set())
    states[(20.0, base_seed + 2)] = UNDECIDED
    line = boundary.search_line(study, 30.0, 1.0, 0.002, Path("runs"))
    assert line.done and line.a_star == (20.0, 21.0)
    assert [(r.width, r.seed, r.state) for r in line.replicates] == [
        (19.0, base_seed + 1, "1D"), (20.0, base_seed + 1, "2D"), (20.0, base_seed + 2, UNDECIDED),
        (21.0, base_seed + 1, "2D")]
    assert line.note == f"resolved; replicates disagree: 20 d seed {base_seed + 1} 2D, 20 d seed {base_seed + 2} undecided"
    # over both seeds 20 d is "2D observed": a* lies below it, above the next width measured 1D (19 d,
    # by a replicate only)
    assert sorted(w.width for w in line.widths) == [18.0, 20.0, 21.0, 22.0, 27.0]
    assert line.a_star_any_seed == line.to_json()["a_star_any_seed"] == (19.0, 20.0)
    assert line.to_json()["replicates_against"] == [line.replicates[1].run_id, line.replicates[2].run_id]
    states[(20.0, base_seed + 1)] = "1D"          # now the verdicts stay separated: both rounds at the ends
    line = boundary.search_line(study, 30.0, 1.0, 0.002, Path("runs"))
    assert [(r.width, r.seed) for r in line.replicates] == [(20.0, base_seed + 1), (20.0, base_seed + 2),
                                                            (21.0, base_seed + 1), (21.0, base_seed + 2)]
    assert line.note == f"resolved; replicates undecided: 20 d seed {base_seed + 2} undecided"
    assert line.a_star_any_seed == line.a_star == (20.0, 21.0)


def test_replicates_after_the_first_round_go_where_a_star_is_least_known(monkeypatch):
    """An oracle judge: the search's seed is 1D up to 20 d, every other seed up to 18 d.  The first
    round of replicates runs the bracket's ends (20, 21 d) with the next seed, both 2D; the verdicts
    are then no longer separated, a*_0.5 of the binomial GLM is 20 d (one verdict each way there) with
    an interval that reaches further down, and the next round goes there (20 d with its second extra
    seed, 19 d with its first), not to the ends again."""
    study = Study(name="reps", lines=((30.0, 1.0),), given_gravity=((30.0, 1.0, 0.002),), replicates=3)
    base_seed = study.point_params(30.0, 1.0, 0.002, 20.0).seed

    def oracle(study_, params, runs_root):
        edge = 20.0 if params.seed == base_seed else 18.0
        state = "1D" if params.width <= edge else "2D"
        return boundary.WidthResult(params.width, params.run_id, state, 3000.0, {}, 0.0, params.seed)

    monkeypatch.setattr(boundary, "judge_width", oracle)
    line = boundary.search_line(study, 30.0, 1.0, 0.002, Path("runs"))
    assert line.a_star == (20.0, 21.0) and line.done
    assert [(r.width, r.seed, r.state) for r in line.replicates] == [
        (19.0, base_seed + 1, "2D"), (20.0, base_seed + 1, "2D"), (20.0, base_seed + 2, "2D"),
        (21.0, base_seed + 1, "2D")]
    median = line.a_star_p[0]
    assert not median.separated and 18.0 < median.estimate < 20.5


@pytest.mark.lammps
def test_a_tiny_study_with_replicates_runs_its_bracket_ends_with_the_next_seed(tmp_path):
    """36-72 disks at a given g whose search resolves a bracket (widths 2-12 d): both its ends are run
    again with seed + 1, listed in boundary.json and points.csv, and counted in the timing as widths.
    The plumbing is checked, not the bracket's value."""
    study = replace(TINY, name="reps", given_gravity=((6.0, 2.0, 0.3),), narrow_width=2.0, replicates=2)
    (line,) = boundary.run_study(study, tmp_path, say=lambda text: None)
    low, high = line.a_star
    seed = study.point_params(6.0, 2.0, 0.02, low).seed
    assert line.done and line.note.startswith("resolved") and 0 < low < high < math.inf
    assert [(r.width, r.seed) for r in line.replicates] == [(low, seed + 1), (high, seed + 1)]
    assert all(r.state == UNDECIDED or r.verdict["decided"] for r in line.replicates)
    assert {r.run_id for r in line.replicates}.isdisjoint(w.run_id for w in line.widths)
    record = json.loads((tmp_path / "reps" / "boundary.json").read_text())["lines"][0]
    assert [r["run_id"] for r in record["replicates"]] == [r.run_id for r in line.replicates]
    points = pd.read_csv(tmp_path / "reps" / "points.csv")
    assert points.loc[points["kind"] == "replicate", "seed"].tolist() == [seed + 1, seed + 1]
    timing = json.loads((tmp_path / "reps" / "timing.json").read_text())["invocations"][0]
    assert timing["tasks"]["width"] >= len(line.widths) + 2
