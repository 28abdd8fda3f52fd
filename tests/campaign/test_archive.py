"""Packing a study directory without its bulk and unpacking it where the study goes on, on made-up run
directories (what each kind of run keeps is fixed by the module's rules), and the refusals.  That a
packed reproduction replays without running anything is tested on the smoke preset in
tests/paper/test_reproduce.py."""

import json
import os
import tarfile

import numpy as np
import pytest

from lmpgran import cli
from lmpgran.analysis import run_analysis
from lmpgran.campaign import archive
from lmpgran.errors import InputFileError, ParameterError, RunDirectoryError
from lmpgran.io import dumps
from lmpgran.lifecycle.rundir import PACKED_FILE
from lmpgran.model.params import SimulationParams

PARAMS = SimulationParams(width=9.0, bed_height=15.0, gravity=1e-3)


def _run(root, name, state, dump_frames=0, analysed=False, restart=True):
    run = root / "runs" / name
    run.mkdir(parents=True)
    (run / "params.json").write_text("{}")
    (run / "status.json").write_text(json.dumps({"state": state, "step": 100}))
    (run / "manifest.json").write_text("{}")
    (run / "series.dat").write_text("0 1 2 3 4 5\n")
    (run / "series.parquet").write_bytes(b"cache")
    (run / "log.lammps").write_text("log\n")
    if restart:
        (run / "restart.100.bin").write_bytes(b"restart")
    for i in range(dump_frames):
        x = np.full((3, 2), float(i))
        dumps.append_frame(run / "dump.lammpstrj", 10 * i, x, x, PARAMS)
    if dump_frames:
        (run / "profile.dat").write_text("profile\n")
    if analysed:
        (run / "analysis" / "k").mkdir(parents=True)
        (run / "analysis" / "k" / "summary.json").write_text("{}")
    return run


@pytest.fixture
def study(tmp_path):
    root = tmp_path / "study"
    root.mkdir()
    (root / "results.csv").write_text("a,b\n")
    (root / "preset.lock").write_text("")
    _run(root, "analysed", "complete", dump_frames=3, analysed=True)
    _run(root, "probe", "complete")
    _run(root, "unanalysed", "complete", dump_frames=3)
    _run(root, "stopped", "stopped", dump_frames=2)
    _run(root, "stopped_probe", "stopped")
    return root


def _members(path):
    with tarfile.open(path, "r:xz") as tar:
        return {m.name: m for m in tar.getmembers()}


def test_an_analysed_run_is_thinned_and_the_rest_kept_whole_to_resume(study, tmp_path):
    """Complete or stopped, and analysed or a probe without dump or profile: params, status, manifest,
    series, analyses, the dump's last frame and a packed marker listing the rest.  Not analysed but
    holding a dump or profile: everything but the Parquet caches (a stopped one resumes from its
    restart).  Locks never go in, and the packed directory itself gains no marker."""
    packed = archive.pack(study, tmp_path / "a.tar.xz")
    names = set(_members(packed.archive))
    thinned = {"params.json", "status.json", "manifest.json", "series.dat", PACKED_FILE}
    assert {n.removeprefix("runs/analysed/") for n in names if n.startswith("runs/analysed/")} == \
        thinned | {"dump.lammpstrj", "analysis/k/summary.json"}
    for name in ("probe", "stopped_probe"):
        assert {n.removeprefix(f"runs/{name}/") for n in names if n.startswith(f"runs/{name}/")} == thinned
    whole = {"params.json", "status.json", "manifest.json", "series.dat", "log.lammps", "restart.100.bin",
             "dump.lammpstrj", "profile.dat"}
    for name in ("unanalysed", "stopped"):
        assert {n.removeprefix(f"runs/{name}/") for n in names if n.startswith(f"runs/{name}/")} == whole
    assert "results.csv" in names and not any(n.endswith(".lock") for n in names)
    assert (packed.thinned, packed.whole, packed.running) == (3, 2, 0)
    assert not list(study.rglob(PACKED_FILE))

    into = tmp_path / "into"
    assert archive.unpack([packed.archive], into) == len(names)
    frames = list(dumps.iter_frames(into / "runs/analysed/dump.lammpstrj"))
    assert [f.step for f in frames] == [20] and np.all(frames[0].positions == 2.0)     # the last of 3 frames
    assert json.loads((into / "runs/analysed" / PACKED_FILE).read_text()) == \
        {"dump": "last frame only", "dropped": ["log.lammps", "profile.dat", "restart.100.bin"]}
    for name in ("runs/analysed/series.dat", "runs/analysed/analysis/k/summary.json", "runs/stopped/restart.100.bin"):
        assert os.stat(into / name).st_mtime == pytest.approx(os.stat(study / name).st_mtime, abs=1e-6)
    assert (into / "runs/stopped/profile.dat").read_text() == "profile\n"


