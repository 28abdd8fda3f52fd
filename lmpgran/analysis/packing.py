"""The paper's packing profile (centres per d x d cell, against y - y_CM; Figs. 3-4), the area
profile, and the cluster length sigma between the inflection points, with bootstrap errors.

The registration onto y - y_CM, the smoothing and the errors: docs/analysis.md.

Units: lengths [d]; the cell profile counts centres per d x d cell [-], which reaches the
close-packed 10/9 in a 9 d pipe and is not an area fraction.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import ndimage

from lmpgran.analysis.base import AnalysisBase, Results, check_bootstrap_settings, check_setting, is_number
from lmpgran.analysis.timeseries import (
    BLOCK_FACTOR,
    block_length,
    bootstrap_ready,
    integrated_autocorrelation_time,
    moving_block_starts,
    percentile_interval,
)
from lmpgran.errors import ParameterError

#: Gaussian kernels are cut at this many standard deviations: at scipy's default of 4 the
#: second-derivative kernel does not sum to zero and moves the inflection points of a
#: 6 d wide peak outwards by ~0.1 d
KERNEL_TRUNCATE = 6.0


def disk_area_below(t, radius: float):
    """Area of a disk of ``radius`` below height ``t`` from its centre [d^2] (t clipped to +-radius)."""
    s = np.clip(np.asarray(t, dtype=np.float64) / radius, -1.0, 1.0)
    return radius * radius * (np.arcsin(s) + s * np.sqrt(1.0 - s * s) + 0.5 * np.pi)


def _zero_crossings(x: np.ndarray, f: np.ndarray, rising: bool) -> np.ndarray:
    """Interpolated points where f changes sign (from - to + if ``rising``, else + to -)."""
    a, b = (f[:-1], f[1:]) if rising else (-f[:-1], -f[1:])
    i = np.flatnonzero((a < 0) & (b >= 0))
    return x[i] - a[i] / (b[i] - a[i]) * (x[i + 1] - x[i])


def profile_sigma(offset: np.ndarray, value: np.ndarray, *, smoothing: float = 2.0,
                  edge_fraction: float = 0.5) -> Results:
    """sigma and its landmarks for one profile on a uniform grid (see the module's notes).

    Parameters
    ----------
    offset : numpy.ndarray
        Bin centres, uniformly spaced [d], with empty bins beyond the profile at both ends.
    value : numpy.ndarray
        Profile in those bins [-].
    smoothing : float
        Gaussian standard deviation for the inflection points [d].
    edge_fraction : float
        Smallest |slope| of an edge relative to the largest on its side [-].

    Returns
    -------
    Results
        ``sigma`` [d], ``inflections`` (lower, upper) [d], ``peak`` (offset of the smoothed
        maximum) [d], ``smoothed`` (Gaussian-smoothed profile on ``offset``) [-]; NaN where not found.
    """
    w = float(offset[1] - offset[0])
    s = smoothing / w
    smooth, slope, curvature = (
        ndimage.gaussian_filter1d(value, s, order=k, mode="constant", truncate=KERNEL_TRUNCATE) / w ** k
        for k in range(3))
    peak = int(np.argmax(smooth))
    x_peak = float(offset[peak])
    lower = _zero_crossings(offset, curvature, rising=False)      # slope maxima (rising edges)
    upper = _zero_crossings(offset, curvature, rising=True)       # slope minima (falling edges)
    steep_up = edge_fraction * slope[:peak + 1].max()
    steep_down = edge_fraction * -slope[peak:].min()
    lower = lower[(lower <= x_peak) & (np.interp(lower, offset, slope) >= steep_up)]
    upper = upper[(upper >= x_peak) & (-np.interp(upper, offset, slope) >= steep_down)]
    inflections = (float(lower.max()) if len(lower) and steep_up > 0 else math.nan,
                   float(upper.min()) if len(upper) and steep_down > 0 else math.nan)
    return Results(sigma=inflections[1] - inflections[0], inflections=inflections, peak=x_peak, smoothed=smooth)


class PackingProfile(AnalysisBase):
    """Time-averaged packing-fraction profiles against y - y_CM, with sigma and its bootstrap error.

    Parameters
    ----------
    frames : frames
        Snapshots, positions [d] with x from the pipe's axis and y from the bottom: lmpgran
        Frames, a callable returning them, or an MDAnalysis Universe or trajectory of an
        lmpgran dump (see :class:`lmpgran.analysis.base.FrameSource`).  Per-frame row counts (an in-situ LAMMPS profile) go through :meth:`from_row_counts`
        or :meth:`from_insitu` instead.
    width : float
        Pipe width a [d] (the cell profile divides each row's count by a/d).
    diameter : float
        Particle diameter d, the cell size [d].
    bin_width : float
        Offset bins of the averaged profiles, 0 < bin_width <= d [d].
    smoothing : float
        Gaussian standard deviation before the inflection points are taken, >= d [d].
    edge_fraction : float
        Smallest |slope| at an inflection point counted as an edge, relative to the
        steepest on its side of the maximum, in (0, 1) [-].
    n_bootstrap, block_factor, confidence, seed
        Moving-block bootstrap over frames: replicates (0: none), block length
        [integrated autocorrelation times], interval level [-], seed.

    Attributes
    ----------
    results.n_frames, results.tau_int, results.block : int, float, int
        Frames, integrated autocorrelation time and block length [frames].
    results.y_cm : numpy.ndarray
        y_CM of each frame [d].
    results.cells, results.area : Results
        The cell (paper) and area profiles (``area`` is None for row counts, the reason in
        ``results.not_computed``):
        ``offset`` (bin centres of y - y_CM) [d], ``value`` [-], ``error`` (bootstrap std) [-],
        ``smoothed`` [-], ``bin_width`` and ``smoothing`` [d], and from
        :func:`profile_sigma` ``sigma``, ``inflections``, ``peak``, with ``sigma_error``
        and ``sigma_interval`` from the bootstrap [d].
    """

    def __init__(self, frames, width: float, *, diameter: float = 1.0, bin_width: float = 0.1,
                 smoothing: float = 2.0, edge_fraction: float = 0.5, n_bootstrap: int = 200, block_factor: float = BLOCK_FACTOR,
                 confidence: float = 0.95, seed: int = 0):
        check_setting("diameter", diameter, "a number > 0 [d]", lambda v: is_number(v) and v > 0)
        check_setting("width", width, f"a number >= diameter = {diameter} [d]",
                      lambda v: is_number(v) and v >= diameter)
        check_setting("bin_width", bin_width, f"a number in (0, diameter = {diameter}] [d]",
                      lambda v: is_number(v) and 0 < v <= diameter)
        check_setting("smoothing", smoothing, f"a number >= diameter = {diameter} [d] (rows alias below one d)",
                      lambda v: is_number(v) and v >= diameter)
        check_setting("edge_fraction", edge_fraction, "a number in (0, 1)", lambda v: is_number(v) and 0 < v < 1)
        check_bootstrap_settings(n_bootstrap, block_factor, confidence)
        super().__init__(frames)
        self.width, self.diameter, self.bin_width = float(width), float(diameter), float(bin_width)
        self.smoothing, self.edge_fraction = float(smoothing), float(edge_fraction)
        self.n_bootstrap, self.block_factor, self.confidence, self.seed = n_bootstrap, block_factor, confidence, seed
        self._row_origin = 0.0
        self._from_rows = False

    @classmethod
    def from_row_counts(cls, counts, y_cm, width: float, *, row_origin: float = 0.0, **settings) -> "PackingProfile":
        """The same analysis fed with centre counts per row of d x d cells (e.g. LAMMPS fix ave/chunk).

        Parameters
        ----------
        counts : array_like
            Shape (n_frames, n_rows): centres in row j, which spans
            [row_origin + j d, row_origin + (j + 1) d) [-].
        y_cm : array_like
            Shape (n_frames,): the mean y of all centres in each frame [d].
        width : float
            Pipe width a [d].
        row_origin : float
            Lower edge of row 0 [d].
        **settings
            As for the constructor; there is no area profile (``results.area`` is None).
        """
        c = np.asarray(counts, dtype=np.float64)
        y = np.asarray(y_cm, dtype=np.float64)
        if c.ndim != 2 or not np.all(np.isfinite(c)) or np.any(c < 0):
            raise ParameterError("counts", f"array of shape {c.shape}", "a finite (n_frames, n_rows) array >= 0")
        if y.shape != (len(c),) or not np.all(np.isfinite(y)):
            raise ParameterError("y_cm", f"array of shape {y.shape}", f"{len(c)} finite values, one per frame")
        check_setting("row_origin", row_origin, "a finite number [d]", is_number)
        analysis = cls(list(zip(c, y)), width, **settings)
        analysis._row_origin, analysis._from_rows = float(row_origin), True
        return analysis

    @classmethod
    def from_insitu(cls, profile: pd.DataFrame, series: pd.DataFrame, width: float, **settings) -> "PackingProfile":
        """The analysis of a run's in-situ profile (``RunDirectory.profile()``: step, y, count).

        y_CM of each profile sample is the ``cm_y`` of the series (``RunDirectory.series()``)
        at the same step; rows absent from a sample hold no centre.  ``diameter`` (a setting)
        is the row height.
        """
        for name, table, needed in (("profile", profile, {"step", "y", "count"}), ("series", series, {"step", "cm_y"})):
            if not needed <= set(table.columns):
                raise ParameterError(name, f"DataFrame with columns {list(table.columns)}",
                                     "a DataFrame with columns " + ", ".join(sorted(needed)))
        if profile.empty:
            raise ParameterError("profile", "no rows", "at least one profile sample in the analysed window")
        d = float(settings.get("diameter", 1.0))
        rows = np.rint(profile["y"].to_numpy(np.float64) / d - 0.5).astype(np.int64)
        steps, sample = np.unique(profile["step"].to_numpy(), return_inverse=True)
        counts = np.zeros((len(steps), rows.max() - rows.min() + 1))
        np.add.at(counts, (sample, rows - rows.min()), profile["count"].to_numpy(np.float64))
        cm = series.drop_duplicates("step", keep="last").set_index("step")["cm_y"].reindex(steps)
        missing = steps[cm.isna().to_numpy()]
        if len(missing):
            raise ParameterError("series", f"no cm_y at steps {missing[:5].tolist()}",
                                 "a series sampled at every step of the profile")
        return cls.from_row_counts(counts, cm.to_numpy(), width, row_origin=rows.min() * d, **settings)

    # ----- per frame -------------------------------------------------------------------
    def _prepare(self) -> None:
        self._cells, self._area, self._y_cm, self._centre = [], [], [], []

    def _single_frame(self, frame) -> None:
        d, w = self.diameter, self.bin_width
        if self._from_rows:
            counts, y_cm = frame
            first = 0
        else:
            y = frame.positions[:, 1]
            if len(y) == 0:
                raise ParameterError("frames", f"frame at step {frame.step} with no atoms", "frames holding atoms")
            rows = np.floor(y / d).astype(np.int64)
            first = int(rows.min())
            counts, y_cm = np.bincount(rows - first).astype(np.float64), float(y.mean())
            self._area.append(self._area_bins(y - y_cm))
        occupied = np.flatnonzero(counts)
        if len(occupied) == 0:
            raise ParameterError("counts", f"an empty frame (number {len(self._y_cm)})", "frames holding centres")
        counts = counts[occupied[0]:occupied[-1] + 1]
        first += int(occupied[0])
        # the frame's step function in u = y - y_CM: rows of value count/(a/d), integrated at bin edges
        cell_edges = self._row_origin + (first + np.arange(len(counts) + 1)) * d - y_cm
        integral = np.concatenate([[0.0], np.cumsum(counts * d / (self.width / d))])
        m0 = int(math.floor(cell_edges[0] / w + 0.5))
        m1 = int(math.floor(cell_edges[-1] / w + 0.5))
        bin_edges = (m0 - 0.5 + np.arange(m1 - m0 + 2)) * w
        cells = np.diff(np.interp(bin_edges, cell_edges, integral)) / w
        self._cells.append((m0, cells))
        self._y_cm.append(y_cm)
        self._centre.append(cells[-m0] if m0 <= 0 < m0 + len(cells) else 0.0)

    def _area_bins(self, u: np.ndarray) -> tuple[int, np.ndarray]:
        """(first bin, area fraction per bin) of disks centred at offsets u [d]."""
        w, radius = self.bin_width, 0.5 * self.diameter
        first = np.floor((u - radius) / w + 0.5).astype(np.int64)
        span = int(math.ceil(self.diameter / w)) + 2
        edges = (first[:, None] - 0.5 + np.arange(span + 1)) * w
        areas = np.diff(disk_area_below(edges - u[:, None], radius), axis=1)
        m0 = int(first.min())
        index = (first[:, None] - m0 + np.arange(span)).ravel()
        return m0, np.bincount(index, weights=areas.ravel()) / (self.width * w)

    # ----- conclusion ------------------------------------------------------------------
    def _conclude(self) -> None:
        r = self.results
        n = len(self._y_cm)
        if n == 0:
            raise ParameterError("frames", "no frame", "at least one frame")
        r.n_frames, r.y_cm = n, np.array(self._y_cm)
        r.tau_int = max(integrated_autocorrelation_time(r.y_cm), integrated_autocorrelation_time(self._centre)) \
            if n >= 2 else 1.0
        r.block = block_length(r.tau_int, self.block_factor)
        r.cells = self._profile(self._cells)
        if self._from_rows:
            r.omit("area", "row counts hold no disk positions: the area profile needs frames")
        else:
            r.area = self._profile(self._area)

    def _lengths(self, offset, value) -> Results:
        return profile_sigma(offset, value, smoothing=self.smoothing, edge_fraction=self.edge_fraction)

    def _profile(self, per_frame: list[tuple[int, np.ndarray]]) -> Results:
        """Mean over frames, sigma and its bootstrap error of per-frame (first bin, values) profiles."""
        w = self.bin_width
        pad = int(math.ceil(KERNEL_TRUNCATE * self.smoothing / w)) + 2
        lo = min(m0 for m0, _ in per_frame) - pad
        hi = max(m0 + len(v) for m0, v in per_frame) + pad
        cumulative = np.zeros((len(per_frame) + 1, hi - lo))
        for i, (m0, values) in enumerate(per_frame):
            cumulative[i + 1, m0 - lo:m0 - lo + len(values)] = values
        np.cumsum(cumulative, axis=0, out=cumulative)
        n = len(per_frame)
        offset = (lo + np.arange(hi - lo)) * w
        mean = cumulative[-1] / n
        result = self._lengths(offset, mean)
        block = self.results.block
        replicates = np.full(self.n_bootstrap, np.nan)
        spread = np.full(len(offset), np.nan)
        if bootstrap_ready(n, block, self.n_bootstrap, "PackingProfile"):
            rng = np.random.default_rng(self.seed)
            profiles = np.empty((self.n_bootstrap, len(offset)))
            for i, starts in enumerate(moving_block_starts(n, block, self.n_bootstrap, rng)):
                profiles[i] = (cumulative[starts + block] - cumulative[starts]).sum(axis=0) / (len(starts) * block)
                replicates[i] = self._lengths(offset, profiles[i]).sigma
            spread = profiles.std(axis=0)
        result.offset, result.value, result.error = offset, mean, spread
        result.bin_width, result.smoothing = w, self.smoothing
        finite = replicates[np.isfinite(replicates)]
        result.sigma_error = float(finite.std()) if len(finite) > 1 else math.nan
        result.sigma_interval = percentile_interval(replicates, self.confidence)
        return result


# ----- rescaled lengths (paper, Fig. 4) ------------------------------------------------------

def rescaled_lengths(h, sigma, inelasticity, bed_height, *, diameter: float = 1.0,
                     h_error=None, sigma_error=None) -> Results:
    """e'b', h'/b'^2 and sigma'/b' (paper, Fig. 4), for scalars or arrays of runs.

    Parameters
    ----------
    h, sigma : float or array_like
        Flat-region and cluster lengths [d].
    inelasticity : float or array_like
        e' = 1 - e [-]; docs/model.md §2: the measured value is the one to report against.
    bed_height : float or array_like
        Initial bed height b [d].
    diameter : float
        Particle diameter d [d].
    h_error, sigma_error : float or array_like, optional
        Standard errors of h and sigma [d], propagated to the rescaled values.

    Returns
    -------
    Results
        ``eb`` [-], ``h_over_b2`` [-], ``sigma_over_b`` [-], and ``h_over_b2_error``,
        ``sigma_over_b_error`` [-] (None without input errors).
    """
    b = np.asarray(bed_height, dtype=np.float64) / diameter
    scale_h, scale_sigma = 1.0 / (diameter * b * b), 1.0 / (diameter * b)
    return Results(
        eb=np.asarray(inelasticity, dtype=np.float64) * b,
        h_over_b2=np.asarray(h, dtype=np.float64) * scale_h,
        sigma_over_b=np.asarray(sigma, dtype=np.float64) * scale_sigma,
        h_over_b2_error=None if h_error is None else np.asarray(h_error, dtype=np.float64) * scale_h,
        sigma_over_b_error=None if sigma_error is None else np.asarray(sigma_error, dtype=np.float64) * scale_sigma)

