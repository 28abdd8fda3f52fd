"""Claim II's long runs: which widths and etas are run long, and what the claims read from them."""

import math
from dataclasses import replace

import pandas as pd
import pytest

from lmpgran.errors import ParameterError
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams
from lmpgran.paper import long_runs, plan
from lmpgran.paper.reproduce import PRESETS

B = 20.0
PRESET = replace(PRESETS["quick"], name="test", bed_heights=(B,), sweep_etas=((B, (0.5, 1.0, 2.0, 4.0)),),
                 long_runs=long_runs.LongRunSettings(bed_heights=(B,), run_time=30000.0, max_run_time=90000.0))


def test_the_etas_beside_eta_star_are_the_nearest_sweep_etas_outside_its_bracket():
    assert long_runs.etas_beside((0.5, 0.8, 1.25, 2.0), (0.9, 1.1)) == {"below": 0.8, "above": 1.25}
    assert long_runs.etas_beside((0.5, 0.9, 1.1), (0.9, 1.1)) == {"below": 0.9, "above": 1.1}   # the ends count
    assert long_runs.etas_beside((1.25, 2.0), (0.9, 1.1)) == {"above": 1.25}                     # none below


def test_the_long_runs_start_from_the_lines_beside_eta_star_at_their_own_b_only():
    """Two b, long runs at one: eta* in (1.5, 2.5] gives 1.0 and 4.0 there; the other b has none."""
    two = replace(PRESET, bed_heights=(B, 30.0), sweep_etas=((B, (0.5, 1.0, 2.0, 4.0)), (30.0, (0.3, 0.6, 1.2))))
    searches = {B: {"eta_bracket": (1.5, 2.5)}, 30.0: {"eta_bracket": (0.4, 0.5)}}
    assert long_runs.starting_lines(two, searches) == {(B, 1.0): "below", (B, 4.0): "above"}
    assert long_runs.starting_lines(two, {30.0: searches[30.0]}) == {}          # no eta* at their b yet
    assert long_runs.starting_lines(replace(two, long_runs=None), searches) == {}


def _results(tmp_path, states: dict[float, dict[float, str]]) -> pd.DataFrame:
    """A results table of runs whose params.json exist: per eta, width -> state."""
    rows = []
    for eta, by_width in states.items():
        for width, state in by_width.items():
            params = SimulationParams(width=width, bed_height=B, eta=eta, gravity=0.001, run_time=5000.0, seed=3)
            run_dir = RunDirectory.for_params(params, tmp_path / "runs")
            run_dir.path.mkdir(parents=True)
            run_dir.write_params(params)
            rows.append({"bed_height": B, "eta": eta, "width": width, "state": state, "run_id": params.run_id,
                         "run_path": str(run_dir.path), "status": "complete", "sigma": math.nan, "h": math.nan,
                         "flat_region": math.nan, "peaks_of_P": None})
    return pd.DataFrame(rows)


def test_the_long_runs_are_the_ends_of_a_stars_bracket_on_each_side_of_eta_star(tmp_path):
    """eta* in (1.5, 2.5]: 1.0 is below it, 4.0 above (2.0 lies inside the bracket and is not run long).
    Below, a* in [12, 16) gives two runs; above, every width is 1D, so a*'s upper end is open and
    only its lower one (the widest, 16 d) is run."""
    results = _results(tmp_path, {1.0: {9.0: "1D", 12.0: "1D", 16.0: "2D"}, 2.0: {9.0: "1D", 16.0: "2D"},
                                  4.0: {9.0: "1D", 16.0: "1D"}})
    runs = long_runs.planned_runs(PRESET, results, {B: {"eta_bracket": (1.5, 2.5)}})
    got = sorted((r.side, r.params.eta, r.params.width) for r in runs)
    assert got == [("above", 4.0, 16.0), ("below", 1.0, 12.0), ("below", 1.0, 16.0)]
    for run in runs:                         # the width run made longer, everything else kept (its seed too)
        short = results[(results["eta"] == run.params.eta) & (results["width"] == run.params.width)].iloc[0]
        assert run.repeats == short["run_id"] and run.params.run_time == 90000.0 and run.params.seed == 3
        assert run.params.run_id != run.repeats
    # sampled apart: the same dynamics (every other parameter, seed included), other output intervals
    sampled = replace(PRESET, long_runs=replace(PRESET.long_runs, structure_interval=50.0, dump_interval=0.0))
    for run, apart in zip(runs, long_runs.planned_runs(sampled, results, {B: {"eta_bracket": (1.5, 2.5)}})):
        assert (apart.params.structure_interval, apart.params.dump_interval) == (50.0, 0.0)
        assert apart.params.profile_interval == run.params.profile_interval       # left None: the width run's
        assert apart.params.replace(structure_interval=0.0, dump_interval=run.params.dump_interval) == run.params
    # no eta* bracket at this b, or no long-run settings: nothing
    assert long_runs.planned_runs(PRESET, results, {}) == []
    assert long_runs.planned_runs(replace(PRESET, long_runs=None), results, {B: {"eta_bracket": (1.5, 2.5)}}) == []


