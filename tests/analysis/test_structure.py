"""Per-disk solid structure and the flat region on synthetic snapshots of a 9 d pipe.

The numbers come from the geometry of perfect lattices of touching unit disks:
hexagonal bonds at multiples of 60 deg give |psi_6| = 1 and a Voronoi cell of sqrt(3)/2 d^2
(area fraction pi / (2 sqrt(3)) = 0.9069); square bonds give |psi_4| = 1, |psi_6| = 0 and
cells of d^2 (pi/4).  On a perfect lattice psi_k is the same on every disk, so every contact
is ordered and a disk is solid exactly when it has >= 3 contacts (MIN_ORDERED_CONTACTS).
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lmpgran.analysis.flat_region import MIN_FLAT_LENGTH, StructureSeries, analyse_snapshots
from lmpgran.analysis.structure import (
    SolidCriterion,
    close_packed_line_density,
    frame_structure,
    solid_density_profile,
)
from lmpgran.errors import ParameterError
from lmpgran.model.solid import MIN_ORDERED_CONTACTS
from lmpgran.io.dumps import Frame

A = 9.0                       # pipe width [d]
ROW = math.sqrt(3) / 2        # row spacing of the hexagonal lattice [d]
COLUMN_GAP = 8.0 / 9.0        # x spacing of the 10 columns filling centres in [-4, 4] [d]


def hexagonal_rows(n_rows, y0):
    """Rows across the pipe, alternately 9 (x = -4..4) and 8 (x = -3.5..3.5) touching disks."""
    return np.array([(x, y0 + r * ROW) for r in range(n_rows)
                     for x in (np.arange(-4.0, 4.5) if r % 2 == 0 else np.arange(-3.5, 4.0))])


def hexagonal_columns(per_column, y0):
    """The close-packed state of a 9 d pipe: 10 columns of touching disks, odd columns raised by d/2."""
    return np.array([(-4.0 + c * COLUMN_GAP, y0 + j + 0.5 * (c % 2)) for c in range(10) for j in range(per_column)])


def square_block(n_rows, y0):
    return np.array([(x, y0 + r) for r in range(n_rows) for x in np.arange(-4.0, 4.5)])


def dilute_gas(packing_fraction, y_low, y_high, seed):
    """Non-overlapping disks placed at random (random sequential addition) in the pipe between y_low and y_high."""
    rng = np.random.default_rng(seed)
    n = int(round(packing_fraction * A * (y_high - y_low) / (math.pi / 4)))
    placed = []
    while len(placed) < n:
        trial = rng.uniform((-4.0, y_low + 0.5), (4.0, y_high - 0.5))
        if not placed or np.min(np.linalg.norm(np.array(placed) - trial, axis=1)) >= 1.0:
            placed.append(trial)
    return np.array(placed)


def contact_counts(points, reach=1.1):
    """Disks within reach of each disk, by brute force (second computation, no freud)."""
    r = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return ((r < reach) & (r > 0)).sum(axis=1)


# ----- close-packed density -----------------------------------------------------------

@pytest.mark.parametrize("width, expected", [
    (9.0, 10.0),                     # 10 columns: 9 sqrt(3)/2 = 7.79 <= 8 < 10 sqrt(3)/2; rows give 17/sqrt(3) = 9.81
    (9.5, 18 / math.sqrt(3)),        # rows of 9 and 9 (8.5 >= 8.5 wide): 10.39 > 10 columns
    (1.0, 1.0),                      # a single column
    (1.5, 2 / math.sqrt(3)),         # the zigzag: two disks per sqrt(3) d
])
def test_close_packed_line_density_from_lattice_geometry(width, expected):
    assert close_packed_line_density(width) == pytest.approx(expected, rel=1e-12)


def test_close_packed_line_density_scales_with_the_diameter():
    assert close_packed_line_density(18.0, 2.0) == pytest.approx(10.0 / 2.0, rel=1e-12)


# ----- per-disk structure on perfect lattices --------------------------------------------

def test_hexagonal_rows_are_solid_except_the_bottom_corners():
    points = hexagonal_rows(12, 20.0)                   # 6 rows of 9 and 6 of 8; the top row holds 8
    s = frame_structure(points, A)
    real = contact_counts(points)
    # only the two ends of the bottom 9-row have 2 disk contacts (one beside, one above)
    assert np.array_equal(s.solid, real >= MIN_ORDERED_CONTACTS)
    assert np.count_nonzero(~s.solid) == 2
    assert set(map(tuple, points[~s.solid])) == {(-4.0, 20.0), (4.0, 20.0)}
    assert s.largest_cluster == len(points) - 2
    assert np.allclose(s.psi6, 1.0, atol=1e-5)
    interior = real == 6
    assert np.allclose(s.psi4[interior], 0.0, atol=1e-5)          # six bonds 60 deg apart cancel for k = 4
    # the ends of the 9-rows touch a wall (centre 0.5 d from it): one more contact
    at_wall = np.abs(points[:, 0]) == 4.0
    assert np.array_equal(s.coordination, real + at_wall)
    assert np.allclose(s.area_fraction[interior], math.pi / (2 * math.sqrt(3)), rtol=1e-5)


def test_hexagonal_columns_are_solid_with_the_pipes_close_packed_cells():
    points = hexagonal_columns(10, 20.0)
    s = frame_structure(points, A)
    # 4 bonds at +-29.36 deg = +-atan(0.5 / (8/9)) from the x axis (e^{6i theta} = e^{+-6i tilt}),
    # 2 column bonds at +-90 deg (e^{6i theta} = -1)
    tilt = math.atan2(0.5, COLUMN_GAP)
    psi6_interior = abs(4 * math.cos(6 * tilt) - 2) / 6
    real = contact_counts(points)
    interior = real == 6
    assert np.allclose(s.psi6[interior], psi6_interior, atol=1e-5)
    assert np.array_equal(s.solid, real >= MIN_ORDERED_CONTACTS)
    assert set(map(tuple, points[~s.solid])) == {(-4.0, 20.0), (4.0, 29.5)}   # lowest left, highest right corner
    # interior cells (8/9) d x d; the wall columns' cells reach the wall: (0.5 + 4/9) d x d
    inner = interior & (np.abs(points[:, 0]) < 4.0)
    assert np.allclose(s.area_fraction[inner], math.pi / 4 / COLUMN_GAP, rtol=1e-5)
    wall = (np.abs(points[:, 0]) == 4.0) & (points[:, 1] > 21.0) & (points[:, 1] < 28.0)
    assert np.count_nonzero(wall) == 13                         # y = 22..27 left, 21.5..27.5 right
    assert np.allclose(s.area_fraction[wall], math.pi / 4 / (0.5 + 0.5 * COLUMN_GAP), rtol=1e-5)


def test_square_block_on_the_bottom_is_solid_by_psi4_with_unit_cells_up_to_the_walls():
    points = square_block(10, 0.5)                      # the lowest row touches the bottom
    s = frame_structure(points, A)
    real = contact_counts(points)
    assert np.allclose(s.psi4, 1.0, atol=1e-5)
    assert np.allclose(s.psi6[real == 4], 0.0, atol=1e-5)        # bonds 90 deg apart: 6 theta alternates 0, pi
    assert np.array_equal(s.solid, real >= MIN_ORDERED_CONTACTS)
    assert np.count_nonzero(~s.solid) == 4                       # the corners: 2 disk contacts
    # mirror images at x = +-a/2 and y = 0 close every cell below the top row at d x d
    below_top = points[:, 1] < 9.5 - 1e-9
    assert np.allclose(s.area_fraction[below_top], math.pi / 4, rtol=1e-5)
    # walls and the bottom are contacts: every disk but the top row's middle ones has 4
    assert np.array_equal(s.coordination[below_top], np.full(np.count_nonzero(below_top), 4))


def test_dilute_gas_holds_almost_no_solid():
    # packing fraction 0.1: 0.08 disks on average within 1.1 d of a disk, three ordered contacts almost never
    for seed in range(5):
        s = frame_structure(dilute_gas(0.1, 0.0, 60.0, seed), A)
        assert s.solid_fraction < 0.02
        assert s.largest_cluster <= 2


def test_solid_density_profile_of_hexagonal_columns_averages_the_close_packed_density():
    points = hexagonal_columns(20, 10.0)
    s = frame_structure(points, A)
    offset, density = solid_density_profile(s, bin_width=1.0)
    # a d-tall bin holds one disk of each column: 10 / (1 d * 9 d) per d^2
    inner = np.abs(offset) < 8.0
    assert np.allclose(density[inner], close_packed_line_density(A) / A)
    assert density.sum() * 1.0 * A == pytest.approx(np.count_nonzero(s.solid))


# ----- flat region ---------------------------------------------------------------------

def test_hexagonal_column_block_gives_its_length_as_h_and_the_close_packed_plateau():
    per_column = 15
    summary = analyse_snapshots([hexagonal_columns(per_column, 20.0)] * 3, A)
    # the block's length at the close-packed line density: 150 disks / (10 / d) = 15 d; its two
    # non-solid corner disks cost 0.3 d at each end (phi = 4/5 over d/2, 9/10 over the next d/2)
    assert summary.h == pytest.approx(per_column - 0.6 + 0.5, abs=0.1)
    assert abs(summary.h - per_column) <= 0.5                    # one row spacing of this packing
    assert summary.close_packed_level == pytest.approx(10 / 9)
    # 10 centres in every d x d row of the block; the weights also cover the lowest disks' lower
    # halves, below the block's first cell row (0.5 d at weight 0.6): 1.111 (1 - 0.3 / 14.9) = 1.089
    assert summary.plateau_level == pytest.approx(10 / 9 * (1 - 0.3 / summary.h), rel=0.005)
    assert summary.flat_region


def test_hexagonal_row_block_gives_its_length_within_one_row_spacing():
    n_rows = 17
    summary = analyse_snapshots([hexagonal_rows(n_rows, 20.0)], A)
    assert abs(summary.h - n_rows * ROW) <= ROW


def test_square_block_gives_its_length_within_one_row_spacing():
    summary = analyse_snapshots([square_block(12, 30.0)], A)
    # 12 rows of d; the end rows hold 7 solid disks of 9 (corners have 2 contacts): weight 2 * 7/9 - 1
    assert summary.h == pytest.approx(10.0 + 2 * (2 * 7 / 9 - 1), abs=0.1)
    assert abs(summary.h - 12.0) <= 1.0


def test_a_flat_region_needs_about_three_close_packed_rows_of_solid():
    """flat_region is h >= MIN_FLAT_LENGTH d (3 d: its note gives the measured gap it sits in)."""
    block = analyse_snapshots([hexagonal_columns(15, 20.0)], A)
    assert MIN_FLAT_LENGTH == 3.0
    assert not replace(block, h=2.99).flat_region and replace(block, h=3.0).flat_region
    assert not replace(block, h=4.5, diameter=2.0).flat_region          # 2.25 d of 2 length units
    two_rows = analyse_snapshots([hexagonal_columns(2, 20.0)], A)         # a 2 d block is solid but not flat
    assert two_rows.solid_fraction_mean > 0.5 and not two_rows.flat_region


def test_dilute_gas_has_no_flat_region():
    summary = analyse_snapshots([dilute_gas(0.1, 0.0, 60.0, seed) for seed in range(4)], A)
    assert summary.h == 0.0
    assert not summary.flat_region
    assert math.isnan(summary.plateau_level)


def test_solid_block_above_a_gas_gives_the_block_length():
    per_column = 15
    gas = dilute_gas(0.1, 0.0, 20.0, seed=7)
    block = hexagonal_columns(per_column, 20.5)
    frames = [Frame(step=i, ids=np.arange(len(gas) + len(block)), positions=np.concatenate([gas, block]),
                    velocities=np.zeros((len(gas) + len(block), 2)), box=np.array([[-4.5, 4.5], [0, 40]]))
              for i in range(2)]
    summary = analyse_snapshots(frames, A)
    assert abs(summary.h - per_column) <= 0.5
    assert summary.solid_fraction_mean == pytest.approx((len(block) - 2) / (len(gas) + len(block)), abs=0.02)


@pytest.mark.parametrize("solid_share", [0.3, 0.5, 0.7, 0.9])
def test_h_falls_continuously_with_the_share_of_snapshots_holding_the_block(solid_share):
    """A 15 d block present in a share f of the snapshots, the same disks scattered at random in the
    same region in the others: phi = f over the block, so h = (2f - 1)+ times the block's h."""
    block = hexagonal_columns(15, 20.0)
    rng = np.random.default_rng(3)
    lo, hi = block.min(axis=0), block.max(axis=0)
    n_frames = 20
    n_solid = int(round(solid_share * n_frames))
    molten = [rng.uniform(lo, hi, size=block.shape) for _ in range(n_frames - n_solid)]
    full = analyse_snapshots([block], A).h
    summary = analyse_snapshots([block] * n_solid + molten, A)
    assert summary.h == pytest.approx(max(0.0, 2 * solid_share - 1) * full, abs=0.1 * full)


