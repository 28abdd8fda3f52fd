"""lmpgran analyze on a real short LAMMPS run: outputs addressed by settings, their reuse; the in-situ
profile against the dump's."""

import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest

from lmpgran import cli
from lmpgran.analysis import run_analysis
from lmpgran.analysis.dimension_state import DimensionState, classify_state
from lmpgran.analysis.flat_region import MIN_FLAT_LENGTH, analyse_snapshots
from lmpgran.analysis.order_parameter import OrderParameter
from lmpgran.analysis.packing import PackingProfile
from lmpgran.analysis.summary import FIELD, FIELDS, TABLE_COLUMNS, table_row
from lmpgran.engines.lammps import restitution
from lmpgran.errors import ParameterError
from lmpgran.io import dumps, tables
from lmpgran.lifecycle import runner
from lmpgran.model import contact
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """a = 9, b = 10, eta = 1, g = 0.02 (steady CM_y ~ 20 d after ~100 tau): 300 tau.

    Dumps on every series sample, so that every profile sample (every second one) has a frame.
    """
    params = SimulationParams(width=9.0, bed_height=10.0, gravity=0.02, run_time=300.0, sample_interval=0.5,
                              profile_interval=1.0, dump_interval=0.5, restart_interval=300.0)
    return runner.run(params, tmp_path_factory.mktemp("runs"), progress=False).run_dir


def test_in_situ_profile_agrees_with_the_dump(short_run):
    """Same rows, same steps: LAMMPS's fix ave/chunk counts and the dump's centres give one profile.

    The only difference is y_CM: 12 digits in the series, the mean of 10-digit y in the dump.
    """
    params = short_run.params()
    profile, series = short_run.profile(), short_run.series()
    steps = np.unique(profile["step"])[100:]                         # after 100 tau
    insitu = PackingProfile.from_insitu(profile[profile["step"].isin(steps)], series, params.width,
                                        n_bootstrap=0).run()
    frames = [f for f in dumps.iter_frames(short_run / "dump.lammpstrj") if f.step in set(steps)]
    posthoc = PackingProfile(frames, params.width, n_bootstrap=0).run()
    assert insitu.results.n_frames == posthoc.results.n_frames == 200
    a, b = insitu.results.cells, posthoc.results.cells
    common = np.intersect1d(np.round(a.offset, 6), np.round(b.offset, 6))
    pick = lambda cells: cells.value[np.isin(np.round(cells.offset, 6), common)]
    np.testing.assert_allclose(pick(a), pick(b), atol=1e-6)
    assert a.sigma == pytest.approx(b.sigma, abs=1e-3)


def test_analyze_writes_summary_and_figures(short_run, capsys):
    assert cli.main(["analyze", str(short_run.path), "--bootstrap", "20"]) == 0
    assert "state:" in capsys.readouterr().out
    settings = run_analysis.AnalysisSettings(n_bootstrap=20,
                                             inelasticity=restitution.cached_inelasticity(short_run.params()))
    out = short_run.path / "analysis" / settings.key
    index = json.loads((short_run.path / "analysis" / "index.json").read_text())
    assert index["latest"] == settings.key and index["analyses"][settings.key] == settings.canonical()
    assert json.loads((out / "settings.json").read_text()) == settings.canonical()
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == [field.name for field in FIELDS] and summary["analysis_dir"] == f"analysis/{settings.key}"
    row = table_row(summary)
    assert list(row) == list(TABLE_COLUMNS) and [row["alpha_low"], row["alpha_high"]] == summary["alpha_interval"]
    for name in ("p_of_L.png", "L_time.png", "packing_profile.png", "solid_structure.png", "p_of_L.parquet",
                 "packing_profile.parquet", "solid_structure.parquet"):
        assert (out / name).stat().st_size > 0, name
    assert summary["state"] in ("1D", "2D", "bistable") and summary["profile_source"] == "in-situ"
    assert 30.0 <= summary["discard_time"] <= 150.5             # >= 10 % of the run; MSER keeps >= half
    # e' of the head-on pair at the production dt: closed form within 1 % (docs/model.md §2, measured 0.09 %)
    assert summary["inelasticity_measured"] == pytest.approx(1 - contact.restitution(8000.0, 1.0), rel=0.01)
    assert summary["eb"] == summary["inelasticity_measured"] * 10.0            # e' b / d with b = 10 d
    hist = pd.read_parquet(out / "p_of_L.parquet")
    width = np.diff(hist["centre"]).mean()
    assert (hist["density"] * width).sum() == pytest.approx(1.0, rel=1e-6)    # a probability density
    # the row profile holds every disk: the integral of (centres per cell) over y is N / (a/d)
    profile = pd.read_parquet(out / "packing_profile.parquet")
    assert (profile["value"] * np.diff(profile["offset"]).mean()).sum() == pytest.approx(90 / 9.0, rel=1e-6)
    # units in the schemas: L's [d^2/tau] (summary field peaks_of_P), so P(L) is per d^2/tau; offsets [d]
    assert tables.read_units(out / "p_of_L.parquet") == {"centre": "d^2/tau", "density": "tau/d^2",
                                                         "error": "tau/d^2"}
    assert tables.read_units(out / "packing_profile.parquet")["offset"] == FIELD["sigma"].unit == "d"
    assert tables.read_units(out / "solid_structure.parquet")["solid_density"] == "1/d^2"