def test_the_plan_counts_two_long_runs_a_side_at_the_assumed_width():
    """Before eta* is measured, it lies between the middle two sweep etas (1 and 2): those two, two widths
    each, 30000 tau at a = 0.8 b = 16 d; at most each 90000 tau, 3 times as many steps."""
    total, longest = long_runs.planned_atom_steps(PRESET)
    one = [SimulationParams(width=16.0, bed_height=B, eta=eta, k=PRESET.k, run_time=30000.0) for eta in (1.0, 2.0)]
    each = [p.n_disks * p.n_steps for p in one]
    assert total == 2 * sum(each) and longest == max(each)
    stage = plan.long_runs_stage(PRESET)
    assert stage["critical_path_atom_steps"] == longest and stage["atom_steps"] == total
    assert stage["most_atom_steps"] == pytest.approx(3 * total, rel=1e-6)


def test_bad_long_run_settings_are_refused_naming_the_field():
    for values, field in (({"bed_heights": (), "run_time": 1e4}, "bed_heights"),
                          ({"bed_heights": (20.0,), "run_time": 0.0}, "run_time"),
                          ({"bed_heights": (20.0,), "run_time": 1e4, "target_dwells": 0}, "target_dwells"),
                          ({"bed_heights": (20.0,), "run_time": 1e4, "max_run_time": 5e3}, "max_run_time"),
                          ({"bed_heights": (20.0,), "run_time": 1e4, "structure_interval": -1.0}, "structure_interval"),
                          ({"bed_heights": (20.0,), "run_time": 1e4, "dump_interval": math.nan}, "dump_interval")):
        with pytest.raises(ParameterError, match=f"parameter '{field}'"):
            long_runs.LongRunSettings(**values)


def test_a_run_goes_on_only_while_it_switches_with_fewer_dwells_than_asked():
    assert long_runs.needs_longer({"dwells_low": 3, "dwells_high": 25}, 20)
    assert not long_runs.needs_longer({"dwells_low": 20, "dwells_high": 21}, 20)     # enough in both
    assert not long_runs.needs_longer({"dwells_low": 0, "dwells_high": 0}, 20)       # never switched: no more
    assert not long_runs.needs_longer({"dwells_low": None, "dwells_high": None}, 20)  # no model fitted
    assert not long_runs.needs_longer(None, 20)


@pytest.mark.parametrize("reached, dwells, expected", [
    (None, None, 30000.0),               # not started: its first segment
    (12000.0, None, 30000.0),            # interrupted inside it
    (30000.0, (4, 6), 60000.0),          # switches with too few dwells: another run_time
    (60000.0, (9, 12), 90000.0),
    (30000.0, (0, 0), None),             # does not switch: done
    (30000.0, (22, 25), None),           # enough dwells: done
    (90000.0, (4, 6), None),             # at max_run_time: done, however few
])
def test_each_segment_of_a_long_run_ends_where_its_dwells_say(tmp_path, monkeypatch, reached, dwells, expected):
    """segment_end on a run whose reached time and analysis are set here (the analysis of a real run is
    tests/analysis's): run_time 30000 tau, at most 90000, 20 dwells a state asked for."""
    params = SimulationParams(width=16.0, bed_height=B, eta=4.0, gravity=0.001, run_time=90000.0)
    run = long_runs.LongRun("above", params, "x")
    monkeypatch.setattr(long_runs.runner, "reached_step",
                        lambda run_dir: None if reached is None else params.steps(reached))
    summary = None if dwells is None else {"dwells_low": dwells[0], "dwells_high": dwells[1]}
    monkeypatch.setattr(long_runs.run_analysis, "load_or_analyze", lambda path, settings: summary)
    monkeypatch.setattr(long_runs.store, "default_analysis", lambda p: None)
    assert long_runs.segment_end(run, tmp_path, PRESET.long_runs) == expected
