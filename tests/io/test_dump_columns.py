"""The dump's columns: the deck and the reference engine's writer write the same ones, MDAnalysis reads
them without a warning, and dumps written before ``type`` and ``mass`` existed still read.

Expected values come from construction: frames written with ``append_frame`` at values that are
exact in 10 significant digits, and the same frames with the type and mass columns cut out.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from lmpgran.engines.lammps import deck
from lmpgran.io.dumps import DUMP_COLUMNS, append_frame, iter_frames, iter_frames_mdanalysis
from lmpgran.model.params import SimulationParams

PIPE = SimulationParams(width=9, bed_height=10, dump_interval=1.0)
READERS = [iter_frames, iter_frames_mdanalysis]
#: float32 keeps 24 bits: ~6e-8 relative (as tests/io/test_dumps.py)
F32_RTOL = 1e-6


def _frames(n_frames=3, n_atoms=6, seed=0):
    rng = np.random.default_rng(seed)
    return [(50 * i, np.round(rng.uniform([-4.5, 0.0], [4.5, 20.0], (n_atoms, 2)), 6),
             np.round(rng.normal(0.0, 1.0, (n_atoms, 2)), 6)) for i in range(n_frames)]


def _write(path, frames):
    for step, positions, velocities in frames:
        append_frame(path, step, positions, velocities, PIPE)
    return path


def _without_type_and_mass(text: str) -> str:
    """A dump of this version as the deck wrote it before the type and mass columns (id x y z vx vy vz)."""
    out = []
    for line in text.splitlines(keepends=True):
        if line.startswith("ITEM: ATOMS"):
            line = line.replace(" type mass", "")
        elif len(fields := line.split()) == len(DUMP_COLUMNS):
            line = " ".join(fields[:1] + fields[3:]) + "\n"
        out.append(line)
    return "".join(out)


def test_the_deck_and_the_reference_writer_write_the_same_columns(tmp_path):
    dump_line, = [line for line in deck.render_deck(PIPE, "/opt/x.so").splitlines() if line.startswith("dump ")]
    assert tuple(dump_line.split()[6:]) == DUMP_COLUMNS          # dump ID group style N file columns...
    path = _write(tmp_path / "dump.lammpstrj", _frames(1, 3))
    header, = [line for line in path.read_text().splitlines() if line.startswith("ITEM: ATOMS")]
    assert tuple(header.split()[2:]) == DUMP_COLUMNS
    atom = path.read_text().splitlines()[9].split()
    assert atom[1:3] == ["1", "1"]                             # type 1, mass 1 m


def test_mdanalysis_reads_a_new_dump_without_a_warning(tmp_path):
    MDAnalysis = pytest.importorskip("MDAnalysis")
    frames = _frames()
    path = _write(tmp_path / "dump.lammpstrj", frames)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        universe = MDAnalysis.Universe(str(path), format="LAMMPSDUMP", dt=PIPE.time_step * 50)
        positions = [ts.positions[:, :2] + [-4.5, 0.0] for ts in universe.trajectory]    # origin moved to 0
    assert list(universe.atoms.types) == ["1"] * 6
    np.testing.assert_array_equal(universe.atoms.masses, np.ones(6))
    for read, (_, written, _) in zip(positions, frames, strict=True):
        np.testing.assert_allclose(read, written, rtol=F32_RTOL, atol=F32_RTOL * 20)


@pytest.mark.parametrize("reader", READERS)
def test_dumps_without_type_and_mass_read_as_before(tmp_path, reader):
    frames = _frames()
    new = _write(tmp_path / "new.lammpstrj", frames)
    old = tmp_path / "old.lammpstrj"
    old.write_text(_without_type_and_mass(new.read_text()))
    assert "ITEM: ATOMS id x y z vx vy vz\n" in old.read_text()
    with warnings.catch_warnings():
        warnings.simplefilter("error")                            # MDAnalysis' guesses are silenced
        read_old, read_new = list(reader(old)), list(reader(new))
    for a, b, (step, positions, velocities) in zip(read_old, read_new, frames, strict=True):
        assert a.step == b.step == step
        for name in ("ids", "positions", "velocities", "box"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        tolerance = {} if reader is iter_frames else dict(rtol=F32_RTOL, atol=F32_RTOL * 20)
        np.testing.assert_allclose(a.positions, positions, **tolerance)
        np.testing.assert_allclose(a.velocities, velocities, **tolerance)


@pytest.mark.parametrize("reader", READERS)
def test_a_run_resumed_after_the_change_reads_across_it(tmp_path, reader):
    """An old run resumed by this version appends frames with type and mass to frames without."""
    frames = _frames(4)
    old = _write(tmp_path / "old.lammpstrj", frames[:2])
    new = _write(tmp_path / "new.lammpstrj", frames[2:])
    mixed = tmp_path / "mixed.lammpstrj"
    mixed.write_text(_without_type_and_mass(old.read_text()) + new.read_text())
    read = list(reader(mixed))
    assert [frame.step for frame in read] == [step for step, _, _ in frames]
    tolerance = {} if reader is iter_frames else dict(rtol=F32_RTOL, atol=F32_RTOL * 20)
    for frame, (_, positions, velocities) in zip(read, frames, strict=True):
        np.testing.assert_allclose(frame.positions, positions, **tolerance)
        np.testing.assert_allclose(frame.velocities, velocities, **tolerance)
