"""Readers of LAMMPS text dumps: the fast path, the MDAnalysis path, and the files they refuse.

Expected numbers come from construction: values rounded to the 10 significant digits the dumps
carry are written with ``append_frame`` (or by LAMMPS from a bed written with 17 digits), so a
correct reader returns them exactly; the MDAnalysis path to float32 precision.
"""

from __future__ import annotations

import tracemalloc
import warnings

import numpy as np
import pytest
from conftest import read_text_dump

from lmpgran.errors import ParameterError
from lmpgran.io import dumps
from lmpgran.io.dumps import DumpFormatError, TruncatedDumpWarning, append_frame, iter_frames, iter_frames_mdanalysis
from lmpgran.lifecycle import runner
from lmpgran.model.bed import build_bed
from lmpgran.model.params import SimulationParams

pytestmark = [pytest.mark.lammps, pytest.mark.filterwarnings("error::lmpgran.io.dumps.TruncatedDumpWarning")]

PIPE = SimulationParams(width=9, bed_height=10)
READERS = [iter_frames, iter_frames_mdanalysis]
#: float32 keeps 24 bits: ~6e-8 relative; MDAnalysis also rounds x - xlo, hence atol ~ the box size
F32_RTOL = 1e-6


def ten_digits(values: np.ndarray) -> np.ndarray:
    """``values`` as a dump holds them: rounded to 10 significant digits (%.10g)."""
    return np.array([float(f"{v:.10g}") for v in np.ravel(values)]).reshape(np.shape(values))


def known_frames(counts, seed=0):
    """(step, positions, velocities) of frames with ``counts`` atoms, exactly representable in a dump."""
    rng = np.random.default_rng(seed)
    return [(100 * i + 7, ten_digits(rng.uniform([-4.5, 0.0], [4.5, 40.0], (n, 2))),
             ten_digits(rng.normal(0.0, 2.0, (n, 2)))) for i, n in enumerate(counts)]


def write_dump(path, frames):
    for step, positions, velocities in frames:
        append_frame(path, step, positions, velocities, PIPE)
    return path


def assert_same_as_written(frame, step, positions, velocities):
    n = len(positions)
    assert frame.step == step
    np.testing.assert_array_equal(frame.ids, np.arange(1, n + 1))
    assert frame.positions.dtype == frame.velocities.dtype == np.float64
    np.testing.assert_array_equal(frame.positions, positions)
    np.testing.assert_array_equal(frame.velocities, velocities)
    np.testing.assert_array_equal(frame.box, [[-4.5, 4.5], [0.0, positions[:, 1].max() + PIPE.diameter]])


def assert_float32_close(frame32, frame64):
    """The MDAnalysis frame equals the exact one to float32 precision (positions: box-size atol)."""
    assert frame32.step == frame64.step
    np.testing.assert_array_equal(frame32.ids, frame64.ids)
    np.testing.assert_array_equal(frame32.box, frame64.box)
    size = np.abs(frame64.box).max()
    np.testing.assert_allclose(frame32.positions, frame64.positions, rtol=F32_RTOL, atol=F32_RTOL * size)
    np.testing.assert_allclose(frame32.velocities, frame64.velocities, rtol=F32_RTOL, atol=1e-12)
    assert frame32.positions.dtype == frame32.velocities.dtype == np.float64