def test_a_later_pack_after_an_earlier_one_holds_only_what_changed(study, tmp_path):
    first = archive.pack(study, tmp_path / "1.tar.xz")
    (study / "results.csv").write_text("a,b\n1,2\n")
    _run(study, "new", "complete", analysed=True)
    second = archive.pack(study, tmp_path / "2.tar.xz", after=[first.archive])
    assert set(_members(second.archive)) == {"results.csv"} | {f"runs/new/{n}" for n in (
        "params.json", "status.json", "manifest.json", "series.dat", "analysis/k/summary.json", PACKED_FILE)}
    into = tmp_path / "into"
    archive.unpack([first.archive, second.archive], into)
    assert (into / "results.csv").read_text() == "a,b\n1,2\n" and (into / "runs/analysed/series.dat").exists()


def test_a_packed_run_is_not_analysed_afresh(study, tmp_path):
    """Its dump is one frame and its profile gone: a new analysis would measure them, so it is refused."""
    into = tmp_path / "into"
    archive.unpack([archive.pack(study, tmp_path / "a.tar.xz").archive], into)
    with pytest.raises(RunDirectoryError, match="packed"):
        run_analysis.analyze_run(into / "runs/analysed")


def test_bad_packs_and_unpacks_are_refused_writing_nothing(study, tmp_path):
    existing = tmp_path / "there.tar.xz"
    existing.write_bytes(b"x")
    with pytest.raises(ParameterError, match="archive"):
        archive.pack(study, existing)
    with pytest.raises(ParameterError, match="outside"):
        archive.pack(study, study / "inside.tar.xz")
    with pytest.raises(ParameterError, match="root"):
        archive.pack(tmp_path / "nowhere", tmp_path / "b.tar.xz")
    with pytest.raises(InputFileError, match="earlier archive"):
        archive.pack(study, tmp_path / "c.tar.xz", after=[existing])
    assert not (tmp_path / "b.tar.xz").exists() and not (tmp_path / "c.tar.xz").exists()
    assert not list(tmp_path.glob(".*.tmp"))

    evil = tmp_path / "evil.tar.xz"
    with tarfile.open(evil, "w:xz") as tar:
        info = tarfile.TarInfo("../escaped.txt")
        info.size = 2
        tar.addfile(info, __import__("io").BytesIO(b"hi"))
    with pytest.raises(InputFileError, match="cannot be unpacked"):
        archive.unpack([evil], tmp_path / "into")
    assert not (tmp_path / "escaped.txt").exists()
    with pytest.raises(ParameterError, match="archive"):
        archive.unpack([tmp_path / "missing.tar.xz"], tmp_path / "into")


def test_the_commands_pack_and_unpack_say_what_they_did(study, tmp_path, capsys):
    assert cli.main(["pack", str(study), str(tmp_path / "a.tar.xz")]) == 0
    assert "runs: 3 thinned, 2 whole, 0 running" in capsys.readouterr().out
    assert cli.main(["unpack", str(tmp_path / "a.tar.xz"), "--into", str(tmp_path / "into")]) == 0
    assert "files unpacked" in capsys.readouterr().out
    assert cli.main(["pack", str(study), str(tmp_path / "a.tar.xz")]) == 2
    assert "archive" in capsys.readouterr().err


def test_a_run_marked_packed_that_goes_whole_keeps_its_mark(tmp_path):
    """A probe whose outputs its stage dropped (marked packed) and that was interrupted since goes whole,
    its mark with it, so that where it is unpacked it still runs again from its start."""
    root = tmp_path / "study"
    run = _run(root, "probe", "interrupted", dump_frames=2)
    (run / PACKED_FILE).write_text('{"dropped": ["profile.dat"]}')
    packed = archive.pack(root, tmp_path / "a.tar.xz")
    assert f"runs/probe/{PACKED_FILE}" in _members(packed.archive) and packed.whole == 1
