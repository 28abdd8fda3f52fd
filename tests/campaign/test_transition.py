"""The search for eta* on synthetic points whose answer is known (no LAMMPS).

A point is flat exactly above a chosen eta*; the k-section must bracket it to the tolerance
in a number of rounds fixed by arithmetic: each round of 2 points divides log(eta_high/eta_low)
by 3, so [0.5, 4] (log ratio ln 8) reaches a ratio <= 1.1 (ln 1.1) after ceil(log3(ln 8 / ln 1.1))
= 3 rounds, 2 + 3 x 2 = 8 points.
"""

import math

import numpy as np
import pytest

from lmpgran.analysis.flat_region import StructureSummary
from lmpgran.campaign import transition
from lmpgran.errors import CalibrationError, ParameterError
from lmpgran.model.params import SimulationParams


def point(eta: float, flat: bool, gravity: float = 0.003) -> transition.TransitionPoint:
    nan = math.nan
    return transition.TransitionPoint(eta=eta, gravity=gravity, calibrated=True, cm=60.0, inelasticity=nan,
                                      eb=nan, solid_fraction=nan, solid_fraction_error=nan, h=2.0 if flat else 0.0,
                                      h_over_b2=nan, plateau_level=nan, close_packed_level=nan,
                                      profile_maximum=nan, flat=flat, profile_plateau=nan, profile_plateau_level=nan,
                                      window_start=1000.0,
                                      h_by_seed=(2.0 if flat else 0.0,),
                                      stationary=True, run_id="x", run_cm=60.0, cm_on_target=True)


def step_at(eta_star: float, calls: list):
    def measure(etas, known):
        calls.append(list(etas))
        return [point(e, e > eta_star) for e in etas]
    return measure


@pytest.mark.parametrize("eta_star", [0.61, 1.37, 3.9])
def test_k_section_brackets_a_step_to_the_tolerance_in_the_predicted_rounds(eta_star):
    calls = []
    points = transition.k_section(step_at(eta_star, calls), 0.5, 4.0, rel_tolerance=0.1, max_points=20, per_round=2)
    (low, high), monotonic = transition.bracket_of(points)
    assert low < eta_star < high and high / low <= 1.1 and monotonic
    assert len(calls) == 4 and len(points) == 8          # the two ends, then 3 rounds of 2 (module notes)


def test_a_bracket_whose_ends_agree_is_widened_by_factors_of_two():
    calls = []
    points = transition.k_section(step_at(6.0, calls), 0.5, 4.0, rel_tolerance=0.1, max_points=20, per_round=2)
    assert calls[1] == [8.0]                              # both ends not flat: widened upwards once
    (low, high), _ = transition.bracket_of(points)
    assert low < 6.0 < high and high / low <= 1.1


def test_max_points_caps_the_search():
    points = transition.k_section(step_at(1.37, []), 0.5, 4.0, rel_tolerance=1e-6, max_points=5, per_round=2)
    assert len(points) == 5


def test_bracket_of_flags_interleaved_points():
    (low, high), monotonic = transition.bracket_of([point(1.0, False), point(2.0, True), point(3.0, False)])
    assert (low, high) == (1.0, 2.0) and not monotonic
    assert transition.bracket_of([point(1.0, True)]) == ((0.0, 1.0), True)


def test_first_gravity_interpolates_a_power_law_exactly():
    """g = 0.004 eta^-0.7 through two points gives the same law between and beyond them."""
    known = [point(1.0, False, 0.004), point(4.0, True, 0.004 * 4.0 ** -0.7)]
    for eta in (2.0, 8.0, 0.5):
        assert transition.first_gravity(known, eta, 1.0) == pytest.approx(0.004 * eta ** -0.7, rel=1e-12)
    assert transition.first_gravity([], 2.0, 0.003) == 0.003


def test_a_wide_pipe_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(CalibrationError, match="not narrow"):
        transition.locate_transition(SimulationParams(width=40.0, bed_height=30.0), 0.5, 4.0, runs_root=tmp_path)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("settings", [{"calibration_times": (100.0,)}, {"calibration_times": (-1.0, 100.0)},
                                      {"calibration_times": (10.0, math.nan)}, {"max_probes": 1}])
def test_bad_calibration_settings_are_refused_before_anything_runs(tmp_path, settings):
    with pytest.raises(ParameterError, match=next(iter(settings))):
        transition.locate_transition(SimulationParams(width=9.0, bed_height=30.0), 0.5, 4.0, runs_root=tmp_path,
                                     **settings)
    assert not any(tmp_path.iterdir())