def test_one_density_per_window_gives_the_numbers_of_the_separate_analyses(short_run):
    """analyze_run smooths P(L) once for the fits and the state; OrderParameter and DimensionState
    on the same window each smooth it themselves: the same numbers."""
    summary = run_analysis.analyze_run(short_run.path, n_bootstrap=20)
    series = short_run.series()
    window = series[series["time"] >= summary["discard_time"]].reset_index(drop=True)
    order = OrderParameter(window, n_bootstrap=20).run().results
    state = DimensionState(window).run().results
    assert summary["alpha"] == order.gennorm.alpha and summary["alpha_interval"] == list(order.gennorm.interval)
    assert summary["peaks_of_P"] == order.peaks.tolist() and summary["gamma0"] == order.half_normal.gamma0
    # the state's two-state model also reads the run's solid fraction (here from its dump's frames)
    frames = [f for f in dumps.iter_frames(short_run.path / "dump.lammpstrj") if f.step >= window["step"].iloc[0]]
    solid = (np.array([f.step for f in frames]) * short_run.params().time_step,
             analyse_snapshots(frames, short_run.params().width).solid_fraction)
    with_solid = classify_state(window["time"], window["L_net"], solid=solid)
    assert summary["state"] == with_solid.state and summary["state_reason"] == with_solid.two_state.reason
    assert summary["dwells_low"] == len(with_solid.two_state.dwell_low)
    assert summary["solid_separation"] == pytest.approx(with_solid.two_state.solid_separation, nan_ok=True)
    assert summary["modes"] == state.modes.tolist()
    assert summary["modes"] == state.modes.tolist()


def test_analyses_are_addressed_by_their_settings_and_reused(short_run, monkeypatch):
    run_analysis.analyze_run(short_run.path, n_bootstrap=0)
    without = run_analysis.AnalysisSettings(n_bootstrap=0)
    with_e = run_analysis.AnalysisSettings(n_bootstrap=0, inelasticity=0.01)
    # no e' given: e'b' is not computed and says why; h'/b'^2 needs no e'
    stored = json.loads((run_analysis.analysis_directory(short_run.path, without) / "summary.json").read_text())
    assert stored["eb"] is None and "no e' given" in stored["not_computed"]["eb"]
    assert stored["h_over_b2"] == pytest.approx(stored["h"] / 10.0 ** 2)       # b = 10 d
    assert stored["sigma_error"] is None and "no bootstrap" in stored["not_computed"]["sigma_error"]

    calls = []
    analyze = run_analysis.analyze_run
    monkeypatch.setattr(run_analysis, "analyze_run", lambda *a, **k: calls.append(k) or analyze(*a, **k))
    assert run_analysis.load_or_analyze(short_run.path, without) == stored and calls == []
    made = run_analysis.load_or_analyze(short_run.path, with_e)                  # other settings: made beside
    assert len(calls) == 1 and made["eb"] == 0.01 * 10.0 and made["analysis_dir"] != stored["analysis_dir"]
    assert (run_analysis.analysis_directory(short_run.path, without) / "summary.json").exists()
    index = json.loads((short_run.path / "analysis" / "index.json").read_text())
    assert {without.key, with_e.key} <= set(index["analyses"]) and index["latest"] == with_e.key
    # a Parquet cache newer than the stored analysis (as on a run unpacked without its caches): reused;
    # the series it caches newer: made again
    later = (run_analysis.analysis_directory(short_run.path, without) / "summary.json").stat().st_mtime + 10
    os.utime(short_run.path / "series.parquet", (later, later))
    assert run_analysis.load_or_analyze(short_run.path, without) == stored and len(calls) == 1
    os.utime(short_run.path / "series.dat", (later, later))
    assert run_analysis.load_or_analyze(short_run.path, without) == stored and len(calls) == 2


def test_bad_settings_are_named():
    with pytest.raises(ParameterError, match=r"'inelasticity' = 1\.5 .*\(0, 1\)"):
        run_analysis.AnalysisSettings(inelasticity=1.5)
    with pytest.raises(ParameterError, match=r"'definition' = 'sum' .*'printed', 'net'"):
        run_analysis.AnalysisSettings(definition="sum")
    # the key is of the values, not of how they were written
    assert run_analysis.AnalysisSettings(discard=100).key == run_analysis.AnalysisSettings(discard=100.0).key


