"""Runs end to end: outputs, engines, crashes and resumes, errors."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from conftest import read_text_dump

from lmpgran.engines.lammps import deck, lammps_env, plugin
from lmpgran.errors import LammpsError, ParameterError, PluginBuildError
from lmpgran.engines.lammps.driver import LammpsExecutable
from lmpgran.io.dumps import iter_frames
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.engine import make_engine
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

SMALL = dict(width=9.0, bed_height=10.0, eta=1.0, gravity=0.004, sample_interval=0.5)


def test_in_situ_series_equals_recomputation_from_dump(tmp_path):
    """L = sum|x v_y|/N, L_net = |sum x v_y|/N, CM_y and KE in-situ vs the same sums over the dump.

    L_net is a sum of terms of both signs: its rounding is absolute (10 dumped digits of each term).
    """
    params = SimulationParams(**SMALL, run_time=20.0, dump_interval=0.5)
    result = runner.run(params, tmp_path, progress=False)
    series = result.run_dir.series().set_index("step")
    steps, frames = read_text_dump(result.run_dir / "dump.lammpstrj")
    assert len(steps) == len(series) == 40
    x, y, vx, vy = frames[..., 1], frames[..., 2], frames[..., 4], frames[..., 5]
    n = frames.shape[1]
    np.testing.assert_allclose(series.loc[steps, "L"], np.abs(x * vy).sum(axis=1) / n, rtol=1e-8)
    net = np.abs((x * vy).sum(axis=1)) / n
    np.testing.assert_allclose(series.loc[steps, "L_net"], net, rtol=1e-6, atol=1e-9 * np.abs(x * vy).max())
    np.testing.assert_allclose(series.loc[steps, "cm_y"], y.mean(axis=1), rtol=1e-9)
    np.testing.assert_allclose(series.loc[steps, "ke"], 0.5 * (vx ** 2 + vy ** 2).sum(axis=1), rtol=1e-8)
    assert series["resets"].is_monotonic_increasing and series["resets"].iloc[-1] > 0


@pytest.mark.parametrize("engine", ["python", "reference"])
def test_in_situ_profile_equals_row_counts_of_the_dump(tmp_path, engine):
    """profile.dat: centres per row [j d, (j+1) d) and their mean v_y, vs the same counts over the dump."""
    params = SimulationParams(**SMALL, run_time=20.0, dump_interval=0.5, profile_interval=1.0)
    run_dir = runner.run(params, tmp_path, engine=engine, progress=False).run_dir
    profile = run_dir.profile()
    steps, frames = read_text_dump(run_dir / "dump.lammpstrj")
    profile_steps = np.unique(profile["step"])
    assert len(profile_steps) == 20 and set(profile_steps) <= set(steps)
    for step in profile_steps:
        frame = frames[list(steps).index(step)]
        rows = np.floor(frame[:, 2]).astype(int)                  # d = 1
        occupied, counts = np.unique(rows, return_counts=True)
        sample = profile[profile["step"] == step]
        np.testing.assert_array_equal(sample["y"], occupied + 0.5)
        np.testing.assert_array_equal(sample["count"], counts)
        mean_vy = [frame[rows == row, 5].mean() for row in occupied]
        np.testing.assert_allclose(sample["vy"], mean_vy, rtol=1e-6, atol=1e-9)


def test_run_directory_contents_and_noop_rerun(tmp_path, monkeypatch):
    params = SimulationParams(**SMALL, run_time=5.0)
    monkeypatch.chdir(tmp_path)
    first = runner.run(params, "runs", progress=False)       # a relative root, as the CLI default
    run_dir = first.run_dir
    assert run_dir.path.name == params.run_id
    for name in ("params.json", "bed.data", "in.lammps", "log.lammps", "series.dat", "manifest.json", "status.json"):
        assert (run_dir / name).exists(), name
    assert not list(run_dir.path.glob("*.parquet"))     # caches, left to the first reader
    manifest = run_dir.manifest()
    assert manifest["n_atoms"] == 90 and manifest["n_steps"] == params.n_steps
    assert manifest["lammps_version"] == "22 Jul 2025" and manifest["plugin_hash"] == plugin.source_hash()
    assert json.loads((run_dir / "params.json").read_text())["params"] == params.to_dict()
    log = (run_dir / "log.lammps").read_text()
    assert "pair_style      gran/hooke" in log and "Loop time of" in log          # commands echoed, run done
    mtime = (run_dir / "series.dat").stat().st_mtime_ns
    again = runner.run(params, "runs", progress=False)
    assert again.already_done and again.steps_done == 0
    assert (run_dir / "series.dat").stat().st_mtime_ns == mtime


def test_the_first_reader_of_a_finished_run_caches_its_tables_and_a_continued_run_drops_them(tmp_path):
    """series.parquet is written by the first read of a stopped or complete run and read after it
    (the same columns as the text); a running run, or one whose text is newer, is read from the text."""
    params = SimulationParams(**SMALL, run_time=4.0, restart_interval=1.0)
    run_dir = runner.run(params, tmp_path, progress=False, until=2.0).run_dir
    from_text = run_dir.series_columns(cache=False)
    assert not (run_dir / "series.parquet").exists()
    first = run_dir.series_columns()
    cached = (run_dir / "series.parquet").stat().st_mtime_ns
    for name, values in from_text.items():
        np.testing.assert_array_equal(first[name], values)
        np.testing.assert_array_equal(run_dir.series_columns()[name], values)
    assert (run_dir / "series.parquet").stat().st_mtime_ns == cached           # read, not written again
    runner.run(params, tmp_path, progress=False)                                # continued to its end
    longer = run_dir.series_columns()                   # the stale cache was dropped: the whole run
    assert len(longer["step"]) > len(first["step"])
    np.testing.assert_array_equal(longer["step"], run_dir.series_columns(cache=False)["step"])
    with run_dir.lock():                                # a run in progress: read from the text, not cached
        (run_dir / "series.parquet").unlink()
        run_dir.series_columns()
        assert not (run_dir / "series.parquet").exists()


def test_stop_step_is_the_first_checkpoint_at_or_after_until():
    """until is rounded up to a multiple of restart_interval (a checkpoint to continue from), capped at the end."""
    params = SimulationParams(**SMALL, run_time=10.0, restart_interval=2.0)
    every = params.steps(2.0)
    assert runner.stop_step(params, 3.0) == 2 * every
    assert runner.stop_step(params, 4.0) == 2 * every
    assert runner.stop_step(params, 50.0) == runner.stop_step(params, None) == params.n_steps
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ParameterError, match="until"):
            runner.stop_step(params, bad)


@pytest.mark.parametrize("engine", ["python", "lmp", "reference"])
def test_stopped_run_is_whole_at_its_step_and_continues(tmp_path, engine):
    """A run stopped at 4 tau: status, Parquet and manifest end there, a checkpoint is there; run again
    it continues to the end, and up to the stop its series is that of a run made straight through
    (the reference engine's checkpoint holds its whole state: the rest is identical too)."""
    params = SimulationParams(**SMALL, run_time=8.0, restart_interval=2.0)
    stop = runner.stop_step(params, 3.0)
    first = runner.run(params, tmp_path / "stopped", engine=engine, progress=False, until=3.0)
    run_dir = first.run_dir
    assert (first.end_step, first.steps_done, first.already_done) == (stop, stop, False)
    assert run_dir.status()["state"] == "stopped" and run_dir.status()["step"] == stop
    assert run_dir.manifest()["end_step"] == stop and run_dir.restart_files()[0][0] == stop
    assert stop - params.sample_every < run_dir.series()["step"].iloc[-1] <= stop
    again = runner.run(params, tmp_path / "stopped", engine=engine, progress=False, until=2.0)
    assert again.already_done and again.end_step == stop
    rest = runner.run(params, tmp_path / "stopped", engine=engine, progress=False)
    assert rest.steps_done == params.n_steps - stop and run_dir.is_complete
    series = run_dir.series()
    np.testing.assert_array_equal(series["step"], np.arange(len(series)) * params.sample_every)
    assert [s["steps"] for s in run_dir.manifest()["segments"]] == [stop, params.n_steps - stop]
    straight = runner.run(params, tmp_path / "straight", engine=engine, progress=False).run_dir.series()
    before = series["step"] < stop
    pd.testing.assert_frame_equal(series[before], straight[straight["step"] < stop], check_exact=True)
    if engine == "reference":
        pd.testing.assert_frame_equal(series, straight, check_exact=True)


def test_a_packed_run_asked_to_go_further_runs_again_from_its_start(tmp_path):
    """A run stopped at 3 tau with neither dump nor profile (as a calibration probe), packed and unpacked
    (its restarts dropped): asked for its end it is emptied
    and run from step 0, one segment of every step, and its series is that of a run made straight through
    (the reference engine: bit for bit); asked for no more than it reached, it is left as it is."""
    from lmpgran.campaign import archive

    params = SimulationParams(**SMALL, run_time=8.0, restart_interval=2.0, dump_interval=0.0, profile_interval=0.0)
    stopped = runner.run(params, tmp_path / "here", engine="reference", progress=False, until=3.0).run_dir
    archive.pack(tmp_path / "here", tmp_path / "p.tar.xz")
    archive.unpack([tmp_path / "p.tar.xz"], tmp_path / "there")
    again = RunDirectory(tmp_path / "there" / stopped.path.name)
    assert (again / "packed.json").exists() and not again.restart_files()
    assert runner.run(params, tmp_path / "there", engine="reference", progress=False, until=2.0).already_done
    rest = runner.run(params, tmp_path / "there", engine="reference", progress=False)
    assert rest.steps_done == params.n_steps and not (again / "packed.json").exists() and again.is_complete
    assert [s["steps"] for s in again.manifest()["segments"]] == [params.n_steps]
    straight = runner.run(params, tmp_path / "straight", engine="reference", progress=False).run_dir
    pd.testing.assert_frame_equal(again.series(), straight.series(), check_exact=True)


@pytest.mark.parametrize("engine", ["python", "reference"])
def test_shorter_request_of_a_run_cut_off_past_it_runs_nothing(tmp_path, engine):
    """A run stopped at 2 tau, continued and cut off after its 6 tau checkpoint, then asked for 3 tau
    (a calibration's probe window asked again on resuming a study): nothing runs, the run is stopped
    at its checkpoint, its outputs end there and its manifest keeps the segments that ran."""
    params = SimulationParams(**SMALL, run_time=10.0, restart_interval=2.0)
    run_dir = runner.run(params, tmp_path, engine=engine, progress=False, until=2.0).run_dir
    cut = runner.run(params, tmp_path, engine=engine, progress=False, until=6.0).end_step
    segments = run_dir.manifest()["segments"]
    run_dir.set_status("running", step=cut, engine=engine)       # as if killed on the way to the end
    again = runner.run(params, tmp_path, engine=engine, progress=False, until=3.0)
    assert (again.already_done, again.steps_done, again.end_step) == (True, 0, cut)
    assert run_dir.status()["state"] == "stopped" and run_dir.status()["step"] == cut
    assert run_dir.manifest()["segments"] == segments
    assert cut - params.sample_every < run_dir.series()["step"].iloc[-1] <= cut
    rest = runner.run(params, tmp_path, engine=engine, progress=False)
    assert rest.steps_done == params.n_steps - cut and run_dir.is_complete


@pytest.mark.parametrize("engine", ["python", "reference"])
def test_a_run_started_from_another_starts_from_its_last_frame(tmp_path, engine):
    """start_from: the bed is the start run's last dumped frame, positions and velocities as dumped
    (LAMMPS writes them to 17 digits: the first sample's CM is that frame's mean height); a start
    run that is not complete, not dumped, or of another pipe is refused by name."""
    first = SimulationParams(**SMALL, run_time=6.0, dump_interval=2.0)
    start = runner.run(first, tmp_path, engine=engine, progress=False).run_dir
    last = list(iter_frames(start / "dump.lammpstrj"))[-1]
    assert first.n_steps - first.steps(first.dump_interval) < last.step <= first.n_steps
    follow = SimulationParams(**dict(SMALL, eta=0.5), run_time=2.0, dump_interval=1.0, start_from=first.run_id)
    run_dir = runner.run(follow, tmp_path, engine=engine, progress=False).run_dir
    bed = run_dir / "bed.data"
    atoms = np.loadtxt(bed.read_text().split("Atoms # sphere")[1].split("Velocities")[0].strip().splitlines())
    velocities = np.loadtxt(bed.read_text().split("Velocities")[1].strip().splitlines())
    np.testing.assert_array_equal(atoms[:, 4:6], last.positions)
    np.testing.assert_array_equal(velocities[:, 1:3], last.velocities)
    assert run_dir.series()["cm_y"].iloc[0] == pytest.approx(last.positions[:, 1].mean(), abs=0.01)

    unfinished = runner.run(first.replace(run_time=8.0, restart_interval=2.0), tmp_path, engine=engine, progress=False, until=2.0)
    undumped = runner.run(first.replace(dump_interval=0.0), tmp_path, engine=engine, progress=False)
    other_pipe = runner.run(first.replace(width=10.0), tmp_path, engine=engine, progress=False)
    for start_run, why in ((unfinished, "is stopped"), (undumped, "has none"), (other_pipe, "same pipe")):
        refused = follow.replace(start_from=start_run.run_dir.params().run_id)
        with pytest.raises(ParameterError, match=f"start_from.*{why}"):
            runner.run(refused, tmp_path, engine=engine, progress=False)
        assert not RunDirectory.for_params(refused, tmp_path, engine).path.exists()      # nothing written


def test_python_engine_equals_lmp_executable(tmp_path):
    """The chunked in-process run and one `lmp -in in.lammps` integrate the identical trajectory."""
    params = SimulationParams(**SMALL, run_time=10.0)
    in_process = runner.run(params, tmp_path / "py", progress=False).run_dir.series()
    executable = runner.run(params, tmp_path / "lmp", engine="lmp", progress=False).run_dir.series()
    pd.testing.assert_frame_equal(in_process, executable, check_exact=True)


_KILLABLE_RUN = """
import sys
from lmpgran.engines.lammps.driver import LammpsExecutable
from lmpgran.lifecycle import runner
from lmpgran.lifecycle.engine import make_engine
from lmpgran.model.params import SimulationParams
runner.run(SimulationParams(**{params!r}), {root!r}, engine={engine!r}, progress=False)
"""


@pytest.mark.parametrize("engine", ["python", "reference"])
def test_killed_run_is_readable_and_resumes(tmp_path, engine):
    slower = engine == "reference"           # ~10x fewer atom-steps/s than LAMMPS at N = 90
    # ~3 s either way; killed ~50 ms after the second restart file (~0.3 s in), well before the end
    values = dict(SMALL, run_time=40.0 if slower else 400.0, restart_interval=4.0 if slower else 20.0)
    params = SimulationParams(**values)
    root = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", _KILLABLE_RUN.format(params=values, root=str(root), engine=engine)],
                            cwd=tmp_path)      # not the checkout: import the installed package
    run_dir = RunDirectory.for_params(params, root, engine)
    deadline = time.time() + 120
    while len(run_dir.restart_files()) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert len(run_dir.restart_files()) >= 2, "the run ended before it could be killed"
    # status.json still says running, but nobody holds the lock: it reads as interrupted
    assert json.loads((run_dir / "status.json").read_text())["state"] == "running"
    assert run_dir.status()["state"] == "interrupted" and not run_dir.is_complete
    partial = run_dir.series()                                    # readable from the raw file
    assert len(partial) > 0 and not (run_dir / "series.parquet").exists()      # not cached: not finished

    (latest_step, latest), (restart_step, _) = run_dir.restart_files()[:2]
    latest.write_bytes(latest.read_bytes()[:1000])          # as if killed while writing it
    resumed = runner.run(params, root, engine=engine, progress=False)
    assert (run_dir / f"{latest.name}.unreadable").exists()   # set aside, the previous one used
    assert not resumed.already_done and resumed.steps_done == params.n_steps - restart_step
    assert engine == "reference" or (run_dir / "in.resume.lammps").exists()
    series = run_dir.series()
    sample_every = params.steps(params.sample_interval)
    np.testing.assert_array_equal(series["step"], np.arange(len(series)) * sample_every)
    assert series["step"].iloc[-1] > params.n_steps - sample_every
    assert series["resets"].is_monotonic_increasing           # the reset counter survives the restart
    profile_steps = np.unique(run_dir.profile()["step"])
    np.testing.assert_array_equal(profile_steps, np.arange(len(profile_steps)) * profile_steps[1])

    straight = runner.run(params, tmp_path / "straight", engine=engine, progress=False).run_dir.series()
    before = series["step"] < restart_step
    pd.testing.assert_frame_equal(series[before], straight[straight["step"] < restart_step], check_exact=True)