def test_a_bad_per_round_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(ParameterError, match="per_round"):
        transition.locate_transition(SimulationParams(width=9.0, bed_height=30.0), 0.5, 4.0, runs_root=tmp_path,
                                     per_round=0)
    assert not any(tmp_path.iterdir())


class _FirstLook:
    """An executor that asks the planner once what to run, keeps the answer, and runs nothing."""

    cores, mode = 2, "local"

    def run(self, look, on_done, directory, say=print):
        self.tasks = look(set())
        raise StopIteration


def test_searches_at_several_bed_heights_ask_for_their_first_runs_at_once(tmp_path):
    """Side by side: the first look of two searches (b = 20 and 30 d) holds the first calibration
    probes of both ends of both brackets, so no b waits for another's search to end."""
    searches = [transition.Search.start(SimulationParams(width=9.0, bed_height=b, gravity=1e-3), 1.0, 2.0, None, 0.1,
                                        6, tmp_path / "runs", None, 2) for b in (20.0, 30.0)]
    executor = _FirstLook()
    with pytest.raises(StopIteration):
        transition.locate_transitions(searches, executor, tmp_path)
    assert sorted({(t.params.bed_height, t.params.eta) for t in executor.tasks}) == \
        [(20.0, 1.0), (20.0, 2.0), (30.0, 1.0), (30.0, 2.0)]
    assert {t.kind for t in executor.tasks} == {"point"}


# ----- the averaged window of one point: MSER-5 on the solid fraction (synthetic snapshots) ----------

def _column_block(per_column: int, y0: float):
    """The close-packed state of a 9 d pipe (10 columns, odd ones raised by d/2): solid but its corners."""
    return np.array([(-4.0 + c * 8.0 / 9.0, y0 + j + 0.5 * (c % 2)) for c in range(10) for j in range(per_column)])


def _snapshots(n_molten: int, n_solid: int, seed: int = 5):
    """n_molten snapshots of the block's disks scattered at random over its region, then n_solid of the block."""
    pytest.importorskip("freud")
    block = _column_block(15, 20.0)
    rng = np.random.default_rng(seed)
    lo, hi = block.min(axis=0), block.max(axis=0)
    return [rng.uniform(lo, hi, size=block.shape) for _ in range(n_molten)] + [block] * n_solid


def test_a_solid_that_forms_after_a_molten_start_is_averaged_from_where_it_formed():
    """40 molten then 60 solid snapshots: MSER cuts the 40 (the molten batches lie far from the solid mean;
    the block's snapshots are identical, so any cut between 40 and the half, 50, leaves zero variance and
    round-off picks among them), and the kept part is the block alone, stationary, with the block's own h."""
    structure, cut, stationary = transition.steady_structure(_snapshots(40, 60), 9.0)
    block_alone, _, _ = transition.steady_structure(_snapshots(0, 60), 9.0)
    assert 40 <= cut <= 50 and stationary
    assert structure.h == pytest.approx(block_alone.h) and structure.h > 14.0


def test_a_solid_that_forms_late_is_not_stationary():
    """70 molten then 30 solid: MSER cuts at most half (50), so the kept part still switches: not stationary."""
    _, cut, stationary = transition.steady_structure(_snapshots(70, 30), 9.0)
    assert cut <= 50 and not stationary


def test_averaged_from_the_start_every_snapshot_counts():
    """40 molten then 60 solid, averaged from t = 0 (the from_start variant): nothing is cut, the solid
    fraction is the mean over all 100 snapshots, 0.6 of the block's, and the series is not stationary."""
    pooled, starts, stationary, _ = transition.pooled_structure([_frames(_snapshots(40, 60))], 9.0, cut=False)
    block, _, _, _ = transition.pooled_structure([_frames(_snapshots(0, 60))], 9.0, cut=False)
    assert starts == [0] and not stationary and pooled.solid_fraction.shape == (100,)
    assert pooled.solid_fraction_mean == pytest.approx(0.6 * block.solid_fraction_mean, rel=0.05)


def test_too_few_snapshots_are_neither_cut_nor_called_stationary():
    structure, cut, stationary = transition.steady_structure(_snapshots(5, 20), 9.0)   # 25 < 4 x 8
    assert cut == 0 and not stationary and structure.solid_fraction.shape == (25,)


def _frames(snapshots):
    from lmpgran.io.dumps import Frame
    return [Frame(step=10 * i, ids=np.arange(len(x)), positions=x, velocities=np.zeros_like(x),
                  box=np.array([[-4.5, 4.5], [0.0, 40.0]])) for i, x in enumerate(snapshots)]


