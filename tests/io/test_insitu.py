"""The in-situ files as the reference engine writes them and every reader reads them (no LAMMPS).

Numbers are fixed by construction: rows of height d counted from y = 0 (a centre at y lies in
row floor(y/d)), sums over hand-placed disks.
"""

import numpy as np
import pytest

from lmpgran.io import insitu


def test_series_rows_read_back_to_12_significant_digits(tmp_path):
    path = tmp_path / "series.dat"
    values = [(0, 0.123456789012345, 0.01, 3.0, 1.5, 0), (200, 0.2, 0.02, 3.5, 2.5, 7)]
    path.write_text(insitu.SERIES_HEADER + "".join(insitu.format_series_row(*v) for v in values))
    series = insitu.read_series(path, time_step=0.5)
    assert series["step"].tolist() == [0, 200] and series["time"].tolist() == [0.0, 100.0]
    assert series["L"].iloc[0] == pytest.approx(0.123456789012345, rel=1e-11)
    assert series["resets"].tolist() == [0, 7] and series["resets"].dtype == np.int64


def test_a_profile_sample_counts_every_disk_in_its_row(tmp_path):
    """Centres at y = 0.5, 0.9, 1.2, 3.99 with d = 1 fill rows 0 (two), 1 and 3; the mean v_y per row."""
    positions = np.array([[0.0, 0.5], [1.0, 0.9], [0.0, 1.2], [2.0, 3.99]])
    velocities = np.array([[0.0, 1.0], [0.0, 3.0], [0.0, -2.0], [0.0, 4.0]])
    path = tmp_path / "profile.dat"
    path.write_text(insitu.PROFILE_HEADER + insitu.format_profile_sample(100, positions, velocities, 1.0))
    profile = insitu.read_profile(path)
    assert profile["y"].tolist() == [0.5, 1.5, 3.5] and profile["count"].tolist() == [2, 1, 1]
    assert profile["vy"].tolist() == [2.0, -2.0, 4.0] and profile["count"].sum() == len(positions)


def test_last_sample_step_skips_a_torn_line_and_garbage(tmp_path):
    path = tmp_path / "series.dat"
    path.write_text(insitu.SERIES_HEADER + insitu.format_series_row(0, 0.1, 0.0, 1.0, 1.0, 0)
                    + insitu.format_series_row(50, 0.1, 0.0, 1.0, 1.0, 0) + "garbage\n100 0.1")
    assert insitu.last_sample_step(path) == 50
    assert insitu.last_sample_step(tmp_path / "missing.dat", default=7) == 7


def test_truncation_keeps_samples_before_the_step_and_both_headers(tmp_path):
    positions, velocities = np.array([[0.0, 0.5]]), np.array([[0.0, 1.0]])
    path = tmp_path / "profile.dat"
    path.write_text(insitu.PROFILE_HEADER + "".join(
        insitu.format_profile_sample(step, positions, velocities, 1.0) for step in (0, 10, 20)))
    insitu.truncate_text_samples(path, before_step=20)
    assert sorted(set(insitu.read_profile(path)["step"])) == [0, 10]
    assert path.read_text().startswith(insitu.PROFILE_HEADER)


#: structure.dat and solid_profile.dat as the deck's fix ave/time and fix ave/chunk write them
STRUCTURE_TEXT = ("# Time-averaged data for fix structure\n# TimeStep c_n_solid c_solid v_mean_psi6\n"
                  "0 176 176 0.0925925925926\n2012 153 150 0.201393396623\n")
SOLID_PROFILE_TEXT = ("# Chunk-averaged data for fix solid_profile and group all\n"
                      "# Timestep Number-of-chunks Total-count\n# Chunk OrigID Coord1 Ncount c_solid[5]\n"
                      "0 2 18\n  1 1 0.5 9 0.777777777778\n  2 2 1.5 9 1\n")


def test_structure_files_read_back(tmp_path):
    (tmp_path / "structure.dat").write_text(STRUCTURE_TEXT + "4024 128 127 0.3")        # torn last line
    structure = insitu.read_structure(tmp_path / "structure.dat")
    assert structure.to_dict("list") == {"step": [0, 2012], "n_solid": [176, 153], "largest_cluster": [176, 150],
                                         "mean_psi6": [0.0925925925926, 0.201393396623]}
    (tmp_path / "solid_profile.dat").write_text(SOLID_PROFILE_TEXT + "2012 1 9\n  1 1 0.5 9 0.3")   # torn sample
    profile = insitu.read_solid_profile(tmp_path / "solid_profile.dat")
    assert profile.to_dict("list") == {"step": [0, 0], "y": [0.5, 1.5], "count": [9, 9], "solid": [7, 9]}


@pytest.mark.parametrize("line, where", [("4024 128 127\n", "line 5"), ("4024 12.5 3 0.2\n", "line 5"),
                                         ("4024 3 4 0.2\n", "line 5"), ("4024 5 3 1.5\n", "line 5"),
                                         ("x 5 3 0.2\n", "line 5")])
def test_structure_reader_refuses_a_line_that_is_not_a_sample(tmp_path, line, where):
    """Too few fields, a fractional count, a cluster larger than the solid, |psi6| > 1, no step."""
    (tmp_path / "structure.dat").write_text(STRUCTURE_TEXT + line)
    with pytest.raises(ValueError, match=f"{where} of .*structure.dat is not a sample"):
        insitu.read_structure(tmp_path / "structure.dat")


def test_solid_profile_reader_refuses_garbage_and_a_mean_that_is_no_fraction(tmp_path):
    path = tmp_path / "solid_profile.dat"
    path.write_text(SOLID_PROFILE_TEXT + "  3 3 2.5 9\n")
    with pytest.raises(ValueError, match="line 7 of .*solid_profile.dat is neither a sample header"):
        insitu.read_solid_profile(path)
    path.write_text(SOLID_PROFILE_TEXT.replace("0.777777777778", "0.5"))
    with pytest.raises(ValueError, match="not a fraction k/9"):
        insitu.read_solid_profile(path)


def test_truncation_cuts_the_structure_files_back(tmp_path):
    for name, text in (("structure.dat", STRUCTURE_TEXT), ("solid_profile.dat", SOLID_PROFILE_TEXT + "2012 1 9\n"
                                                                                  "  1 1 0.5 9 1\n")):
        (tmp_path / name).write_text(text)
        insitu.truncate_text_samples(tmp_path / name, before_step=2012)
    assert insitu.read_structure(tmp_path / "structure.dat")["step"].tolist() == [0]
    assert insitu.read_solid_profile(tmp_path / "solid_profile.dat")["step"].tolist() == [0, 0]