def test_lammps_error_is_an_exception_with_lammps_message(tmp_path):
    lmp = lammps_env.open_lammps()
    try:
        lammps_env.command(lmp, f"plugin load {plugin.ensure_wheel_plugin()}\nunits lj\ndimension 2\n"
                                "atom_style sphere\nregion r block 0 1 0 1 -0.5 0.5\ncreate_box 1 r")
        with pytest.raises(LammpsError, match="vy must be > 0"):
            lammps_env.command(lmp, "fix drive all bottom/reset ylo 0.0 vy -1.0")
    finally:
        lmp.close()


@pytest.mark.parametrize("engine", ["python", "lmp"])
def test_failed_run_is_marked_with_the_error(tmp_path, monkeypatch, engine):
    render = deck.render_deck

    def broken_deck(params, plugin_file):
        return render(params, plugin_file).replace(deck.RUN_COMMAND, "fix broken all no/such/style\n" + deck.RUN_COMMAND)

    monkeypatch.setattr(deck, "render_deck", broken_deck)
    params = SimulationParams(**SMALL, run_time=1.0)
    with pytest.raises(LammpsError, match="no/such/style"):
        runner.run(params, tmp_path, engine=engine, progress=False)
    status = RunDirectory.for_params(params, tmp_path).status()
    assert status["state"] == "failed" and "no/such/style" in status["error"]