def assert_same_frame(a, b):
    assert a.step == b.step
    for name in ("ids", "positions", "velocities", "box"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def lines_of(path):
    return path.read_bytes().decode().splitlines(keepends=True)


# ----- a real LAMMPS dump -----------------------------------------------------
LAMMPS_RUN = SimulationParams(width=9, bed_height=10, gravity=0.004, run_time=5, dump_interval=0.5,
                              sample_interval=0.5)


@pytest.fixture(scope="module")
def lammps_dump(tmp_path_factory):
    result = runner.run(LAMMPS_RUN, tmp_path_factory.mktemp("runs"), progress=False)
    return result.run_dir.path / "dump.lammpstrj"


def test_fast_reader_returns_a_lammps_dump_as_written(lammps_dump):
    frames = list(iter_frames(lammps_dump))
    every = LAMMPS_RUN.steps(LAMMPS_RUN.dump_interval)
    assert [f.step for f in frames] == list(range(0, LAMMPS_RUN.n_steps + 1, every))
    steps, table = read_text_dump(lammps_dump)           # np.loadtxt of the same text
    for frame, step, rows in zip(frames, steps, table, strict=True):
        assert frame.step == step
        np.testing.assert_array_equal(frame.ids, rows[:, 0])
        np.testing.assert_array_equal(frame.positions, rows[:, 1:3])
        np.testing.assert_array_equal(frame.velocities, rows[:, 4:6])
        assert frame.box[0].tolist() == [-4.5, 4.5] and frame.box[1, 0] == 0.0
    bed = build_bed(LAMMPS_RUN)                        # the data file holds it to 17 digits
    np.testing.assert_array_equal(frames[0].positions, ten_digits(bed.positions))
    np.testing.assert_array_equal(frames[0].velocities, ten_digits(bed.velocities))


def test_mdanalysis_reader_matches_the_fast_one_on_a_lammps_dump(lammps_dump):
    exact, mda = list(iter_frames(lammps_dump)), list(iter_frames_mdanalysis(lammps_dump))
    assert len(mda) == len(exact) > 1
    for frame32, frame64 in zip(mda, exact):
        assert_float32_close(frame32, frame64)
    assert any(not np.array_equal(a.velocities, b.velocities) for a, b in zip(mda, exact))   # float32 indeed


def test_mdanalysis_reads_a_lammps_dump_without_a_warning(lammps_dump):
    """The deck's dump has type and mass: MDAnalysis guesses nothing (dt given: it has no time step)."""
    MDAnalysis = pytest.importorskip("MDAnalysis")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        universe = MDAnalysis.Universe(str(lammps_dump), format="LAMMPSDUMP", dt=LAMMPS_RUN.dump_interval)
        steps = [ts.data["step"] for ts in universe.trajectory]
    assert steps == [f.step for f in iter_frames(lammps_dump)]
    assert set(universe.atoms.types) == {"1"}
    np.testing.assert_array_equal(universe.atoms.masses, 1.0)         # the deck sets every mass to 1 m


@pytest.mark.parametrize("where", ["mid atom line", "last line cut short", "header after the step", "first line"])
@pytest.mark.parametrize("reader", READERS)
def test_truncated_last_frame_is_skipped_with_a_warning(lammps_dump, tmp_path, reader, where):
    data = lammps_dump.read_bytes()
    last = data.rindex(b"ITEM: TIMESTEP")
    cut = {"mid atom line": (last + len(data)) // 2 + 7, "last line cut short": len(data) - 3,
           "header after the step": last + data[last:].index(b"ITEM: NUMBER") + 4, "first line": last + 5}[where]
    cut_file = tmp_path / "cut.lammpstrj"
    cut_file.write_bytes(data[:cut])
    complete = list(iter_frames(lammps_dump))
    with pytest.warns(TruncatedDumpWarning) as record:
        frames = list(reader(cut_file))
    message = str(record[0].message)
    assert str(cut_file) in message
    assert (f"step {complete[-1].step}" if where != "first line" else "step unknown") in message
    assert len(frames) == len(complete) - 1
    for frame, whole in zip(frames, complete):
        (assert_float32_close if reader is iter_frames_mdanalysis else assert_same_frame)(frame, whole)


@pytest.mark.parametrize("where", ["whole", "mid atom line", "header after the step"])
def test_the_last_whole_frame_is_cut_out_byte_for_byte(lammps_dump, tmp_path, where):
    """last_frame_text of a LAMMPS dump is its text from the last whole frame's ITEM: TIMESTEP to its end,
    byte for byte; with a frame cut short after it, that frame is left out and the one before it is given."""
    data = lammps_dump.read_bytes()
    last = data.rindex(b"ITEM: TIMESTEP")
    path = tmp_path / "dump.lammpstrj"
    if where == "whole":
        path.write_bytes(data)
        expected = data[last:]
    else:
        before = data.rindex(b"ITEM: TIMESTEP", 0, last)
        cut = (last + len(data)) // 2 + 7 if where == "mid atom line" else last + data[last:].index(b"ITEM: NUMBER") + 4
        path.write_bytes(data[:cut])
        expected = data[before:last]
    assert dumps.last_frame_text(path) == expected
    (tmp_path / "empty.lammpstrj").write_bytes(b"")
    assert dumps.last_frame_text(tmp_path / "empty.lammpstrj") == b""


@pytest.mark.parametrize("where", ["whole", "mid atom line"])
def test_the_last_frame_read_from_the_tail_is_the_streamed_ones_last(lammps_dump, tmp_path, where):
    """last_frame gives the frame iter_frames ends with, value for value (both parse the same text); a
    frame cut short after it is left out, and a dump without frames gives None."""
    data = lammps_dump.read_bytes()
    last = data.rindex(b"ITEM: TIMESTEP")
    path = tmp_path / "dump.lammpstrj"
    path.write_bytes(data if where == "whole" else data[:(last + len(data)) // 2 + 7])
    streamed = list(iter_frames(lammps_dump))
    assert len(streamed) >= 2
    assert_same_frame(dumps.last_frame(path), streamed[-1 if where == "whole" else -2])
    (tmp_path / "empty.lammpstrj").write_bytes(b"")
    assert dumps.last_frame(tmp_path / "empty.lammpstrj") is None


# ----- dumps written with append_frame ----------------------------------------
def test_both_readers_return_the_values_written(tmp_path):
    frames = known_frames([6, 6, 6])
    path = write_dump(tmp_path / "dump.lammpstrj", frames)
    read = list(iter_frames(path))
    for frame, written in zip(read, frames, strict=True):
        assert_same_as_written(frame, *written)
    for frame32, frame64 in zip(iter_frames_mdanalysis(path), read, strict=True):
        assert_float32_close(frame32, frame64)


def test_mdanalysis_origin_shift_is_undone_on_both_axes(tmp_path):
    frames = known_frames([5, 5])
    path = write_dump(tmp_path / "dump.lammpstrj", frames)
    path.write_text(path.read_text().replace("\n0.0 ", "\n-1.5 "))     # ylo = -1.5 instead of 0
    exact = list(iter_frames(path))
    assert [f.box[1, 0] for f in exact] == [-1.5, -1.5]
    for frame, (_, positions, _) in zip(exact, frames):
        np.testing.assert_array_equal(frame.positions, positions)
    for frame32, frame64 in zip(iter_frames_mdanalysis(path), exact, strict=True):
        assert_float32_close(frame32, frame64)


@pytest.mark.parametrize("counts", [[5, 7, 4], [5, 5, 3]])
def test_changing_atom_count_read_fast_refused_by_mdanalysis(tmp_path, counts):
    frames = known_frames(counts)
    path = write_dump(tmp_path / "dump.lammpstrj", frames)
    read = list(iter_frames(path))
    assert [f.n_atoms for f in read] == counts
    for frame, written in zip(read, frames, strict=True):
        assert_same_as_written(frame, *written)
    with pytest.raises(DumpFormatError, match=r"changes from 5 .* to \d .*iter_frames") as info:
        list(iter_frames_mdanalysis(path))
    assert str(path) in str(info.value)


@pytest.mark.parametrize("reader", READERS)
def test_unsorted_ids_are_sorted(tmp_path, reader):
    frames = known_frames([8, 8])
    path = write_dump(tmp_path / "dump.lammpstrj", frames)
    lines = lines_of(path)
    atoms = slice(17 + 9, 17 + 9 + 8)                  # the second frame's atom lines
    lines[atoms] = np.random.default_rng(3).permutation(lines[atoms]).tolist()
    path.write_text("".join(lines))
    for frame, (step, positions, velocities) in zip(reader(path), frames, strict=True):
        np.testing.assert_array_equal(frame.ids, np.arange(1, 9))
        tolerance = {} if reader is iter_frames else dict(rtol=F32_RTOL, atol=F32_RTOL * 40)
        np.testing.assert_allclose(frame.positions, positions, **tolerance)
        np.testing.assert_allclose(frame.velocities, velocities, **tolerance)


def test_columns_are_located_by_the_atoms_header(tmp_path):
    path = tmp_path / "dump.lammpstrj"
    path.write_text("ITEM: TIMESTEP\n42\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff fm pp\n"
                    "-4.5 4.5\n0 12.25\n-0.5 0.5\nITEM: ATOMS vy type id y x vx\n"
                    "0.5 1 2 3.25 -1.125 7\n-2 1 1 0.5 4 0.0625\n")
    frame, = iter_frames(path)
    assert frame.step == 42
    np.testing.assert_array_equal(frame.ids, [1, 2])
    np.testing.assert_array_equal(frame.positions, [[4, 0.5], [-1.125, 3.25]])
    np.testing.assert_array_equal(frame.velocities, [[0.0625, -2], [7, 0.5]])
    np.testing.assert_array_equal(frame.box, [[-4.5, 4.5], [0, 12.25]])
    with pytest.raises(DumpFormatError, match="line 9: the MDAnalysis reader needs columns .* missing z vz"):
        list(iter_frames_mdanalysis(path))
    frames = known_frames([3])                         # a frame with the deck's columns first
    mixed = write_dump(tmp_path / "mixed.lammpstrj", frames)
    mixed.write_text(mixed.read_text() + path.read_text())
    first, second = iter_frames(mixed)
    assert_same_as_written(first, *frames[0])
    assert_same_frame(second, frame)


@pytest.mark.parametrize("start, stop, step", [(0, None, 1), (3, None, 1), (0, 4, 1), (1, 8, 3), (0, None, 4),
                                               (12, None, 1), (2, 2, 1)])
@pytest.mark.parametrize("reader", READERS)
def test_start_stop_step_select_frames_as_range(tmp_path, reader, start, stop, step):
    frames = known_frames([3] * 10)
    path = write_dump(tmp_path / "dump.lammpstrj", frames)
    steps = [s for s, _, _ in frames][start:stop:step]
    assert [f.step for f in reader(path, start, stop, step)] == steps


@pytest.mark.parametrize("bad", [dict(start=-1), dict(step=0), dict(stop=1.5), dict(start=None)])
@pytest.mark.parametrize("reader", READERS)
def test_bad_slice_is_refused(tmp_path, reader, bad):
    path = write_dump(tmp_path / "dump.lammpstrj", known_frames([2]))
    with pytest.raises(ParameterError, match=next(iter(bad))):
        list(reader(path, **bad))


@pytest.mark.parametrize("reader", READERS)
def test_empty_file_has_no_frames(tmp_path, reader):
    path = tmp_path / "dump.lammpstrj"
    path.write_text("")
    assert list(reader(path)) == []


# ----- refused files ----------------------------------------------------------
def edited(tmp_path, line_number, text):
    """A two-frame dump of 6 atoms with line ``line_number`` (from 1) replaced by ``text``."""
    path = write_dump(tmp_path / "dump.lammpstrj", known_frames([6, 6]))
    lines = lines_of(path)
    lines[line_number - 1] = text
    path.write_text("".join(lines))
    return path


@pytest.mark.parametrize("line, text, message", [
    (1, "hello\n", r"line 1: expected 'ITEM: TIMESTEP' \(a LAMMPS text dump\), got 'hello'"),
    (2, "abc\n", "line 2: expected the time step"),
    (9, "ITEM: ATOMS id x y z\n", "line 9: expected columns id x y vx vy in any order"),
    (5, "ITEM: BOX BOUNDS xy xz yz ff fm pp\n", "line 5: expected an orthogonal box"),
    (7, "0.0\n", "line 7: expected 'lo hi' of the box"),
    (15, "", "line 1: the frame at step 7 declares 6 atoms but has 5 atom lines"),
])
@pytest.mark.parametrize("reader", READERS)
def test_header_errors_name_file_line_and_expectation(tmp_path, reader, line, text, message):
    path = edited(tmp_path, line, text)
    with pytest.raises(DumpFormatError, match=message) as info:
        list(reader(path))
    assert str(path) in str(info.value)


@pytest.mark.parametrize("line, text, message", [
    (12, "3 1 1 0.5 abc 0 1 2 0\n",
     r"line 12: expected 9 numbers \(id type mass x y z vx vy vz\), got '3 1 1 0.5 abc 0 1 2 0'"),
    (13, "4 1 1 0.5 1.5 0 1 2\n", "line 13: expected 9 numbers"),
    (14, "2 1 1 0.5 1.5 0 1 2 0\n", "atom id 2 appears more than once in the frame at step 7"),
    (15, "6 1 1 1 2 0 3 4 0\n6 1 1 1 2 0 3 4 0\n", "line 16: expected 'ITEM: TIMESTEP' .* after the 6 atom lines"),
])
def test_atom_line_errors_name_file_and_line(tmp_path, line, text, message):
    path = edited(tmp_path, line, text)
    with pytest.raises(DumpFormatError, match=message) as info:
        list(iter_frames(path))
    assert str(path) in str(info.value)


# ----- memory -----------------------------------------------------------------
def test_fast_reader_memory_is_one_frame_not_the_file(tmp_path):
    one = write_dump(tmp_path / "one.lammpstrj", known_frames([2000]))
    frame_bytes = one.stat().st_size
    path = tmp_path / "many.lammpstrj"
    text = one.read_bytes()
    with open(path, "wb") as fh:
        for _ in range(400):
            fh.write(text)
    bound = 3 * dumps.READ_CHUNK_BYTES + 10 * frame_bytes
    assert path.stat().st_size > 10 * bound
    tracemalloc.start()
    try:
        n = sum(1 for _ in iter_frames(path))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert n == 400
    assert peak < bound, f"peak {peak / 1e6:.1f} MB over a {path.stat().st_size / 1e6:.0f} MB file"

