"""The lmpgran command end to end: crosscheck, series.png on request, and a rerun that writes nothing."""

from pathlib import Path

import pytest

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin


def test_crosscheck_command_writes_its_report(tmp_path, capsys):
    from lmpgran import cli
    code = cli.main(["crosscheck", "--width", "9", "--bed-height", "10", "--gravity", "0.5", "--configs", "2",
                     "--steps", "1000", "--seeds", "0", "--output", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "forces (2 configurations" in out and "trajectories (90 disks" in out
    report = next(tmp_path.glob("*/crosscheck.json"))
    assert '"passed": true' in report.read_text()


def test_series_png_is_drawn_on_request_and_a_no_op_rerun_writes_nothing(tmp_path, capsys):
    """A run draws series.png only with --plot (on a complete run too, once), and running a complete run
    again changes no file of its directory (series.png included)."""
    from lmpgran import cli
    flags = ["--width", "6", "--bed-height", "6", "--gravity", "0.05", "--run-time", "2", "--no-progress",
             "--runs-root", str(tmp_path)]
    assert cli.main(["run", *flags]) == 0
    (run_dir,) = tmp_path.iterdir()
    assert not (run_dir / "series.png").exists() and "(plot:" not in capsys.readouterr().out
    assert cli.main(["run", "--plot", *flags]) == 0
    assert (run_dir / "series.png").read_bytes()[:4] == b"\x89PNG"
    assert f"(plot: {run_dir / 'series.png'})" in capsys.readouterr().out
    before = {p: p.stat().st_mtime_ns for p in run_dir.rglob("*")}
    for plot in ([], ["--plot"]):
        assert cli.main(["run", *plot, *flags]) == 0
        assert "already complete" in capsys.readouterr().out
        assert {p: p.stat().st_mtime_ns for p in run_dir.rglob("*")} == before


def test_transition_command_measures_calibrated_points_and_writes_its_bracket(tmp_path, capsys):
    """Two etas of a small narrow pipe (a = 5 d, b = 10 d), short runs and probes: both calibrated,
    measured, written.

    No flat region is expected at either (a 5 d pipe of 10 rows at CM = 2b showed none up to eta = 16
    in a trial run), so the bracket stays open and the command exits 1.
    """
    import json
    import math

    from lmpgran import cli
    from lmpgran.lifecycle.rundir import RunDirectory
    from lmpgran.model import contact
    argv = ["transition", "--bed-height", "10", "--width", "5", "--gravity", "0.01", "--eta-low", "1",
            "--eta-high", "4", "--transient-time", "100", "--average-time", "200", "--max-points", "2",
            "--cm-ratio", "2", "--probe-times", "100", "200", "--root", str(tmp_path)]
    assert cli.main(argv) == 1
    out = capsys.readouterr().out
    assert out.count("no flat region") == 2 and "bracket wider than --rel-tolerance" in out
    result = json.loads((tmp_path / "b10-k8000-a5-cm20-t200-probes100+200" / "transition.json").read_text())
    assert [p["eta"] for p in result["points"]] == [1.0, 4.0] and result["eta_bracket"][1] == math.inf
    for p in result["points"]:
        assert 0.0 <= p["solid_fraction"] <= 1.0 and p["h"] < 1.0 and not p["flat"]
        # the CM of the averaged window, recomputed from the run's own series.dat
        series = RunDirectory(tmp_path / "runs" / p["run_id"]).series()
        window = series[series["time"] >= p["window_start"]]
        assert p["run_cm"] == pytest.approx(window["cm_y"].mean(), rel=1e-9)
        assert p["cm_on_target"] == (abs(p["run_cm"] - 20.0) <= 0.05 * 20.0)
        # e'b' with e' measured in LAMMPS: within 1 % of the closed form (docs/model.md §2)
        assert p["eb"] == pytest.approx((1 - contact.restitution(8000.0, p["eta"])) * 10, rel=0.01)


def test_run_until_stops_the_run_and_a_plain_rerun_continues_it(tmp_path, capsys):
    from lmpgran import cli
    from lmpgran.lifecycle.rundir import RunDirectory
    flags = ["--width", "6", "--bed-height", "6", "--gravity", "0.05", "--run-time", "4", "--restart-interval", "1",
             "--no-progress", "--runs-root", str(tmp_path)]
    assert cli.main(["run", *flags, "--until", "2"]) == 0
    (path,) = tmp_path.iterdir()
    run_dir = RunDirectory(path)
    params, stopped = run_dir.params(), run_dir.status()["step"]
    out = capsys.readouterr().out
    assert "stopped at step" in out and run_dir.status()["state"] == "stopped"
    # the plan comes first: disks, the steps this invocation will run, their atom-steps
    assert out.startswith(f"plan: run {path.name}: {params.n_disks} disks, steps 0..{stopped} of {params.n_steps} "
                          f"(4 tau): ~{params.n_disks * stopped:.3g} atom-steps")
    assert cli.main(["run", *flags]) == 0
    assert run_dir.is_complete and len(run_dir.manifest()["segments"]) == 2
    assert capsys.readouterr().out.startswith(f"plan: run {path.name}: {params.n_disks} disks, steps "
                                              f"{stopped}..{params.n_steps} of {params.n_steps}")
    assert cli.main(["run", *flags]) == 0 and "plan:" not in capsys.readouterr().out    # nothing left to run
    assert cli.main(["run", *flags, "--until", "-1"]) == 2
    assert "until" in capsys.readouterr().err


def test_boundary_plan_prints_the_cost_and_a_bad_study_file_is_refused(tmp_path, capsys):
    from lmpgran import cli
    study = Path(__file__).resolve().parents[1] / "examples" / "boundary-paper.toml"
    assert cli.main(["boundary", str(study), "--plan", "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert '"estimated_atom_steps"' in out and "h on 2 cores" in out
    assert (tmp_path / "paper" / "plan.json").exists() and not (tmp_path / "paper" / "runs").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nlines = [[30.0, 1.0]]\nper_round = 0\n')
    assert cli.main(["boundary", str(bad), "--root", str(tmp_path)]) == 2
    assert "per_round" in capsys.readouterr().err and not (tmp_path / "bad").exists()