def test_missing_compiler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("LMPGRAN_CACHE", str(tmp_path))
    monkeypatch.setenv("CXX", "no-such-compiler-xyz")
    with pytest.raises(PluginBuildError, match="no-such-compiler-xyz"):
        plugin.ensure_wheel_plugin()


@pytest.mark.mpi
def test_bottom_reset_under_two_mpi_ranks(tmp_path, plugin_file):
    """mpirun -np 2 lmp: each rank resets its own atom; both leave with V - g dt/2 (as with one rank)."""
    from conftest import hand_bed
    g = 0.01
    params = SimulationParams(width=9.0, bed_height=1.0, gravity=g, run_time=3.0, restart_interval=3.0)
    params = params.replace(dump_interval=params.time_step)
    deck.write_deck_files(tmp_path, params, plugin_file,
                          hand_bed([[-2.5, 3.0], [2.5, 3.0]], [[0.3, -1.0], [-0.3, -1.0]]))
    cmd = [lammps_env.executable("mpirun"), "-np", "2", lammps_env.executable("lmp"), "-in", "in.lammps",
           "-screen", "none", "-nocite"]
    subprocess.run(cmd, cwd=tmp_path, check=True, timeout=300)
    log = (tmp_path / "log.lammps").read_text()
    assert "2 by 1 by 1 MPI processor grid" in log                  # one atom on each rank
    _, frames = read_text_dump(tmp_path / "dump.lammpstrj")
    for atom in range(2):
        vy = frames[:, atom, 5]
        bounce = np.flatnonzero((vy[:-1] < 0) & (vy[1:] > 0))
        assert len(bounce) == 1
        assert vy[bounce[0] + 1] == pytest.approx(2.0 - g * params.time_step / 2, abs=1e-9)
    resets = np.loadtxt(tmp_path / "series.dat")[:, 5]
    assert resets[-1] == 2                                           # summed over the two ranks


