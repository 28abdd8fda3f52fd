"""The flat region of the 1D state, from the time-averaged solid structure against y - y_CM:
the solid row fraction phi(u), the flat-region length h and the d x d plateau level, from
snapshots or from the in-situ tables.

The definitions and why h is a continuous function of phi: docs/analysis.md.

Units: lengths [d], densities [1/d^2], fractions and cell counts [-].
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
import pandas as pd

from lmpgran.analysis.structure import (
    FrameStructure,
    SolidCriterion,
    check_bin_width,
    check_pipe,
    close_packed_line_density,
    frame_structure,
)
from lmpgran.analysis.timeseries import MIN_BLOCKS, batch_means_error
from lmpgran.errors import ParameterError
from lmpgran.io.dumps import Frame

#: least flat-region length that counts as a solid structure, about three close-packed rows [d]:
#: between the ordered patches of dense beds below eta* and the floating block above it
#: (docs/results.md §4)
MIN_FLAT_LENGTH = 3.0
#: the paper's flat region read off the d x d profile instead (a variant of the eta* sensitivity study,
#: docs/model.md §10): where the profile, smoothed over PLATEAU_SMOOTHING, stays within
#: 1 - PLATEAU_LEVEL of its maximum and changes by less than PLATEAU_SLOPE of that maximum per d
PLATEAU_LEVEL, PLATEAU_SLOPE, PLATEAU_SMOOTHING = 0.9, 0.05, 1.0
#: least level of a plateau, as a fraction of the close-packed profile, for the paper's "solid structure
#: in which particles are almost completely packed" (the "packed" reading, docs/model.md §10): denser
#: than a disordered bed can be, random close packing of disks (area fraction 0.84) against the
#: hexagonal packing's pi / (2 sqrt 3) = 0.9069
PACKED_FRACTION = 0.84 / 0.9069


class Plateau(NamedTuple):
    """The plateau of a d x d profile about its maximum (:func:`profile_plateau`)."""

    length: float     # [d]; 0 without a plateau
    level: float      # mean of the smoothed profile over it [-]; NaN without a plateau


@dataclass(frozen=True)
class StructureSummary:
    """Per-snapshot series and time-averaged profiles of a sequence of snapshots.

    Attributes
    ----------
    solid_fraction, largest_cluster, y_cm : numpy.ndarray
        Per snapshot: fraction of solid disks [-], disks in the largest solid cluster,
        mean height of the centres [d].
    solid_fraction_mean, solid_fraction_error : float
        Time mean of the solid fraction and its batch-means standard error [-]
        (NaN error with fewer than 16 snapshots).
    offset : numpy.ndarray
        Bin centres of u = y - y_CM [d].
    solid_density : numpy.ndarray
        Time-averaged solid centres per unit length and width [1/d^2].
    solid_row_fraction : numpy.ndarray
        phi(u), see the module's notes [-]; NaN where no disk ever crossed.
    cell_profile : numpy.ndarray
        Time-averaged centres per d x d cell (the paper's profile) [-].
    h : float
        Flat-region length [d].
    plateau_level : float
        Weighted mean of ``cell_profile`` over the flat region [-]; NaN if h = 0.
    close_packed_level : float
        The d x d profile of a close-packed solid filling the pipe [-].
    profile_maximum : float
        Maximum of ``cell_profile`` [-].
    diameter : float
        Disk diameter d, the unit of ``min_flat_length`` [d].
    min_flat_length : float
        Least h of a flat region, in d (default MIN_FLAT_LENGTH) [-].
    """

    solid_fraction: np.ndarray
    largest_cluster: np.ndarray
    y_cm: np.ndarray
    solid_fraction_mean: float
    solid_fraction_error: float
    offset: np.ndarray
    solid_density: np.ndarray
    solid_row_fraction: np.ndarray
    cell_profile: np.ndarray
    h: float
    plateau_level: float
    close_packed_level: float
    profile_maximum: float
    diameter: float
    min_flat_length: float = MIN_FLAT_LENGTH

    @property
    def flat_region(self) -> bool:
        """True when there is a flat region: h >= min_flat_length d."""
        return self.h >= self.min_flat_length * self.diameter

    @cached_property
    def profile_plateau(self) -> Plateau:
        """The plateau of the d x d profile about its maximum (:func:`profile_plateau`)."""
        return profile_plateau(self.offset, self.cell_profile, self.diameter)


def profile_plateau(offset: np.ndarray, profile: np.ndarray, diameter: float = 1.0, level: float = PLATEAU_LEVEL,
                    slope: float = PLATEAU_SLOPE, smoothing: float = PLATEAU_SMOOTHING) -> Plateau:
    """The plateau of a profile about its maximum: the run of bins around the maximum of the profile
    smoothed by a Gaussian of ``smoothing`` d where it is at least ``level`` x that maximum and its
    slope is at most ``slope`` x that maximum per d.  ``offset`` [d], equally spaced."""
    from scipy.ndimage import gaussian_filter1d

    none = Plateau(0.0, math.nan)
    values = np.nan_to_num(np.asarray(profile, dtype=float))
    if len(values) < 3 or values.max() <= 0:
        return none
    step = float(offset[1] - offset[0])
    smooth = gaussian_filter1d(values, smoothing * diameter / step, mode="constant")
    top = int(np.argmax(smooth))
    inside = (smooth >= level * smooth[top]) & (np.abs(np.gradient(smooth, step)) * diameter <= slope * smooth[top])
    if not inside[top]:
        return none
    low, high = top, top
    while low > 0 and inside[low - 1]:
        low -= 1
    while high < len(inside) - 1 and inside[high + 1]:
        high += 1
    return Plateau((high - low + 1) * step, float(smooth[low:high + 1].mean()))


def check_min_flat_length(value) -> float:
    """``value`` as a float, refused unless a finite number > 0 (a flat-region threshold, in d)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(value) and value > 0):
        raise ParameterError("min_flat_length", value, "a finite number > 0 [d]")
    return float(value)


