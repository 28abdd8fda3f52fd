"""Per-disk solid structure of one snapshot of the pipe, post hoc with freud: contacts (walls
and bottom included), the bond order psi_6 and psi_4, solid disks and their clusters.

The thresholds and the numbers behind them, and how the walls are put into freud's periodic
boxes: docs/analysis.md.

Units: lengths [d], areas [d^2], densities [1/d] (per length) or [1/d^2] (per area).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lmpgran.errors import LmpgranError, ParameterError
from lmpgran.model.solid import BOND_SYMMETRIES, COHERENCE_THRESHOLD, CONTACT_TOLERANCE, MIN_ORDERED_CONTACTS
from lmpgran.optional import require

#: freud's float32 neighbour search looks this much beyond the contact distance [d]
CANDIDATE_MARGIN = 1e-3


def _finite_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) \
        and math.isfinite(value)


def check_pipe(width, diameter) -> tuple[float, float]:
    """``(width, diameter)`` as floats, refused unless 0 < diameter <= width [d]."""
    if not (_finite_number(diameter) and diameter > 0):
        raise ParameterError("diameter", diameter, "a finite number > 0 [d]")
    if not (_finite_number(width) and width >= diameter):
        raise ParameterError("width", width, f"a finite number >= diameter = {diameter} [d]")
    return float(width), float(diameter)


@dataclass(frozen=True)
class SolidCriterion:
    """Thresholds of the per-disk solid test (see the module's notes).

    Attributes
    ----------
    contact_tolerance : float
        eps: disks closer than (1 + eps) d are in contact, 0 <= eps < sqrt(2) - 1 (below the
        square lattice's diagonal) [-].
    coherence_threshold : float
        Smallest Re(psi_k(i) psi_k(j)*) of an ordered contact, in (0, 1] [-].
    min_ordered_contacts : int
        Ordered contacts a solid disk needs, >= 1.
    """

    contact_tolerance: float = CONTACT_TOLERANCE
    coherence_threshold: float = COHERENCE_THRESHOLD
    min_ordered_contacts: int = MIN_ORDERED_CONTACTS

    def __post_init__(self):
        if not (_finite_number(self.contact_tolerance) and 0 <= self.contact_tolerance < math.sqrt(2) - 1):
            raise ParameterError("contact_tolerance", self.contact_tolerance,
                                 "a number in [0, sqrt(2) - 1) (contacts below the square diagonal) [-]")
        if not (_finite_number(self.coherence_threshold) and 0 < self.coherence_threshold <= 1):
            raise ParameterError("coherence_threshold", self.coherence_threshold, "a number in (0, 1] [-]")
        if not (isinstance(self.min_ordered_contacts, (int, np.integer)) and not isinstance(
                self.min_ordered_contacts, bool) and self.min_ordered_contacts >= 1):
            raise ParameterError("min_ordered_contacts", self.min_ordered_contacts, "a whole number >= 1")


@dataclass(frozen=True)
class FrameStructure:
    """Per-disk structure of one snapshot (arrays in the order of the input positions).

    Attributes
    ----------
    positions : numpy.ndarray
        Centres (x, y), shape (N, 2) [d].
    width, diameter : float
        Pipe width a and disk diameter d [d].
    coordination : numpy.ndarray
        Contacts with other disks and walls (side walls, bottom), shape (N,) int.
    ordered_contacts : numpy.ndarray
        Contacts with disks of coherent bond order, shape (N,) int.
    psi6, psi4 : numpy.ndarray
        |psi_6| and |psi_4| over the real contacts, shape (N,) [-]; 0 without contacts.
    area_fraction : numpy.ndarray or None
        pi d^2 / 4 over the disk's Voronoi cell area (cells end at the walls), shape (N,) [-];
        None when not asked for (``frame_structure(..., area_fraction=False)``).
    solid : numpy.ndarray
        Solid disks, shape (N,) bool.
    cluster : numpy.ndarray
        Cluster of each solid disk (solid disks in contact), numbered from 0 by decreasing
        size; -1 for the others; shape (N,) int.
    """

    positions: np.ndarray
    width: float
    diameter: float
    coordination: np.ndarray
    ordered_contacts: np.ndarray
    psi6: np.ndarray
    psi4: np.ndarray
    area_fraction: np.ndarray | None
    solid: np.ndarray
    cluster: np.ndarray

    @property
    def n_disks(self) -> int:
        return len(self.positions)

    @property
    def solid_fraction(self) -> float:
        """Fraction of the disks that are solid [-]."""
        return float(self.solid.mean())

    @property
    def largest_cluster(self) -> int:
        """Disks in the largest solid cluster (0 without solid)."""
        return int(np.count_nonzero(self.cluster == 0))

    @property
    def y_cm(self) -> float:
        """Mean height of the centres [d]."""
        return float(self.positions[:, 1].mean())


def check_positions(positions, width: float) -> np.ndarray:
    """Positions as a float64 (N, 2) array, refused unless finite, N >= 1 and strictly inside the
    pipe (a centre on a wall would coincide with its own mirror image)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ParameterError("positions", f"array of shape {p.shape}", "a finite (N, 2) array of centres, N >= 1 [d]")
    outside = (np.abs(p[:, 0]) >= 0.5 * width) | (p[:, 1] <= 0)
    if np.any(outside):
        raise ParameterError("positions", f"centre {p[outside][0].tolist()}",
                             f"centres inside the pipe, |x| < a/2 = {0.5 * width} and y > 0 [d]")
    return p


def _points3(xy: np.ndarray) -> np.ndarray:
    return np.column_stack([xy, np.zeros(len(xy))])


def frame_structure(positions, width: float, *, diameter: float = 1.0,
                    criterion: SolidCriterion = SolidCriterion(), area_fraction: bool = True) -> FrameStructure:
    """Contacts, bond order, Voronoi area fraction, solid disks and their clusters in one snapshot.

    Parameters
    ----------
    positions : array_like
        Centres (x, y), shape (N, 2) [d]; x = 0 on the pipe's axis, y = 0 at the bottom
        (``lmpgran.io.dumps.Frame.positions``).
    width : float
        Pipe width a; side walls at x = +-a/2 [d].
    diameter : float
        Disk diameter d [d].
    criterion : SolidCriterion
        Contact tolerance and thresholds of the solid test.
    area_fraction : bool
        Compute the Voronoi area fractions; the solid test does not use them, and the Voronoi
        tessellation is ~90 % of the time of a frame of a 9 d pipe (0.1 s of 0.11 s at N = 270).

    Returns
    -------
    FrameStructure
    """
    # imported here, not with the module: freud loads matplotlib.pyplot, which nothing that only
    # reads the constants and types of this module (the paper's figures) should carry
    freud = require("freud", extra="analysis")
    a, d = check_pipe(width, diameter)
    if not isinstance(criterion, SolidCriterion):
        raise ParameterError("criterion", type(criterion).__name__, "a SolidCriterion")
    p = check_positions(positions, a)
    n = len(p)
    reach = (1.0 + criterion.contact_tolerance) * d
    y_max = float(p[:, 1].max())
    box = freud.box.Box.from_box([3.0 * a + 2.0 * d, 2.0 * (y_max + a)])

    # freud finds candidates in float32; contacts are decided on float64 separations, so that a
    # translation or mirror image of the snapshot has exactly the same contacts
    candidates = freud.locality.AABBQuery(box, _points3(p)).query(
        _points3(p), {"r_max": reach + CANDIDATE_MARGIN * d, "exclude_ii": True}).toNeighborList()
    i, j = candidates.query_point_indices, candidates.point_indices
    separation = p[j] - p[i]
    touching = np.hypot(separation[:, 0], separation[:, 1]) < reach
    i, j, separation = i[touching], j[touching], separation[touching]
    bonds = freud.locality.NeighborList.from_arrays(n, n, i, j, _points3(separation))
    wall_contacts = ((0.5 * a - p[:, 0] < 0.5 * reach).astype(int) + (p[:, 0] + 0.5 * a < 0.5 * reach)
                     + (p[:, 1] < 0.5 * reach))
    coordination = np.bincount(i, minlength=n) + wall_contacts

    ordered = np.zeros(len(i), dtype=bool)
    magnitudes = {}
    for k in BOND_SYMMETRIES:
        psi = np.nan_to_num(freud.order.Hexatic(k=k).compute((box, _points3(p)), neighbors=bonds).particle_order)
        magnitudes[k] = np.abs(psi)
        ordered |= (psi[i] * np.conj(psi[j])).real >= criterion.coherence_threshold
    ordered_contacts = np.bincount(i[ordered], minlength=n)
    solid = ordered_contacts >= criterion.min_ordered_contacts

    cluster = np.full(n, -1)
    if np.any(solid):
        keep = solid[i] & solid[j]
        solid_bonds = freud.locality.NeighborList.from_arrays(n, n, i[keep], j[keep], _points3(separation[keep]))
        ids = freud.cluster.Cluster().compute((box, _points3(p)), neighbors=solid_bonds).cluster_idx[solid]
        labels, inverse, sizes = np.unique(ids, return_inverse=True, return_counts=True)
        rank = np.empty(len(labels), dtype=int)
        rank[np.argsort(-sizes, kind="stable")] = np.arange(len(labels))
        cluster[solid] = rank[inverse]

    fraction = None
    if area_fraction:
        _check_voronoi_is_freuds()
        images = np.concatenate([p, np.column_stack([a - p[:, 0], p[:, 1]]),
                                 np.column_stack([-a - p[:, 0], p[:, 1]]), np.column_stack([p[:, 0], -p[:, 1]])])
        fraction = 0.25 * math.pi * d * d / freud.locality.Voronoi().compute((box, _points3(images))).volumes[:n]
    return FrameStructure(positions=p, width=a, diameter=d, coordination=coordination,
                          ordered_contacts=ordered_contacts, psi6=magnitudes[6], psi4=magnitudes[4],
                          area_fraction=fraction, solid=solid, cluster=cluster)


def _check_voronoi_is_freuds() -> None:
    """Refuse freud's Voronoi in a process that started LAMMPS before loading freud: its voro++ calls
    would go to the LAMMPS library's copy and crash the process (lammps_env.freud_loaded_first)."""
    from lmpgran.engines.lammps import lammps_env

    if lammps_env.freud_loaded_first is False:
        raise LmpgranError("Voronoi area fractions cannot be computed in this process: it started LAMMPS "
                           "before loading freud, and freud's Voronoi would call the voro++ of the LAMMPS "
                           "library and crash; compute them in another process, or import freud.locality "
                           "before the first in-process run (frame_structure(..., area_fraction=False) "
                           "needs no Voronoi)")


def close_packed_line_density(width: float, diameter: float = 1.0) -> float:
    """Centres per unit length of the densest hexagonal packing aligned with the pipe [1/d].

    Two orientations of the triangular lattice of touching disks fit between the walls
    (centres within w = a - d): rows across the pipe, n = floor(w/d) + 1 disks in a row,
    rows sqrt(3) d / 2 apart, alternate rows holding n (if w >= (n - 1/2) d) or n - 1 disks;
    or columns along it, m = floor(w / (sqrt(3) d / 2)) + 1 columns of one disk per d.  The
    larger line density is returned.  At a = 9 d: rows give 17 / sqrt(3) = 9.815 / d, columns
    10 / d, so 10 / d, i.e. 10/9 = 1.111 centres per d x d cell.  This is the densest of the
    two lattice orientations, not a proof of the densest packing for every a.

    Divided by a it is the close-packed density per area [1/d^2]; times d^2 / a, the
    close-packed level of the paper's d x d centre-count profile [-].
    """
    a, d = check_pipe(width, diameter)
    w = (a - d) / d
    n = math.floor(w + 1e-12) + 1
    rows = (2 * n if w >= n - 0.5 - 1e-12 else 2 * n - 1) / math.sqrt(3)
    columns = math.floor(w / (0.5 * math.sqrt(3)) + 1e-12) + 1
    return max(rows, float(columns)) / d


def check_bin_width(bin_width, diameter: float) -> float:
    """``bin_width`` as a float, refused unless in (0, diameter] [d]."""
    if not (_finite_number(bin_width) and 0 < bin_width <= diameter):
        raise ParameterError("bin_width", bin_width, f"a number in (0, diameter = {diameter}] [d]")
    return float(bin_width)


def solid_density_profile(structure: FrameStructure, *, bin_width: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Solid centres per unit length and width against y - y_CM in one snapshot.

    Parameters
    ----------
    structure : FrameStructure
        The snapshot's structure (:func:`frame_structure`).
    bin_width : float
        Bins centred on multiples of ``bin_width`` of y - y_CM, 0 < bin_width <= d [d].

    Returns
    -------
    offset : numpy.ndarray
        Bin centres from the lowest to the highest disk's bin [d].
    density : numpy.ndarray
        Solid centres in each bin / (bin_width a) [1/d^2]; a close-packed solid averages
        ``close_packed_line_density(a, d) / a``.
    """
    w = check_bin_width(bin_width, structure.diameter)
    index = np.rint((structure.positions[:, 1] - structure.y_cm) / w).astype(np.int64)
    first = int(index.min())
    counts = np.bincount(index[structure.solid] - first, minlength=int(index.max()) - first + 1)
    return (first + np.arange(len(counts))) * w, counts / (w * structure.width)