@pytest.mark.mpi
def test_two_rank_run_through_the_runner(tmp_path):
    """engine lmp, 2 ranks: same deck; early samples agree with one rank before chaos separates them."""
    params = SimulationParams(**SMALL, run_time=5.0)
    two = runner.run(params, tmp_path / "np2", engine="lmp", n_procs=2, progress=False)
    assert two.run_dir.manifest()["segments"][-1]["n_procs"] == 2
    one = runner.run(params, tmp_path / "np1", progress=False).run_dir.series()
    both = two.run_dir.series()
    assert len(both) == len(one)
    early = one["time"] <= 1.0           # ~2000 steps: summation order differs only at rounding level
    np.testing.assert_allclose(both[early][["L", "cm_y", "ke"]], one[early][["L", "cm_y", "ke"]], rtol=1e-6)


@pytest.mark.mpi
def test_the_manifest_records_the_ranks_lammps_ran_on_whatever_the_engine_was_asked(tmp_path):
    """An engine object (as ``lmpgran run --engine lmp --np 2`` makes) and a launcher whose rank count
    lmpgran cannot see: the manifest holds the count of LAMMPS' own 'Loop time ... on N procs' line."""
    params = SimulationParams(**SMALL, run_time=2.0)
    engine = make_engine("lmp", 2)
    segment = runner.run(params, tmp_path / "object", engine=engine, progress=False).run_dir.manifest()["segments"][-1]
    assert segment["n_procs"] == 2 and segment["launcher"][1:] == ["-np", "2"]
    launched = LammpsExecutable(launcher=[lammps_env.executable("mpirun"), "-np", "2"])
    segment = runner.run(params, tmp_path / "launcher", engine=launched, progress=False).run_dir.manifest()["segments"][-1]
    assert segment["n_procs"] == 2 and segment["launcher"][-2:] == ["-np", "2"]