class _BinSums:
    """Sums of per-snapshot arrays given on integer bins, growing to the bins they cover."""

    def __init__(self):
        self.first, self.values = 0, np.zeros(0)

    def add(self, first: int, values: np.ndarray) -> None:
        if len(self.values) == 0:
            self.first, self.values = first, np.zeros(len(values))
        lo, hi = min(self.first, first), max(self.first + len(self.values), first + len(values))
        if (lo, hi) != (self.first, self.first + len(self.values)):
            grown = np.zeros(hi - lo)
            grown[self.first - lo:self.first - lo + len(self.values)] = self.values
            self.first, self.values = lo, grown
        self.values[first - self.first:first - self.first + len(values)] += values

    def on(self, first: int, n: int) -> np.ndarray:
        """The sums on bins first .. first + n - 1 (0 outside the bins added)."""
        out = np.zeros(n)
        lo, hi = max(first, self.first), min(first + n, self.first + len(self.values))
        if hi > lo:
            out[lo - first:hi - first] = self.values[lo - self.first:hi - self.first]
        return out


def flat_length(solid: np.ndarray, total: np.ndarray, bin_width: float) -> tuple[np.ndarray, np.ndarray, float]:
    """phi, its weights clip(2 phi - 1, 0, 1) and the flat-region length h on bins of ``bin_width`` [d].

    ``solid`` and ``total`` are the solid and all disks crossing each bin, summed over snapshots;
    phi = solid / total (NaN where total = 0, weight 0 there), h = Sum weight x bin_width [d].
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(total > 0, solid / total, np.nan)
    weight = np.clip(2.0 * np.nan_to_num(phi) - 1.0, 0.0, 1.0)
    return phi, weight, float(weight.sum() * bin_width)


def _plateau_level(weight: np.ndarray, cell_profile: np.ndarray, h: float) -> float:
    return float((weight * cell_profile).sum() / weight.sum()) if h > 0 else math.nan


class StructureSeries:
    """Snapshots analysed one by one, their structure accumulated into a :class:`StructureSummary`.

    Parameters
    ----------
    width : float
        Pipe width a [d].
    diameter : float
        Disk diameter d [d].
    bin_width : float
        Width of the bins of y - y_CM, 0 < bin_width <= d [d].
    criterion : SolidCriterion
        Thresholds of the solid test.
    min_flat_length : float
        Least h of a flat region, in d [-].
    """

    def __init__(self, width: float, *, diameter: float = 1.0, bin_width: float = 0.1,
                 criterion: SolidCriterion = SolidCriterion(), min_flat_length: float = MIN_FLAT_LENGTH):
        self.width, self.diameter = check_pipe(width, diameter)
        self.bin_width = check_bin_width(bin_width, self.diameter)
        self.min_flat_length = check_min_flat_length(min_flat_length)
        if not isinstance(criterion, SolidCriterion):
            raise ParameterError("criterion", type(criterion).__name__, "a SolidCriterion")
        self.criterion = criterion
        self._solid_fraction, self._largest, self._y_cm = [], [], []
        self._solid_centres, self._crossing_all, self._crossing_solid, self._cells = (
            _BinSums(), _BinSums(), _BinSums(), _BinSums())

    def add(self, positions) -> FrameStructure:
        """Analyse one snapshot (centres (N, 2) [d]), add it to the sums, and return its structure."""
        s = self.structure_of(positions)
        self.add_structure(s)
        return s

    def structure_of(self, positions) -> FrameStructure:
        """The structure of one snapshot (centres (N, 2) [d]) under this series' pipe and criterion,
        without the Voronoi area fractions, which no sum uses; not added to the sums."""
        return frame_structure(positions, self.width, diameter=self.diameter, criterion=self.criterion,
                               area_fraction=False)

    def add_structure(self, s: FrameStructure) -> None:
        """Add an already analysed snapshot (:meth:`structure_of`) to the sums."""
        w, d = self.bin_width, self.diameter
        y, y_cm = s.positions[:, 1], s.y_cm
        u = y - y_cm

        centre_bin = np.rint(u / w).astype(np.int64)
        first = int(centre_bin.min())
        self._solid_centres.add(first, np.bincount(centre_bin[s.solid] - first,
                                                   minlength=int(centre_bin.max()) - first + 1).astype(float))

        # bins whose centre j w lies in [u - d/2, u + d/2): j in [start, stop)
        start = np.ceil((u - 0.5 * d) / w).astype(np.int64)
        stop = np.ceil((u + 0.5 * d) / w).astype(np.int64)
        lo, n_bins = int(start.min()), int(stop.max() - start.min()) + 1
        for sums, chosen in ((self._crossing_all, slice(None)), (self._crossing_solid, s.solid)):
            steps = np.zeros(n_bins)
            np.add.at(steps, start[chosen] - lo, 1.0)
            np.add.at(steps, stop[chosen] - lo, -1.0)
            sums.add(lo, np.cumsum(steps))

        # the d x d profile read at the bin centres j w, from y = 0 to the top of the highest cell row
        per_cell = np.bincount(np.floor(y / d).astype(np.int64)) / (self.width / d)
        j = np.arange(int(math.floor(-y_cm / w)), int(math.ceil((len(per_cell) * d - y_cm) / w)) + 1)
        cell_row = np.floor((j * w + y_cm) / d).astype(np.int64)
        inside = (cell_row >= 0) & (cell_row < len(per_cell))
        cells = np.zeros(len(j))
        cells[inside] = per_cell[cell_row[inside]]
        self._cells.add(int(j[0]), cells)

        self._solid_fraction.append(s.solid_fraction)
        self._largest.append(s.largest_cluster)
        self._y_cm.append(y_cm)

    def summary(self) -> StructureSummary:
        """The series and time averages of the snapshots added so far (at least one)."""
        n = len(self._y_cm)
        if n == 0:
            raise ParameterError("snapshots", 0, "at least one snapshot added before the summary")
        sums = (self._solid_centres, self._crossing_all, self._crossing_solid, self._cells)
        first = min(x.first for x in sums)
        n_bins = max(x.first + len(x.values) for x in sums) - first
        solid_centres, crossing_all, crossing_solid, cells = (x.on(first, n_bins) for x in sums)
        phi, weight, h = flat_length(crossing_solid, crossing_all, self.bin_width)
        cell_profile = cells / n
        fraction = np.array(self._solid_fraction)
        error = batch_means_error(fraction)[0] if n >= 2 * MIN_BLOCKS else math.nan
        return StructureSummary(
            solid_fraction=fraction, largest_cluster=np.array(self._largest), y_cm=np.array(self._y_cm),
            solid_fraction_mean=float(fraction.mean()), solid_fraction_error=error,
            offset=(first + np.arange(n_bins)) * self.bin_width,
            solid_density=solid_centres / (n * self.bin_width * self.width),
            solid_row_fraction=phi, cell_profile=cell_profile, h=h,
            plateau_level=_plateau_level(weight, cell_profile, h),
            close_packed_level=close_packed_line_density(self.width, self.diameter) * self.diameter ** 2 / self.width,
            profile_maximum=float(cell_profile.max()), diameter=self.diameter, min_flat_length=self.min_flat_length)


def analyse_snapshots(snapshots: Iterable, width: float, **settings) -> StructureSummary:
    """:class:`StructureSummary` of snapshots: lmpgran Frames or (N, 2) arrays of centres [d].

    ``settings`` are those of :class:`StructureSeries` (diameter, bin_width, criterion, min_flat_length).
    """
    series = StructureSeries(width, **settings)
    for snapshot in snapshots:
        series.add(snapshot.positions if isinstance(snapshot, Frame) else snapshot)
    return series.summary()


def _rows_on_bins(rows: np.ndarray, values: np.ndarray, y_cm: float, diameter: float,
                  bin_width: float) -> tuple[int, np.ndarray]:
    """(first bin, bin means) of the step function ``values`` on rows [j d, (j + 1) d), shifted by -y_cm.

    ``rows`` are consecutive row numbers j (ascending); each bin of u holds the exact mean of the
    step function over the bin, as the packing profile's rows are averaged.
    """
    d, w = diameter, bin_width
    edges = (rows[0] + np.arange(len(rows) + 1)) * d - y_cm
    integral = np.concatenate([[0.0], np.cumsum(values * d)])
    m0 = int(math.floor(edges[0] / w + 0.5))
    m1 = int(math.floor(edges[-1] / w + 0.5))
    bin_edges = (m0 - 0.5 + np.arange(m1 - m0 + 2)) * w
    return m0, np.diff(np.interp(bin_edges, edges, integral)) / w


def insitu_structure(structure: pd.DataFrame, solid_profile: pd.DataFrame, series: pd.DataFrame, width: float, *,
                     n_disks: int, diameter: float = 1.0, bin_width: float = 0.1) -> StructureSummary:
    """:class:`StructureSummary` of a run's in-situ solid structure (see the module's notes).

    Parameters
    ----------
    structure : pandas.DataFrame
        ``RunDirectory.structure()``: step, n_solid, largest_cluster (the samples analysed).
    solid_profile : pandas.DataFrame
        ``RunDirectory.solid_profile()``: step, y (row centre [d]), count, solid; rows of the
        samples of ``structure`` (others are ignored).
    series : pandas.DataFrame
        ``RunDirectory.series()``: step, cm_y [d] at every sample step of ``structure``.
    width : float
        Pipe width a [d].
    n_disks : int
        Disks of the run (the solid fraction's denominator).
    diameter, bin_width : float
        Row height d and bins of u = y - y_CM, 0 < bin_width <= d [d].
    """
    a, d = check_pipe(width, diameter)
    w = check_bin_width(bin_width, d)
    for name, table, needed in (("structure", structure, {"step", "n_solid", "largest_cluster"}),
                                ("solid_profile", solid_profile, {"step", "y", "count", "solid"}),
                                ("series", series, {"step", "cm_y"})):
        if not needed <= set(table.columns):
            raise ParameterError(name, f"DataFrame with columns {list(table.columns)}",
                                 "a DataFrame with columns " + ", ".join(sorted(needed)))
    if structure.empty:
        raise ParameterError("structure", "no samples", "at least one structure sample in the analysed window")
    if not (isinstance(n_disks, (int, np.integer)) and n_disks >= 1):
        raise ParameterError("n_disks", n_disks, "a whole number >= 1")
    steps = structure["step"].to_numpy()
    cm = series.drop_duplicates("step", keep="last").set_index("step")["cm_y"].reindex(steps)
    rows_by_step = dict(tuple(solid_profile[solid_profile["step"].isin(steps)].groupby("step")))
    missing = [s for s in steps if s not in rows_by_step or math.isnan(cm.loc[s])]
    if missing:
        raise ParameterError("solid_profile", f"no rows or no cm_y at steps {missing[:5]}",
                             "a solid profile and a series sampled at every step of the structure")
    solid_sums, total_sums, cell_sums = _BinSums(), _BinSums(), _BinSums()
    for step in steps:
        table = rows_by_step[step]
        row = np.rint(table["y"].to_numpy(np.float64) / d - 0.5).astype(np.int64)
        rows = np.arange(row.min(), row.max() + 1)
        total, solid = np.zeros(len(rows)), np.zeros(len(rows))
        np.add.at(total, row - rows[0], table["count"].to_numpy(np.float64))
        np.add.at(solid, row - rows[0], table["solid"].to_numpy(np.float64))
        for sums, values in ((total_sums, total), (solid_sums, solid), (cell_sums, total / (a / d))):
            sums.add(*_rows_on_bins(rows, values, float(cm.loc[step]), d, w))
    n = len(steps)
    first = min(x.first for x in (solid_sums, total_sums, cell_sums))
    n_bins = max(x.first + len(x.values) for x in (solid_sums, total_sums, cell_sums)) - first
    solid, total, cells = (x.on(first, n_bins) for x in (solid_sums, total_sums, cell_sums))
    phi, weight, h = flat_length(solid, total, w)
    cell_profile = cells / n
    fraction = structure["n_solid"].to_numpy(np.float64) / n_disks
    error = batch_means_error(fraction)[0] if n >= 2 * MIN_BLOCKS else math.nan
    return StructureSummary(
        solid_fraction=fraction, largest_cluster=structure["largest_cluster"].to_numpy(),
        y_cm=cm.to_numpy(np.float64), solid_fraction_mean=float(fraction.mean()), solid_fraction_error=error,
        offset=(first + np.arange(n_bins)) * w, solid_density=solid / (n * d * a), solid_row_fraction=phi,
        cell_profile=cell_profile, h=h, plateau_level=_plateau_level(weight, cell_profile, h),
        close_packed_level=close_packed_line_density(a, d) * d ** 2 / a,
        profile_maximum=float(cell_profile.max()), diameter=d)