def test_pooled_seeds_give_the_h_of_their_pooled_solid_row_fraction_not_the_mean_h():
    """One seed solid throughout, one molten throughout: phi = 1/2 over the block, so the pooled
    h = Integral clip(2 phi - 1, 0, 1) = 0 (flat_region's definition), while the runs' h are ~15 d and ~0.
    30 snapshots each are too few to cut (< 4 x MIN_BLOCKS), so exactly half the pooled snapshots hold the block."""
    solid, molten = _frames(_snapshots(0, 30)), _frames(_snapshots(30, 0))
    pooled, starts, stationary, h_by_run = transition.pooled_structure([solid, molten], 9.0)
    assert h_by_run[0] > 14.0 and h_by_run[1] < 1.0 and starts == [0, 0] and not stationary
    assert pooled.h < 0.5 and pooled.solid_fraction.shape == (60,)
    both, _, _, _ = transition.pooled_structure([solid, _frames(_snapshots(0, 30))], 9.0)
    assert both.h == pytest.approx(h_by_run[0])


def test_pooled_seeds_are_stationary_only_if_every_seed_is():
    grown, late = _frames(_snapshots(40, 60)), _frames(_snapshots(70, 30))
    _, starts, stationary, _ = transition.pooled_structure([grown, late], 9.0)
    assert not stationary and 400 <= starts[0] <= 500         # the first seed cut where its block formed
    assert transition.pooled_structure([grown], 9.0)[2]


def test_the_averaged_window_starts_where_the_cm_is_stationary():
    """A made-up CM_y: 90 d decaying to 60 d with a 600 tau time constant, then noise about 60 d; the
    window starts after most of the decay (an exponential's last ~5 % takes about 3 time constants),
    not at the 1000 tau transient, and never before it."""
    rng = np.random.default_rng(3)
    time = np.arange(0.0, 9000.0, 0.25)
    cm = 60.0 + 30.0 * np.exp(-time / 600.0) + rng.normal(0.0, 1.0, time.size)
    start = transition.cm_stationary_from(time, cm, 1000.0)
    assert 1500.0 <= start <= 4500.0
    assert abs(cm[time >= start].mean() - 60.0) < 0.5
    flat = 60.0 + rng.normal(0.0, 1.0, time.size)
    assert transition.cm_stationary_from(time, flat, 1000.0) == pytest.approx(1000.0, abs=400.0)


def summary_with_plateau(level: float, length: float = 12.0, h: float = 0.0) -> StructureSummary:
    """A time-averaged structure whose d x d profile is flat at ``level`` over ``length`` d, falling by 0.2
    per d outside, in a pipe whose close-packed level is 1.111; solid-order h as given."""
    offset = np.arange(-25.0, 25.0, 0.1)
    profile = np.clip(level - np.maximum(np.abs(offset) - length / 2, 0.0) * 0.2, 0.0, None)
    nan, none = math.nan, np.zeros(0)
    return StructureSummary(solid_fraction=none, largest_cluster=none, y_cm=none, solid_fraction_mean=nan,
                            solid_fraction_error=nan, offset=offset, solid_density=profile, solid_row_fraction=profile,
                            cell_profile=profile, h=h, plateau_level=nan, close_packed_level=1.111,
                            profile_maximum=level, diameter=1.0)


@pytest.mark.parametrize("level, h, flat", [
    # a dense unordered bed: 12 d at 84 % of close packing, no solid order
    (0.93, 0.0, {"solid": False, "profile": True, "packed": False}),
    # a block: 12 d at 98 % of close packing, solid-ordered
    (1.09, 12.0, {"solid": True, "profile": True, "packed": True}),
    # the profile at random close packing (area fraction 0.84 of the hexagonal 0.9069) is not yet packed
    (0.995 * 0.84 / 0.9069 * 1.111, 0.0, {"solid": False, "profile": True, "packed": False}),
    (1.005 * 0.84 / 0.9069 * 1.111, 0.0, {"solid": False, "profile": True, "packed": True}),
])
def test_the_three_readings_of_a_flat_region(level, h, flat):
    summary = summary_with_plateau(level, h=h)
    assert {flat_by: transition.is_flat(summary, flat_by) for flat_by in transition.FLAT_BY} == flat


def test_a_packed_plateau_shorter_than_min_flat_length_is_not_flat():
    assert not transition.is_flat(summary_with_plateau(1.09, length=2.0), "packed")