def test_reference_engine_fills_the_same_layout(tmp_path):
    """engine reference: same files and series columns; early samples equal LAMMPS's before chaos."""
    params = SimulationParams(**SMALL, run_time=5.0, dump_interval=0.5)
    ref = runner.run(params, tmp_path, engine="reference", progress=False).run_dir
    lmp = runner.run(params, tmp_path, progress=False).run_dir
    assert ref.path.name == params.run_id + "-reference" and lmp.path.name == params.run_id
    for name in ("params.json", "bed.data", "series.dat", "dump.lammpstrj", "manifest.json"):
        assert (ref / name).exists(), name
    segment = ref.manifest()["segments"][-1]
    assert segment["engine"] == "reference"
    # the fastest disk moves at about V = 2 d/tau plus what collisions add (measured 2.15 d/tau)
    assert 2.0 * params.time_step <= segment["max_step_displacement"] <= 3.0 * params.time_step
    a, b = ref.series(), lmp.series()
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    early = a["time"] <= 0.5        # ~1000 steps; the cross-check tests measure the real horizon
    np.testing.assert_allclose(a[early][["L", "cm_y", "ke"]], b[early][["L", "cm_y", "ke"]], rtol=1e-6)
    steps_ref, frames_ref = read_text_dump(ref / "dump.lammpstrj")
    steps_lmp, frames_lmp = read_text_dump(lmp / "dump.lammpstrj")
    np.testing.assert_array_equal(steps_ref, steps_lmp)
    np.testing.assert_allclose(frames_ref[0], frames_lmp[0], atol=1e-9)      # the same bed