def test_without_profile_the_dump_is_used_and_without_either_the_lengths_say_why(short_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(short_run.path, copy, ignore=shutil.ignore_patterns("analysis"))
    for name in ("profile.dat", "profile.parquet"):
        (copy / name).unlink(missing_ok=True)
    from_dump = run_analysis.analyze_run(copy, n_bootstrap=0, inelasticity=0.01)
    in_situ = run_analysis.analyze_run(short_run.path, n_bootstrap=0, inelasticity=0.01)
    # the dump has a frame at every series sample, the in-situ profile at every second one, of the same
    # rows: sigma differed by 0.09 d (its bootstrap error is ~5 d), see test_in_situ_profile_agrees_with_the_dump
    assert from_dump["profile_source"] == "dump" and from_dump["n_profile_frames"] > in_situ["n_profile_frames"]
    assert from_dump["sigma"] == pytest.approx(in_situ["sigma"], abs=1.0)
    assert from_dump["solid_fraction"] == in_situ["solid_fraction"]     # the structure is the dump's in both
    (copy / "dump.lammpstrj").unlink()
    bare = run_analysis.analyze_run(copy, n_bootstrap=0, inelasticity=0.01)
    assert bare["sigma"] is None and bare["not_computed"]["sigma"] == run_analysis.NO_PROFILE
    for name in run_analysis.STRUCTURE_FIELDS:
        assert bare[name] is None and bare["not_computed"][name] == run_analysis.NO_DUMP
    assert bare["h_over_b2"] is None and run_analysis.NO_DUMP in bare["not_computed"]["h_over_b2"]
    assert "solid_structure" not in bare["figures"]
    assert bare["state"] == in_situ["state"] and bare["alpha"] == in_situ["alpha"]       # P(L) needs no profile


@pytest.fixture(scope="module")
def fluid_narrow_run(tmp_path_factory):
    """The paper's narrow pipe a = 9 d, b = 30 d (N = 270) at eta = 1, g = 0.004: 1500 tau, a dump every 5 tau.

    The bed is launched from rest to CM ~ 130 d and settles to CM ~ 34 d after ~750 tau (measured).
    """
    params = SimulationParams(width=9.0, bed_height=30.0, eta=1.0, gravity=0.004, run_time=1500.0,
                              sample_interval=0.5, profile_interval=1.0, dump_interval=5.0, restart_interval=1500.0)
    return runner.run(params, tmp_path_factory.mktemp("fluid"), progress=False).run_dir


def test_a_fluid_narrow_run_has_no_flat_region(fluid_narrow_run):
    """eta = 1 at a = 9 d, b = 30 d holds no solid structure (issue 9: a few per cent of disks ordered,
    profile maximum ~0.92 centres per cell, far below the close-packed 10/9).

    At this g the bed is denser than at the issue's calibrated g = 0.0018 (CM ~ 34 d instead of ~ 55 d),
    and more of its disks are momentarily ordered: solid fraction 0.18 +- 0.02 measured here, 0.08 +-
    0.01 at g = 0.0018 over 1500-3000 tau; in neither does any height hold solid disks in most frames.
    """
    summary = run_analysis.analyze_run(fluid_narrow_run.path, n_bootstrap=0)
    assert summary["flat_region"] is False and summary["h"] < MIN_FLAT_LENGTH         # measured: h = 0
    assert summary["h_over_b2"] == pytest.approx(summary["h"] / 30.0 ** 2)
    assert summary["close_packed_level"] == pytest.approx(10 / 9)               # 10 columns of a 9 d pipe
    # a fluid: a minority of disks solid (a close-packed block is > 90 % solid, tests/analysis/test_structure.py);
    # the largest solid cluster holds at most the solid disks of its frame (measured: 28 of 270 on average)
    assert 0.0 < summary["solid_fraction"] < 0.5
    assert 0.0 < summary["largest_solid_cluster"] <= summary["solid_fraction"] * 270
    # independently: every dump frame of the window counted, the solid fraction averaged frame by frame
    from lmpgran.analysis.structure import frame_structure

    first_step = fluid_narrow_run.params().steps(summary["window"][0])
    frames = [f for f in dumps.iter_frames(fluid_narrow_run / "dump.lammpstrj") if f.step >= first_step]
    assert summary["n_structure_frames"] == len(frames) >= 100                  # >= 500 tau / 5 tau
    per_frame = [frame_structure(f.positions, 9.0, area_fraction=False).solid_fraction for f in frames]
    assert summary["solid_fraction"] == pytest.approx(np.mean(per_frame), rel=1e-12)
    assert 0.0 < summary["solid_fraction_error"] < summary["solid_fraction"]   # batch means over >= 16 frames
    # h from the stored phi(u): the integral of clip(2 phi - 1, 0, 1) on its 0.1 d bins
    structure = pd.read_parquet(fluid_narrow_run.path / summary["analysis_dir"] / "solid_structure.parquet")
    phi = structure["solid_row_fraction"].fillna(0.0).to_numpy()
    assert summary["h"] == pytest.approx(np.clip(2 * phi - 1, 0, 1).sum() * 0.1, abs=1e-9)
    assert (fluid_narrow_run.path / summary["analysis_dir"] / "solid_structure.png").stat().st_size > 0