def test_the_command_line_offers_every_reading_and_no_other(capsys):
    """lmpgran transition --flat-by lists its choices without importing the campaign (start-up time):
    they must be FLAT_BY's, in its order, solid by default."""
    from lmpgran.cli import build_parser

    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.parse_args(["transition", "--help"])
    assert "--flat-by {" + ",".join(transition.FLAT_BY) + "}" in capsys.readouterr().out
    assert parser.parse_args(["transition"]).flat_by == "solid"
    for reading in transition.FLAT_BY:
        assert parser.parse_args(["transition", "--flat-by", reading]).flat_by == reading
    for other in ("plateau", "SOLID", ""):
        with pytest.raises(SystemExit):
            parser.parse_args(["transition", "--flat-by", other])


def test_a_points_snapshot_structure_is_stored_and_read_back_without_the_dumps(tmp_path):
    """The structure read from a run's dump (40 molten then 60 solid snapshots, averaged from t = 0) is
    stored beside the run: read again with the dump gone it is the same record, field for field, and
    equals pooled_structure's reading of the same frames (the independent path); once the run is marked
    packed, a reading with other settings has nothing stored and is refused."""
    from lmpgran.errors import RunDirectoryError
    from lmpgran.io.dumps import append_frame
    from lmpgran.lifecycle.rundir import PACKED_FILE, RunDirectory

    params = SimulationParams(width=9.0, bed_height=15.0, gravity=1e-3)
    run = tmp_path / "run"
    run.mkdir()
    snapshots = _snapshots(40, 60)
    for i, x in enumerate(snapshots):
        append_frame(run / "dump.lammpstrj", 10 * i, x, np.zeros_like(x), params)
    first = transition.snapshot_structure([RunDirectory(run)], params, 0.0, 3.0, True, "solid")
    pooled, _, stationary, _ = transition.pooled_structure([_frames(snapshots)], 9.0, cut=False)
    assert first.solid_fraction == pytest.approx(pooled.solid_fraction_mean, rel=1e-6)
    assert first.h == pytest.approx(pooled.h, rel=1e-6) and first.stationary == stationary
    assert len(list(run.glob("point_structure-*.json"))) == 1
    (run / "dump.lammpstrj").unlink()
    assert transition.snapshot_structure([RunDirectory(run)], params, 0.0, 3.0, True, "solid") == first
    (run / PACKED_FILE).write_text("{}")
    with pytest.raises(RunDirectoryError, match="packed"):
        transition.snapshot_structure([RunDirectory(run)], params, 0.0, 3.0, True, "profile")


def test_the_outputs_of_probes_no_point_measured_are_dropped_and_the_probes_marked(tmp_path):
    """Runs named by a point's stored structure keep everything; a probe of that point (other g) with a
    dump and profile loses them (the bytes freed are theirs) and is marked packed; a probe with neither,
    and a probe of a point not yet measured (other eta), are left alone."""
    import json

    from lmpgran.lifecycle.rundir import PACKED_FILE, RunDirectory

    def run(name, outputs=True, **values):
        params = SimulationParams(**{"width": 9.0, "bed_height": 15.0, "gravity": 1e-3, "eta": 2.0, **values})
        path = tmp_path / "runs" / name
        RunDirectory(path).write_params(params)
        (path / "series.dat").write_text("0 1\n")
        if outputs:
            (path / "dump.lammpstrj").write_bytes(b"d" * 100)
            (path / "profile.dat").write_bytes(b"p" * 20)
        return path

    measured, second_seed = run("measured"), run("seed2", seed=2)
    probe, bare, other = run("probe", gravity=2e-3), run("bare", outputs=False, gravity=3e-3), run("other", eta=3.0)
    (measured / transition.STRUCTURE_FILE.format(key="k")).write_text(json.dumps(
        {"reading": {"runs": ["measured", "seed2"]}, "structure": {
            **{n: 0.0 for n in ("solid_fraction", "solid_fraction_error", "h", "plateau_level", "close_packed_level",
                                "profile_maximum", "profile_plateau", "profile_plateau_level")},
            "flat": False, "stationary": True, "window_start_step": 0, "h_by_seed": [0.0, 0.0]}}))
    assert transition.drop_probe_outputs(tmp_path / "runs") == (1, 120)
    assert not (probe / "dump.lammpstrj").exists() and not (probe / "profile.dat").exists()
    assert json.loads((probe / PACKED_FILE).read_text())["dropped"] == ["dump.lammpstrj", "profile.dat"]
    for kept in (measured, second_seed, other):
        assert (kept / "dump.lammpstrj").exists() and not (kept / PACKED_FILE).exists()
    assert not (bare / PACKED_FILE).exists() and (probe / "series.dat").exists()
    assert transition.drop_probe_outputs(tmp_path / "runs") == (0, 0)       # once only