def test_rendered_deck_takes_var_overrides_and_a_site_built_plugin(tmp_path, capsys):
    """The deck runs unchanged under lmp; -var overrides its index variables (here the run length
    and the plugin, built the way a cluster would: lmpgran plugin build --include ...)."""
    from lmpgran import cli
    site_plugin = tmp_path / "site" / plugin.PLUGIN_FILE
    assert cli.main(["plugin", "build", "--include", str(lammps_env.lammps_include_dir()),
                     "--include", str(lammps_env.mpi_include_dir()), "--compiler", "g++",
                     "--lammps-version", lammps_env.lammps_version_string(), "-o", str(site_plugin)]) == 0
    assert str(site_plugin) in capsys.readouterr().out
    out = tmp_path / "deck"
    assert cli.main(["render", "-o", str(out), "--plugin-file", "/nowhere/bottomresetplugin.so",
                     "--bed-height", "5", "--run-time", "10"]) == 0
    subprocess.run([lammps_env.executable("lmp"), "-in", "in.lammps", "-var", "n_steps", "1007",
                    "-var", "plugin_file", str(site_plugin), "-screen", "none", "-nocite"],
                   cwd=out, check=True, timeout=120)
    log = (out / "log.lammps").read_text()
    assert "Loop time of" in log and "for 1007 steps with 45 atoms" in log


def test_a_rendered_directory_runs_as_it_is_with_its_provenance(tmp_path, capsys):
    """render -o DIR, then run DIR: its params.json decides, parameter flags are refused, the manifest says where."""
    import re
    import socket

    from lmpgran import cli
    directory = tmp_path / "mydeck"
    flags = ["--width", "6", "--bed-height", "6", "--gravity", "0.05", "--run-time", "2"]
    assert cli.main(["render", *flags, "-o", str(directory)]) == 0
    assert cli.main(["run", str(directory), "--width", "7"]) == 2
    assert "params.json decides" in capsys.readouterr().err
    assert cli.main(["run", str(directory), "--no-progress"]) == 0
    run_dir = RunDirectory(directory)
    assert run_dir.is_complete and run_dir.params() == SimulationParams(width=6, bed_height=6, gravity=0.05,
                                                                          run_time=2)
    manifest = run_dir.manifest()
    assert manifest["host"] == socket.gethostname() and manifest["libraries"]["numpy"] == np.__version__
    assert manifest["lammps_version"] and manifest["plugin_hash"]
    # a checkout (editable install) records its commit; an installed copy has none
    assert manifest["lmpgran_commit"] is None or re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", manifest["lmpgran_commit"])