# ----- invariances ----------------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(shift=st.floats(0.0, 50.0), mirror=st.booleans(), seed=st.integers(0, 2 ** 16))
def test_solid_fraction_is_unchanged_by_translation_along_y_and_mirroring(shift, mirror, seed):
    rng = np.random.default_rng(seed)
    crystal = hexagonal_columns(8, 5.0) + rng.normal(0.0, 0.03, size=(80, 2))   # a vibrating crystal
    crystal[:, 0] = np.clip(crystal[:, 0], -4.0, 4.0)
    points = np.concatenate([dilute_gas(0.1, 0.0, 4.0, seed), crystal])
    moved = points + (0.0, shift)
    if mirror:
        moved[:, 0] *= -1
    before, after = frame_structure(points, A), frame_structure(moved, A)
    assert after.solid_fraction == before.solid_fraction
    assert after.largest_cluster == before.largest_cluster


# ----- refused input ---------------------------------------------------------------------

@pytest.mark.parametrize("call, field", [
    (lambda: frame_structure(np.zeros((3, 2)), 0.5), "width"),
    (lambda: frame_structure(np.zeros((3, 3)), A), "positions"),
    (lambda: frame_structure(np.array([[4.6, 1.0]]), A), "positions"),
    (lambda: frame_structure(np.array([[0.0, 0.0]]), A), "positions"),       # on the bottom: its own image
    (lambda: frame_structure(np.array([[0.0, np.nan]]), A), "positions"),
    (lambda: StructureSeries(A, bin_width=1.5), "bin_width"),
    (lambda: StructureSeries(A).summary(), "snapshots"),
    (lambda: StructureSeries(A, criterion=0.5), "criterion"),
    (lambda: SolidCriterion(contact_tolerance=0.5), "contact_tolerance"),
    (lambda: SolidCriterion(coherence_threshold=0.0), "coherence_threshold"),
    (lambda: SolidCriterion(min_ordered_contacts=0), "min_ordered_contacts"),
])
def test_bad_input_is_refused_naming_the_field(call, field):
    with pytest.raises(ParameterError, match=field):
        call()


