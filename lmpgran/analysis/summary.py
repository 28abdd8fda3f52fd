"""The summary of one run's analysis (``summary.json``): every field with its unit and meaning, once.

:func:`lmpgran.analysis.run_analysis.analyze_run` writes exactly :data:`FIELDS`; sweeps
(:mod:`lmpgran.campaign.sweep`) and the reproduction (:mod:`lmpgran.paper.reproduce`) make
one table row per run of the tabulated fields with :func:`table_row`, so both tables have
the columns :data:`TABLE_COLUMNS`.  A field that could not be computed is None (NaN in a
table), the reason in the summary's ``not_computed``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from lmpgran.io.jsonfile import BOOL, NUMBER, TEXT, Kind, optional

#: version of the summary and of the settings that address it; part of every settings key.
#: 2: analysis/<settings key>/ per settings, e' an input, every field always present
#: 3: h and the flat region from the solid structure of the dump (flat_region.py); solid fraction,
#:    largest solid cluster, plateau and close-packed levels added; the profile-shape h and h_error gone
#: 4: structure_source; the solid structure from the in-situ structure.dat when a run has it
#: 5: flat_region is h >= 3 d (was 1 d: flat_region.MIN_FLAT_LENGTH's note)
#: 6: bistable from the two-state hidden Markov model (analysis/two_state.py), the dip test gone;
#:    dwell counts and intervals, occupancy, switching rate and the solid fraction in each state
#: 8: L's recurrence: period, the autocorrelation there and its Bartlett error (7, unreleased, without the error)
SCHEMA_VERSION = 8


@dataclass(frozen=True)
class SummaryField:
    """One entry of summary.json: its name, unit, meaning and how tables hold it.

    ``kind`` is "number" (one column), "text" (one column), "interval" (two numbers, columns
    <stem>_low and <stem>_high of a name <stem>_interval), "json" (a list, as JSON text) or
    "detail" (in summary.json only).
    """

    name: str
    unit: str
    meaning: str
    kind: str

    def columns(self) -> tuple[str, ...]:
        """The table columns of this field (none for a detail)."""
        if self.kind == "detail":
            return ()
        if self.kind == "interval":
            stem = self.name.removesuffix("_interval")
            return (stem + "_low", stem + "_high")
        return (self.name,)


FIELDS: tuple[SummaryField, ...] = (
    SummaryField("run_id", "-", "id of the analysed run", "detail"),
    SummaryField("settings", "-", "the settings the analysis was made with and is addressed by "
                 "(definition, discard, n_bootstrap, inelasticity, schema)", "detail"),
    SummaryField("analysis_dir", "-", "directory of this analysis relative to the run, analysis/<settings key>", "text"),
    SummaryField("definition", "-", "form of L: 'net' |sum x v_y|/N or 'printed' sum|x v_y|/N", "detail"),
    SummaryField("discard_time", "tau", "start of the analysed window (end of the transient unless set)", "number"),
    SummaryField("window", "tau", "first and last sample time analysed", "detail"),
    SummaryField("inelasticity_measured", "-", "e' given to the analysis, the LAMMPS head-on measurement "
                 "(restitution.cached_inelasticity); None: not given", "number"),
    SummaryField("inelasticity_closed_form", "-", "e' = 1 - exp(-pi eta / sqrt(2k - eta^2))", "detail"),
    SummaryField("state", "-", "'1D', '2D' or 'bistable' (dimension_state.classify_state)", "text"),
    SummaryField("state_reason", "-", "why the two-state model does not call the run bistable; '' when it does", "text"),
    SummaryField("separation", "-", "Ashman's D of the two-state model's states (bistable needs >= 2)", "number"),
    SummaryField("modes", "d^2/tau", "modes of the smoothed P(L) at the state's prominence", "detail"),
    SummaryField("peaks_of_P", "d^2/tau", "peaks of the smoothed P(L), ascending", "json"),
    SummaryField("gamma0", "tau^2/d^4", "half-normal fit of P(L) ~ exp(-gamma0 L^2)", "number"),
    SummaryField("gamma1", "tau/d^2", "exponential fit of P(L) ~ exp(-gamma1 L)", "number"),
    SummaryField("alpha", "-", "exponent of the generalised-normal fit P(L) ~ exp(-|L/s|^alpha)", "number"),
    SummaryField("alpha_interval", "-", "block-bootstrap confidence interval of alpha", "interval"),
    SummaryField("mean_cm_y", "d", "mean height of the centre of mass over the window", "number"),
    SummaryField("mean_L", "d^2/tau", "mean L over the window", "number"),
    SummaryField("dwells_low", "-", "complete dwells in the two-state model's low (1D) state", "number"),
    SummaryField("dwells_high", "-", "complete dwells in its high (2D) state", "number"),
    SummaryField("dwell_low_mean", "tau", "mean complete dwell in the low (1D) state; None without one", "number"),
    SummaryField("dwell_low_interval", "tau", "95 % bootstrap interval of dwell_low_mean (3 dwells or more)", "interval"),
    SummaryField("dwell_high_mean", "tau", "mean complete dwell in the high (2D) state; None without one", "number"),
    SummaryField("dwell_high_interval", "tau", "95 % bootstrap interval of dwell_high_mean (3 dwells or more)",
                 "interval"),
    SummaryField("occupancy_low", "-", "share of the window in the low (1D) state", "number"),
    SummaryField("occupancy_low_interval", "-", "95 % bootstrap interval of it over the complete dwells", "interval"),
    SummaryField("switching_rate", "1/tau", "changes of state per unit time", "number"),
    SummaryField("switching_rate_interval", "1/tau", "95 % Poisson interval of switching_rate", "interval"),
    SummaryField("period", "tau", "L's strongest recurrence: the lag of its autocorrelation's highest point in "
                 "the first positive lobe after the first zero (timeseries.dominant_period); None: none", "number"),
    SummaryField("period_autocorrelation", "-", "L's autocorrelation at that lag (a sine under as much white "
                 "noise: 0.5; red noise: about its error)", "number"),
    SummaryField("period_autocorrelation_error", "-", "Bartlett's standard error of period_autocorrelation",
                 "number"),
    SummaryField("profile_source", "-", "'in-situ' (profile.dat) or 'dump' (dump.lammpstrj); None: neither", "detail"),
    SummaryField("n_profile_frames", "-", "profile samples averaged", "detail"),
    SummaryField("sigma", "d", "cluster length: distance of the d x d profile's inflection points", "number"),
    SummaryField("sigma_error", "d", "bootstrap standard error of sigma", "number"),
    SummaryField("smoothing", "d", "Gaussian smoothing of the profile before sigma", "detail"),
    SummaryField("structure_source", "-", "'in-situ' (structure.dat, solid_profile.dat: LAMMPS's compute solid/atom) "
                 "or 'dump' (dump.lammpstrj through structure.py); None: neither", "text"),
    SummaryField("n_structure_frames", "-", "in-situ samples or dump frames of the window whose solid structure was "
                 "measured", "detail"),
    SummaryField("solid_fraction", "-", "time mean of the fraction of solid disks (structure.py: >= 3 contacts "
                 "coherent in psi6 or psi4)", "number"),
    SummaryField("solid_fraction_error", "-", "batch-means standard error of solid_fraction", "number"),
    SummaryField("solid_fraction_low", "-", "mean solid fraction of the samples in the low (1D) state", "number"),
    SummaryField("solid_fraction_high", "-", "mean solid fraction of the samples in the high (2D) state", "number"),
    SummaryField("solid_separation", "-", "Ashman's D of the solid fraction between the two-state model's states",
                 "number"),
    SummaryField("largest_solid_cluster", "-", "time mean of the disks in the largest cluster of touching solid "
                 "disks", "number"),
    SummaryField("h", "d", "flat-region length: integral of clip(2 phi - 1, 0, 1) over y - y_CM, phi the "
                 "time-averaged solid fraction of the disks crossing each height (in situ: of the d x d row holding "
                 "it; flat_region.py); 0 without solid",
                 "number"),
    SummaryField("flat_region", "-", "true when h >= MIN_FLAT_LENGTH = 3 d (about three close-packed rows)", "number"),
    SummaryField("plateau_level", "-", "d x d profile averaged over the flat region (weights clip(2 phi - 1, 0, 1)); "
                 "None without one", "number"),
    SummaryField("close_packed_level", "-", "d x d profile of a close-packed solid filling the pipe (10/9 at a = 9 d)",
                 "number"),
    SummaryField("eb", "-", "e'b' with the e' given; None without one", "number"),
    SummaryField("h_over_b2", "-", "h'/b'^2 (paper, Eq. 3) of the flat-region length h", "number"),
    SummaryField("sigma_over_b", "-", "sigma'/b' (paper, Eq. 4)", "number"),
    SummaryField("figures", "-", "PNG of each analysis, by name", "detail"),
    SummaryField("not_computed", "-", "why each field that is None was not computed, by name", "detail"),
)
#: the fields, by name
FIELD = {field.name: field for field in FIELDS}
#: the columns a table of runs has from their summaries
TABLE_COLUMNS: tuple[str, ...] = tuple(column for field in FIELDS for column in field.columns())
#: the unit of each numeric table column (text and JSON columns have none), for the tables' Parquet schemas
TABLE_UNITS: dict[str, str] = {column: field.unit for field in FIELDS if field.kind in ("number", "interval")
                               for column in field.columns()}

#: the value of a number field: a number or a boolean (flat_region), null where not computed
_NUMBER_OR_FLAG = Kind("a number, true, false or null", lambda v: v is None or NUMBER.test(v) or BOOL.test(v))
_INTERVAL = Kind("two numbers or nulls, or null",
                 lambda v: v is None or (isinstance(v, list) and len(v) == 2 and all(x is None or NUMBER.test(x)
                                                                                     for x in v)))
#: what summary.json must hold to be tabulated (:func:`lmpgran.io.jsonfile.read_json`'s schema)
SCHEMA = {field.name: {"number": _NUMBER_OR_FLAG, "text": optional(TEXT), "interval": _INTERVAL}[field.kind]
          for field in FIELDS if field.kind in ("number", "text", "interval")}


def table_row(summary: dict | None) -> dict:
    """The :data:`TABLE_COLUMNS` of one summary; NaN (None for texts) where a value is missing or None."""
    summary = summary or {}
    row = {}
    for field in FIELDS:
        value = summary.get(field.name)
        if field.kind == "number":
            row[field.name] = math.nan if value is None else value
        elif field.kind == "text":
            row[field.name] = value
        elif field.kind == "interval":
            low, high = value if value is not None else (None, None)
            row.update(zip(field.columns(), (math.nan if v is None else v for v in (low, high))))
        elif field.kind == "json":
            row[field.name] = None if value is None else json.dumps(value)
    return row
