"""In-situ tables that a run cannot have written (issue #23): `lmpgran analyze` refuses each in one
line naming the file and what is wrong, exit 2, and leaves no analysis behind; a Parquet cache that
no longer matches its raw file is not believed.

One complete run of 18 disks for 40 tau with in-situ structure (N = 18, samples every 0.1 tau,
structure every 1 tau, 1000 steps a structure sample), copied for each case and edited.
"""

import json
import shutil

import pandas as pd
import pytest

from lmpgran import cli
from lmpgran.io import insitu, tables
from lmpgran.lifecycle import runner
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS

ERROR_EXIT = 2


@pytest.fixture(scope="module")
def complete_run(tmp_path_factory):
    params = SimulationParams(width=3.0, bed_height=6.0, k=500.0, gravity=0.05, run_time=40.0, sample_interval=0.1,
                              structure_interval=1.0)
    return runner.run(params, tmp_path_factory.mktemp("runs"), progress=False).run_dir.path


def set_fields(path, number, **fields):
    """Set fields (by position, ``f1=...`` the second) of line ``number`` (from 1) of ``path``."""
    lines = path.read_text().split("\n")
    words = lines[number - 1].split()
    for key, value in fields.items():
        words[int(key[1:])] = value
    lines[number - 1] = (" " if lines[number - 1].startswith(" ") else "") + " ".join(words)
    path.write_text("\n".join(lines))


def swap_lines(path, first):
    """Swap lines ``first`` and ``first + 1`` (from 1) of ``path``."""
    lines = path.read_text().split("\n")
    lines[first - 1], lines[first] = lines[first], lines[first - 1]
    path.write_text("\n".join(lines))


def cut_in_half(path):
    lines = path.read_text().split("\n")
    path.write_text("\n".join(lines[: len(lines) // 2]) + "\n")


# (id, edit of the run directory, what the one line must say)
CASES = [
    ("n-solid-above-the-disks", lambda d: set_fields(d / "structure.dat", 4, f1="99", f2="99"),
     "structure.dat: n_solid = 99 in a sample, outside 0-18 (the run's disks)"),
    ("structure-cut-in-half", lambda d: cut_in_half(d / "structure.dat"),
     "structure.dat: a last sample at step"),
    ("structure-out-of-order", lambda d: swap_lines(d / "structure.dat", 5),
     "structure.dat: samples out of order (step 1000 after step 1500)"),
    ("series-out-of-order", lambda d: swap_lines(d / "series.dat", 6),
     "series.dat: samples out of order"),
    ("series-cut-in-half", lambda d: cut_in_half(d / "series.dat"),
     "series.dat: a last sample at step"),
    ("solid-row-far-above", lambda d: set_fields(d / "solid_profile.dat", 5, f2="1e15"),
     "solid_profile.dat: a row at y = 1000000000000000.0, outside the profile's"),
    ("solid-row-at-nan", lambda d: set_fields(d / "solid_profile.dat", 5, f2="nan"),
     "solid_profile.dat: a row at y = nan, outside the profile's"),
    ("solid-row-count-above-the-disks", lambda d: set_fields(d / "solid_profile.dat", 5, f3="90", f4="0"),
     "solid_profile.dat: count = 90 in a sample, outside 0-18"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_a_table_the_run_cannot_have_written_is_refused_in_one_line(case, complete_run, tmp_path, capsys):
    name, edit, expected = case
    run = tmp_path / "run"
    shutil.copytree(complete_run, run)
    edit(run)
    assert cli.main(["analyze", str(run)]) == ERROR_EXIT
    (line,) = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("lmpgran: note:")]
    assert line.startswith("lmpgran: error: ") and expected in line, line
    assert "which the run cannot have written" in line and "damaged" in line
    assert not (run / "analysis").exists()


def test_a_parquet_cache_that_no_longer_matches_its_raw_file_is_not_believed(complete_run, tmp_path):
    """A series.parquet rewritten with L doubled, with its units (as lmpgran writes tables) but not
    the raw file's size and mtime that lmpgran records in its caches, is read from series.dat again:
    the same mean L as before (a cache newer than its raw file with units was believed)."""
    run = tmp_path / "run"
    shutil.copytree(complete_run, run)

    def mean_L() -> float:
        assert cli.main(["analyze", str(run)]) == 0
        (summary,) = run.glob("analysis/*/summary.json")
        value = json.loads(summary.read_text())["mean_L"]
        shutil.rmtree(run / "analysis")
        return value

    first = mean_L()
    cached = pd.read_parquet(run / "series.parquet")
    cached["L_net"] *= 2.0
    tables.write_parquet(cached, run / "series.parquet", insitu.UNITS["series"])
    assert mean_L() == first