@pytest.mark.lammps
@pytest.mark.parametrize("freud_first", [False, True])
def test_freuds_voronoi_after_an_in_process_lammps_run_is_refused_not_a_crash(tmp_path, freud_first):
    """The LAMMPS library exports a voro++ of its own; in a process that started LAMMPS before loading
    freud, freud's Voronoi called it and the process died of a segmentation fault.  Now it is a
    one-line LmpgranError, the solid test without area fractions still works, and with freud
    loaded first the area fractions are computed (a row of 3 touching disks: each cell at least
    its disk, so fractions in (0, 1])."""
    import subprocess
    import sys

    code = f"""
{'import freud.locality' if freud_first else ''}
import numpy as np
from lmpgran.analysis.structure import frame_structure
from lmpgran.lifecycle import runner
from lmpgran.model.params import SimulationParams
runner.run(SimulationParams(width=5.0, bed_height=5.0, run_time=1.0), {str(tmp_path)!r}, progress=False)
row = np.array([[-1.0, 0.5], [0.0, 0.5], [1.0, 0.5]])
print("solid test", frame_structure(row, 5.0, area_fraction=False).solid.shape)
try:
    fractions = frame_structure(row, 5.0).area_fraction
    print("fractions", bool(np.all((fractions > 0) & (fractions <= 1))))
except Exception as exc:
    print(type(exc).__name__, exc)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)           # not the checkout: import the installed package
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "solid test (3,)" in proc.stdout
    if freud_first:
        assert "fractions True" in proc.stdout
    else:
        assert "LmpgranError Voronoi area fractions cannot be computed in this process" in proc.stdout
