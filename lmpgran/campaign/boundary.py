"""The phase diagram by search: the transition width a* of each (b, eta) of a study, bracketed
adaptively from the runs on disk (calibration, widths advanced in segments until decided, the
narrow pipe, replicates), locally or in Slurm waves; resumable at any moment.

How the search works, step by step, and the study directory's layout: docs/studies.md.

Units: lengths [d], eta [1/tau], g [d/tau^2], times [tau].
"""

from __future__ import annotations

import functools
import json
import math
import tomllib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from lmpgran.analysis.base import check_setting, is_number
from lmpgran.campaign import calibrate, crossing, store
from lmpgran.campaign.stopping import UNDECIDED, StoppingRule, Verdict, judge
from lmpgran.campaign.sweep import NAME
from lmpgran.campaign.executors import Executor, LocalWorkers, failed
from lmpgran.campaign.tasks import Pending, Task, advanced, planned
from lmpgran.errors import DirectoryBusyError, LmpgranError, ParameterError
from lmpgran.io.directories import locked
from lmpgran.io.jsonfile import NUMBER, Each, read_json, write_json
from lmpgran.lifecycle import cost, runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

STUDY_FILE, PLAN_FILE, RESULT_FILE, POINTS_FILE = store.STUDY_FILE, store.PLAN_FILE, store.BOUNDARY_FILE, store.POINTS_FILE
TABLE_FILE, LOCK_FILE = store.TABLE_FILE, store.STUDY_LOCK
#: bounds that keep a study's loops finite: probes per calibration, widths per round of a line,
#: seeds per bracket end (a replicate of each end per seed)
MAX_PROBES, MAX_PER_ROUND, MAX_REPLICATES = 100, 256, 100
#: the part of plan.json a study reads back
PLAN_SCHEMA = {"lines": Each({"g_start": NUMBER})}
#: what to do about a study file that cannot be read back
_FIX = "delete it and run the study again (its runs are kept and reused)"

@dataclass(frozen=True)
class Study:
    """What one adaptive study searches, and how (see the module notes).

    Attributes
    ----------
    name : str
        Directory name of the study.
    lines : tuple of (b [d], eta [1/tau])
        The (bed height, dissipation) pairs whose a* is searched.
    base : dict
        SimulationParams fields common to every run (k, sample_interval, restart_interval, ...).
    narrow_width : float
        Calibration pipe a [d].
    cm, cm_ratio : float or None
        The calibration rule (:class:`~lmpgran.campaign.calibrate.CmRule`): the target CM [d] at
        every b, or in units of b [-]; neither given: the paper's cm = 60.
    calibration_times : (float, float)
        Transient and averaged time of every probe [tau].
    calibration_tolerance : float
        Accepted relative misfit of the calibrated CM [-].
    max_probes : int
        Most probes per line.
    first_width : float
        First guess of a* in units of b [-] (paper: a* ~ sigma ~ 0.9 b').
    expand : float
        Factor by which the search steps down or up while one side is unknown [-].
    min_width, max_width : float
        Widths searched [d]; a line reaching either without crossing says a* lies beyond.
    width_step : float
        Widths are multiples of it [d].
    resolution, rel_resolution : float
        A bracket no wider than max(resolution, rel_resolution x its low end) is done [d], [-].
    per_round : int
        Widths per line per round (1: bisection).
    segment_time, cap_time : float
        Run time added between two judgements; a run's cap (its run_time) [tau].
    rule : StoppingRule
        When a run's state is decided.
    given_gravity : tuple of (b [d], eta [1/tau], g [d/tau^2])
        Lines whose g is given: they are not calibrated.
    narrow_runs : bool
        Also run each line's narrow pipe to ``cap_time`` (its h and sigma).
    replicates : int
        Seeds per end of a resolved bracket, the search's own included (1: none more): the line's
        2 (replicates - 1) runs with other seeds, placed where a*_0.5 is least known
        (:func:`replicate_runs`).
    """

    name: str
    lines: tuple[tuple[float, float], ...]
    base: dict = field(default_factory=dict)
    narrow_width: float = 9.0
    cm: float | None = None
    cm_ratio: float | None = None
    calibration_times: tuple[float, float] = (1000.0, 2000.0)
    calibration_tolerance: float = 0.05
    max_probes: int = 8
    first_width: float = 0.9
    expand: float = 1.5
    min_width: float = 3.0
    max_width: float = 200.0
    width_step: float = 1.0
    resolution: float = 1.0
    rel_resolution: float = 0.05
    per_round: int = 1
    segment_time: float = 1000.0
    cap_time: float = 11000.0
    rule: StoppingRule = field(default_factory=StoppingRule)
    given_gravity: tuple[tuple[float, float, float], ...] = ()
    narrow_runs: bool = False
    replicates: int = 1

    def __post_init__(self):
        def pair(v, first_ok, second_ok) -> bool:
            return len(v) == 2 and is_number(v[0]) and is_number(v[1]) and first_ok(v[0]) and second_ok(v[1])

        def whole(low: int, high: int):
            return lambda v: isinstance(v, int) and not isinstance(v, bool) and low <= v <= high

        check_setting("name", self.name, "at most 100 letters, digits and _ . + - (a directory name), starting "
                      "with a letter or digit", lambda v: isinstance(v, str) and NAME.fullmatch(v))
        check_setting("lines", self.lines, "a non-empty list of distinct [b, eta] pairs, both > 0",
                      lambda v: len(v) > 0 and all(pair(x, lambda b: b > 0, lambda eta: eta > 0) for x in v)
                      and len({tuple(x) for x in v}) == len(v))
        check_setting("calibration_times", self.calibration_times, "[transient >= 0, averaged > 0] [tau]",
                      lambda v: pair(v, lambda t: t >= 0, lambda t: t > 0))
        check_setting("base", self.base, "a table of SimulationParams fields", lambda v: isinstance(v, dict))
        object.__setattr__(self, "lines", tuple((float(b), float(eta)) for b, eta in self.lines))
        check_setting("given_gravity", self.given_gravity, "a list of [b, eta, g > 0] of lines of the study, "
                      "one g a line",
                      lambda v: all(len(x) == 3 and all(is_number(y) for y in x) and x[2] > 0
                                    and (float(x[0]), float(x[1])) in self.lines for x in v)
                      and len({(float(x[0]), float(x[1])) for x in v}) == len(v))
        object.__setattr__(self, "given_gravity", tuple((float(b), float(eta), float(g))
                                                        for b, eta, g in self.given_gravity))
        check_setting("narrow_runs", self.narrow_runs, "true or false", lambda v: isinstance(v, bool))
        object.__setattr__(self, "calibration_times", tuple(float(t) for t in self.calibration_times))
        rule = calibrate.CmRule(self.cm, self.cm_ratio)
        object.__setattr__(self, "cm", rule.cm)
        object.__setattr__(self, "cm_ratio", rule.cm_ratio)
        for name, accepted, ok in (
                ("narrow_width", "a number > 0 [d]", lambda v: is_number(v) and v > 0),
                ("calibration_tolerance", "a fraction in (0, 1)", lambda v: is_number(v) and 0 < v < 1),
                ("max_probes", f"a whole number in [2, {MAX_PROBES}]", whole(2, MAX_PROBES)),
                ("first_width", "a number > 0 [b]", lambda v: is_number(v) and v > 0),
                ("expand", "a factor > 1", lambda v: is_number(v) and v > 1),
                ("max_width", "a number > 0 [d]", lambda v: is_number(v) and v > 0),
                ("min_width", f"0 < min_width < max_width = {self.max_width} [d]",
                 lambda v: is_number(v) and 0 < v < self.max_width),
                ("width_step", f"in (0, min_width = {self.min_width}] [d]",
                 lambda v: is_number(v) and 0 < v <= self.min_width),
                ("resolution", f">= width_step = {self.width_step} [d]",
                 lambda v: is_number(v) and v >= self.width_step),
                ("rel_resolution", "a fraction in [0, 1)", lambda v: is_number(v) and 0 <= v < 1),
                ("per_round", f"a whole number in [1, {MAX_PER_ROUND}]", whole(1, MAX_PER_ROUND)),
                ("replicates", f"a whole number in [1, {MAX_REPLICATES}]", whole(1, MAX_REPLICATES)),
                ("segment_time", "a number > 0 [tau]", lambda v: is_number(v) and v > 0),
                ("cap_time", f">= the rule's transient_time + min_time = {self.rule.transient_time + self.rule.min_time}"
                             + " [tau]", lambda v: is_number(v) and v >= self.rule.transient_time + self.rule.min_time)):
            check_setting(name, getattr(self, name), accepted, ok)
        for b, eta in self.lines:                 # every run of the study must be a valid run
            rule.check_for(b)
            if self.narrow_width >= b:
                raise ParameterError("narrow_width", self.narrow_width, f"a width < b = {b:g} d (the calibration "
                                     "pipe is narrow: a << b)")
            self.point_params(b, eta, 1e-3, self.min_width)
            probe = self.calibration_base(b, eta, 1e-3)
            least = calibrate.MIN_SAMPLES * probe.sample_interval
            if self.calibration_times[1] < least:
                raise ParameterError("calibration_times", list(self.calibration_times),
                                     f"an averaged time >= {calibrate.MIN_SAMPLES} sample intervals = {least:g} tau")

    @classmethod
    def from_toml(cls, path: str | Path) -> Study:
        """A study file: top-level names as the attributes, ``[base]`` and ``[rule]`` tables."""
        try:
            data = tomllib.loads(Path(path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise LmpgranError(f"study file {path}: {exc}") from None
        rule = data.pop("rule", {})
        calibrate.CmRule.from_mapping(data)                # another spelling of the calibration rule is named
        for table, kind in ((data, cls), (rule if isinstance(rule, dict) else {}, StoppingRule)):
            known = {f.name for f in fields(kind)} - {"rule"}
            unknown = sorted(set(table) - known)
            if unknown:
                raise ParameterError(unknown[0], table[unknown[0]], "one of " + ", ".join(sorted(known)))
        check_setting("rule", rule, "a [rule] table of StoppingRule settings", lambda v: isinstance(v, dict))
        if "name" not in data or "lines" not in data:
            raise LmpgranError(f"study file {path}: 'name' and 'lines' are required")
        return cls(**data, rule=StoppingRule(**rule))

    def point_params(self, b: float, eta: float, gravity: float, width: float) -> SimulationParams:
        """The run of one width of a line, capped at ``cap_time``."""
        return SimulationParams.from_mapping({**self.base, "bed_height": b, "eta": eta, "gravity": gravity,
                                              "width": width, "run_time": self.cap_time})

    def calibration_base(self, b: float, eta: float, gravity: float) -> SimulationParams:
        """The narrow pipe of a line's calibration."""
        return SimulationParams.from_mapping({**self.base, "bed_height": b, "eta": eta, "gravity": gravity,
                                              "width": self.narrow_width, "dump_interval": 0.0})

    @property
    def cm_rule(self) -> calibrate.CmRule:
        return calibrate.CmRule(self.cm, self.cm_ratio)

    def gravity_of(self, b: float, eta: float) -> float | None:
        """The given g of a line [d/tau^2], None if the study calibrates it."""
        return next((g for b_, eta_, g in self.given_gravity if (b_, eta_) == (b, eta)), None)

    def snap(self, width: float) -> float:
        """``width`` [d] on the grid of width_step, inside [min_width, max_width]."""
        return min(self.max_width, max(self.min_width, round(width / self.width_step) * self.width_step))


# ----- one line: a deterministic replay of the search over what is on disk -------------------

@dataclass(frozen=True)
class WidthResult:
    """One width of a line: its run and the verdict on it."""

    width: float               # [d]
    run_id: str
    state: str                 # 1D, 2D, bistable or undecided (at the cap)
    run_time: float            # time the run was advanced to [tau]
    verdict: dict              # :class:`lmpgran.campaign.stopping.Verdict` as a dict
    atom_steps: float
    seed: int

    @property
    def window_start(self) -> float | None:
        """Where the judged window starts [tau]: the bed settled there; None where it never settled
        or the verdict was stored before the rule recorded it."""
        start = self.verdict.get("window_start")
        return float(start) if start is not None and math.isfinite(start) else None


@dataclass(frozen=True)
class LineResult:
    """The search of one (b, eta) so far."""

    bed_height: float
    eta: float
    gravity: float | None
    calibrated: bool
    widths: tuple[WidthResult, ...]      # by width (not the narrow pipe)
    a_star: tuple[float, float]          # widest 1D width, narrowest width not 1D [d] (0 / inf: none)
    done: bool
    note: str                            # how the line ended or why it waits
    pending: tuple[Task, ...] = ()       # what it needs next (empty when done)
    calibration: calibrate.Calibration | None = None     # None: g given, or not yet calibrated
    narrow: WidthResult | None = None    # the narrow pipe run to its cap (with narrow_runs)
    replicates: tuple[WidthResult, ...] = ()     # the bracket's ends with other seeds (with replicates > 1)

    @property
    def a_star_any_seed(self) -> tuple[float, float]:
        """The bracket of a* over every seed run [d]: a width where any seed is 2D or bistable is not
        1D (the paper's "2D not observed"); equal to ``a_star`` without replicates against it."""
        states = {w.width: w.state for w in self.widths}
        for r in self.replicates:            # 2D or bistable by any seed wins; a width only replicates measured counts too
            if states.get(r.width, UNDECIDED) == UNDECIDED or (r.state in ("2D", "bistable") and states[r.width] == "1D"):
                states[r.width] = r.state
        return bracket(states)

    @property
    def a_star_p(self) -> tuple[crossing.Crossing, ...]:
        """a*_p at :data:`lmpgran.campaign.crossing.LEVELS` from every decided verdict of every seed."""
        decided = [w for w in (*self.widths, *self.replicates) if w.state != UNDECIDED]
        widths = [w.width for w in decided]
        not_1d = [int(w.state != "1D") for w in decided]
        return tuple(crossing.crossing(widths, not_1d, level) for level in crossing.LEVELS)

    def to_json(self) -> dict:
        record = {name: getattr(self, name) for name in ("bed_height", "eta", "gravity", "calibrated", "a_star",
                                                         "a_star_any_seed", "done", "note")}
        return {**record, "a_star_p": [c.to_json() for c in self.a_star_p], "widths": [asdict(w) for w in self.widths],
                "narrow": None if self.narrow is None else asdict(self.narrow),
                "replicates": [asdict(w) for w in self.replicates],
                "replicates_against": [w.run_id for w in against_bracket(self.a_star, self.replicates)],
                "pending": [{"run_id": t.params.run_id, "kind": t.kind, "until": t.until} for t in self.pending]}


def _judged(study: Study, params: SimulationParams, run_dir: RunDirectory, reached: int, task: Task) -> WidthResult:
    """The rule's verdict on the whole series of a run that has reached step ``reached``.  A run
    that a worker starts to continue while it is read (the replay runs beside the workers) is
    pending as ``task``, not judged."""
    verdict = _verdict(str(run_dir.path), params, reached, study.rule, study.cm_rule.target(params.bed_height))
    if runner.reached_step(run_dir) != reached:
        raise Pending(task)
    return WidthResult(params.width, params.run_id, verdict.state, reached * params.time_step, verdict.to_dict(),
                       float(run_dir.manifest()["n_atoms"]) * reached, params.seed)


@functools.lru_cache(maxsize=4096)
def _verdict(path: str, params: SimulationParams, reached: int, rule: StoppingRule, target_cm: float) -> Verdict:
    """The rule's verdict on the series of the run at ``path`` as it stood at step ``reached``.  A run
    only grows, so one step reached is one series: the search replays every line after each task, and
    a run judged once is not judged again until it has advanced (each judgement fits the two-state
    model to the whole series, and its halves)."""
    run_dir = RunDirectory(path)
    series = run_dir.series()
    series = series[series["step"] <= reached]          # a worker may be appending to it
    return judge(series["time"].to_numpy(), series["L_net"].to_numpy(), rule, _solid_signal(run_dir, params, reached),
                 series["cm_y"].to_numpy(), target_cm)


def _solid_signal(run_dir: RunDirectory, params: SimulationParams, reached: int):
    """(times [tau], solid fractions [-]) of a run's in-situ structure up to step ``reached`` (a study
    whose base sets structure_interval), else None: the stopping rule then judges L_net alone."""
    if not params.structure_interval or not (run_dir / "structure.dat").exists():
        return None
    samples = run_dir.structure()
    samples = samples[samples["step"] <= reached]
    return samples["step"].to_numpy() * params.time_step, samples["n_solid"].to_numpy() / params.n_disks


def judge_width(study: Study, params: SimulationParams, runs_root: Path) -> WidthResult:
    """The verdict on a width's run at the step it has reached; raise Pending while undecided below its cap.

    A run is first advanced to the rule's transient_time + min_time, then by segment_time at a
    time; each judgement is of its whole series so far.
    """
    first = min(study.rule.transient_time + study.rule.min_time, study.cap_time)
    run_dir, reached = advanced(params, runs_root, first, "width")
    result = _judged(study, params, run_dir, reached, Task(params, str(runs_root), first, "width"))
    if result.verdict["decided"] or reached >= params.n_steps:
        return result
    raise Pending(Task(params, str(runs_root), result.run_time + study.segment_time, "width"))


def narrow_result(study: Study, params: SimulationParams, runs_root: Path) -> WidthResult:
    """The narrow pipe's run once it has reached its cap, with the rule's verdict on its whole
    series; raise Pending before."""
    run_dir, reached = advanced(params, runs_root / store.NARROW_RUNS, None, "narrow")
    return _judged(study, params, run_dir, reached, Task(params, str(runs_root / store.NARROW_RUNS), None, "narrow"))


def line_gravity(study: Study, b: float, eta: float, g_start: float, runs_root: Path) -> calibrate.Calibration:
    """The line's calibration, replayed over its cached probes; raise Pending for the next probe."""
    return calibrate.calibrate(study.calibration_base(b, eta, g_start), study.cm_rule.target(b), g_start,
                               *study.calibration_times, study.calibration_tolerance, study.max_probes,
                               runs_root / store.CALIBRATION_RUNS, advance=planned("calibration"))


def bracket(known: dict[float, str]) -> tuple[float, float]:
    """(widest 1D width below the narrowest 2D or bistable one, that width) [d]; 0 / inf when absent.

    Undecided widths count on neither side.
    """
    crossed = [a for a, state in known.items() if state in ("2D", "bistable")]
    high = min(crossed) if crossed else math.inf
    ones = [a for a, state in known.items() if state == "1D" and a < high]
    return (max(ones) if ones else 0.0), high


def next_widths(study: Study, b: float, known: dict[float, str]) -> tuple[list[float], str]:
    """(widths to measure next, note) of a line given the states of its widths; no widths: done."""
    if not known:
        return [study.snap(study.first_width * b)], "first guess"
    low, high = bracket(known)
    lowest, highest = min(known), max(known)
    if low == 0.0:
        step = study.snap(lowest / study.expand)
        if lowest <= study.min_width or step in known:
            return [], f"no 1D width down to {lowest:g} d" + (f": a* < {lowest:g} d" if high == lowest else "")
        return [step], "stepping down"
    if math.isinf(high):
        step = study.snap(highest * study.expand)
        if highest >= study.max_width or step in known:
            return [], f"no 2D or bistable width up to {highest:g} d" + (f": a* >= {highest:g} d" if low == highest else "")
        return [step], "stepping up"
    undecided = sorted(a for a, state in known.items() if state == UNDECIDED and low < a < high)
    inside = [low, *undecided, high]
    gaps = [(a, c) for a, c in zip(inside, inside[1:]) if c - a > max(study.resolution, study.rel_resolution * a)]
    done = "resolved" + (f"; undecided at {', '.join(f'{a:g}' for a in undecided)} d inside the bracket"
                         if undecided else "")
    if not gaps:
        return [], done
    a, c = max(gaps, key=lambda gap: gap[1] - gap[0])
    parts = study.per_round + 1
    new = sorted({study.snap(a + (c - a) * i / parts) for i in range(1, parts)} - set(known))
    new = [w for w in new if a < w < c]
    return (new, "narrowing") if new else ([], done + " (on the width grid)")


def search_line(study: Study, b: float, eta: float, g_start: float, runs_root: Path) -> LineResult:
    """Replay one line's search over the runs on disk: its result so far and the tasks it needs next."""
    found, gravity = None, study.gravity_of(b, eta)
    if gravity is None:
        try:
            found = line_gravity(study, b, eta, g_start, runs_root)
        except Pending as pending:
            return LineResult(b, eta, None, False, (), (0.0, math.inf), False, "calibrating", pending.tasks)
        gravity = found.gravity
    pending: list[Task] = []
    narrow = None
    if study.narrow_runs:
        try:
            narrow = narrow_result(study, study.point_params(b, eta, gravity, study.narrow_width), runs_root)
        except Pending as waiting:
            pending.extend(waiting.tasks)
    widths: dict[float, WidthResult] = {}
    measuring: list[Task] = []
    while not measuring:
        todo, note = next_widths(study, b, {a: w.state for a, w in widths.items()})
        if not todo:
            break
        for a in todo:
            try:
                widths[a] = judge_width(study, study.point_params(b, eta, gravity, a), runs_root)
            except Pending as waiting:
                measuring.extend(waiting.tasks)
        note = "measuring " + ", ".join(f"{t.params.width:g}" for t in measuring) + " d" if measuring else note
    a_star = bracket({a: w.state for a, w in widths.items()})
    replicates: list[WidthResult] = []
    if not measuring and study.replicates > 1 and 0 < a_star[0] and math.isfinite(a_star[1]):
        replicates, waiting = replicate_runs(study, b, eta, gravity, tuple(widths.values()), a_star, runs_root)
        note += "; " + replicates_note(a_star, replicates, waiting)
        measuring += waiting
    if pending and not measuring:
        note += f"; the narrow pipe ({study.narrow_width:g} d) runs to its cap"
    pending += measuring
    return LineResult(b, eta, gravity, found is None or found.converged, tuple(widths[a] for a in sorted(widths)),
                      a_star, not pending, note, tuple(pending), found, narrow, tuple(replicates))


def line_runs(study: Study, line: LineResult, runs_root: Path
              ) -> list[tuple[str, SimulationParams, RunDirectory, WidthResult]]:
    """(kind, params, run directory, result) of every run a line has judged so far: its narrow pipe
    ("narrow", at its cap), its widths ("width") and their other seeds ("replicate"), each decided
    or at its cap.  A judged run is final: the search asks no more of it."""
    judged = ([("narrow", line.narrow)] if line.narrow is not None else []) + \
        [("width", w) for w in line.widths] + [("replicate", r) for r in line.replicates]
    runs = []
    for kind, result in judged:
        params = study.point_params(line.bed_height, line.eta, line.gravity, result.width).replace(seed=result.seed)
        root = runs_root / store.NARROW_RUNS if kind == "narrow" else runs_root
        runs.append((kind, params, RunDirectory.for_params(params, root), result))
    return runs


def median_crossing(verdicts) -> crossing.Crossing:
    """a*_0.5 of the decided ones of ``verdicts`` (WidthResults of any seeds)."""
    decided = [w for w in verdicts if w.state != UNDECIDED]
    return crossing.crossing([w.width for w in decided], [int(w.state != "1D") for w in decided], 0.5)


def replicate_widths(study: Study, verdicts: list[WidthResult], a_star: tuple[float, float]) -> tuple[float, float]:
    """The two widths [d] where the next seeds go: the bracket's ends while every verdict is separated
    (every 1D width below every other), else the grid width nearest the current a*_0.5 and its
    neighbour on the side where a*_0.5's interval reaches further."""
    found = median_crossing(verdicts)
    if found.separated or not math.isfinite(found.estimate):
        return a_star
    nearest = study.snap(found.estimate)
    low, high = found.interval
    side = -1.0 if found.estimate - low > high - found.estimate else 1.0
    other = study.snap(nearest + side * study.width_step)
    if other == nearest:
        other = study.snap(nearest - side * study.width_step)
    return min(nearest, other), max(nearest, other)


def replicate_runs(study: Study, b: float, eta: float, gravity: float, widths: tuple[WidthResult, ...],
                   a_star: tuple[float, float], runs_root: Path) -> tuple[list[WidthResult], list[Task]]:
    """The line's 2 (replicates - 1) runs with seeds after the base seed, two a round, each round at
    :func:`replicate_widths` of the verdicts so far (the first round: the bracket's ends), each width's
    next seed; stopped early once a*_0.5's 95 % interval is no wider than the search's resolution.
    Returns (their results so far, by width and seed; the tasks of the round still running)."""
    results: list[WidthResult] = []
    budget = 2 * (study.replicates - 1)
    base = study.point_params(b, eta, gravity, a_star[0]).seed
    while len(results) < budget:
        median = median_crossing([*widths, *results])
        if not median.separated and \
                median.interval[1] - median.interval[0] <= max(study.resolution, study.rel_resolution * a_star[0]):
            break
        round_, waiting = [], []
        for a in replicate_widths(study, [*widths, *results], a_star)[: budget - len(results)]:
            seed = base + 1 + sum(r.width == a for r in results)
            try:
                round_.append(judge_width(study, study.point_params(b, eta, gravity, a).replace(seed=seed), runs_root))
            except Pending as pending:
                waiting.extend(pending.tasks)
        results += round_
        if waiting:
            return sorted(results, key=lambda r: (r.width, r.seed)), waiting
    return sorted(results, key=lambda r: (r.width, r.seed)), []


def against_bracket(a_star: tuple[float, float], replicates) -> list[WidthResult]:
    """The replicates that do not agree with the bracket: not 1D at its low end, or not 2D or bistable
    at its high end (an undecided one agrees with neither)."""
    expected = {a_star[0]: ("1D",), a_star[1]: ("2D", "bistable")}
    return [r for r in replicates if r.state not in expected.get(r.width, (r.state,))]


def replicates_note(a_star: tuple[float, float], replicates: list[WidthResult], waiting: list[Task]) -> str:
    """Whether the replicates judged so far agree with the bracket (:func:`against_bracket`), naming
    those that do not: "disagree" if one is decided the other way, else "undecided" (at its cap)."""
    if waiting:
        return f"replicates running ({len(waiting)})"
    against = against_bracket(a_star, replicates)
    if not against:
        return f"{len(replicates)} replicates agree"
    verdict = "disagree" if any(r.state != UNDECIDED for r in against) else "undecided"
    return f"replicates {verdict}: " + ", ".join(f"{r.width:g} d seed {r.seed} {r.state}" for r in against)


def monotonic(line: LineResult) -> bool:
    """No 1D width above a width that is not 1D."""
    high = line.a_star[1]
    return not any(w.state == "1D" and w.width > high for w in line.widths)


# ----- the study: plan, waves, progress, results ----------------------------------------------

def study_dir(study: Study, root: str | Path) -> Path:
    """``<root>/<study name>``: everything of one study."""
    return Path(root) / study.name


def line_key(b: float, eta: float) -> str:
    """Name of a line in plan.json, e.g. b20-eta2.8."""
    return f"b{b:g}-eta{eta:g}"


def plan(study: Study, root: str | Path) -> dict:
    """Write plan.json (:func:`planned_record`) and return it."""
    record = planned_record(study, root)
    directory = study_dir(study, root)
    directory.mkdir(parents=True, exist_ok=True)
    write_json(directory / PLAN_FILE, record)
    return record


def _stored_plan(directory: Path) -> dict:
    """plan.json's lines as stored (none before the first plan), checked."""
    path = directory / PLAN_FILE
    return read_json(path, _FIX, PLAN_SCHEMA)["lines"] if path.exists() else {}


def planned_record(study: Study, root: str | Path) -> dict:
    """plan.json's record: each line's first g (fixed once computed) and the estimated cost of the search.

    The estimate: per line, the probes a good first g needs (2) of the narrow pipe (none if g
    is given), the narrow pipe run to its cap (with ``narrow_runs``), and the widths of the
    search from the first guess to the resolution (two steps, then rounds of ``per_round``
    widths, each round dividing the bracket by per_round + 1), and 2 (replicates - 1) runs with other
    seeds, each run on average to the middle of [transient_time + min_time, cap_time].
    Also the **critical path** of each line: its probes and rounds one after another (and the
    replicates' rounds of two runs), each run on one core, at that mean length -- the wall time no
    number of cores can beat (the study's is that of its slowest line), in atom-steps.
    """
    directory = study_dir(study, root)
    stored = _stored_plan(directory)
    table = directory / TABLE_FILE
    lines, atom_steps = {}, 0.0
    for b, eta in study.lines:
        key = line_key(b, eta)
        g_start = study.gravity_of(b, eta) or stored.get(key, {}).get("g_start")
        if g_start is None:
            g_start = calibrate.gravity_guess(table, study.calibration_base(b, eta, 1e-3), study.cm_rule.target(b))
        probe = study.calibration_base(b, eta, g_start)
        a0 = study.snap(study.first_width * b)
        spread = a0 * (study.expand - 1) / max(study.resolution, study.rel_resolution * a0)
        rounds = 2 + math.ceil(math.log(max(2.0, spread)) / math.log(study.per_round + 1))
        widths = 2 + (rounds - 2) * study.per_round
        replicates = 2 * (study.replicates - 1)
        mean_time = 0.5 * (study.rule.transient_time + study.rule.min_time + study.cap_time)
        probes = 0 if study.gravity_of(b, eta) else 2
        probe_cost = probes * probe.n_disks * probe.steps(sum(study.calibration_times))
        width_cost = study.point_params(b, eta, g_start, a0).n_disks * probe.steps(mean_time)
        cost = (probe_cost + study.narrow_runs * probe.n_disks * probe.steps(study.cap_time)
                + (widths + replicates) * width_cost)
        lines[key] = {"bed_height": b, "eta": eta, "g_start": g_start, "first_width": a0,
                      "estimated_widths": widths, "estimated_rounds": rounds, "estimated_replicates": replicates,
                      "estimated_atom_steps": cost,
                      "critical_path_atom_steps": probe_cost + (rounds + study.replicates - 1) * width_cost}
        atom_steps += cost
    return {"study": study.name, "lines": lines, "estimated_atom_steps": atom_steps,
            "critical_path_atom_steps": max(line["critical_path_atom_steps"] for line in lines.values())}


def measured_throughput(directory: Path) -> float:
    """Median atom-steps/s of the study's finished run segments [1/s per core], else the assumed one."""
    return cost.measured_throughput(directory / store.RUNS_DIR)[0]


def replay(study: Study, root: str | Path, record: dict | None = None) -> list[LineResult]:
    """Every line's search over the runs on disk (nothing is run), from the first g of each line in
    ``record`` (default: plan.json's)."""
    directory = study_dir(study, root)
    stored = _stored_plan(directory) if record is None else record["lines"]
    return [search_line(study, b, eta, stored[line_key(b, eta)]["g_start"], directory / store.RUNS_DIR)
            for b, eta in study.lines]


def progress_text(lines: list[LineResult], running: set[str]) -> str:
    """One view of the whole study: per line its g, bracket, widths decided, running and pending."""
    rows = []
    for line in lines:
        g = "calibrating" if line.gravity is None else f"g = {line.gravity:.4g}"
        states = " ".join(f"{w.width:g}:{w.state}" for w in line.widths) or "-"
        judged = {w.width for w in line.widths}          # a pending run at a judged width is a replicate
        waiting = " ".join(f"{t.params.width:g}{' (narrow pipe)' if t.kind == 'narrow' else ''}"
                           f"{f' seed {t.params.seed}' if t.kind == 'width' and t.params.width in judged else ''}"
                           f"{'' if t.params.run_id in running else ' (queued)'}"
                           for t in line.pending if t.kind != "calibration")
        low, high = line.a_star
        rows.append(f"  b = {line.bed_height:g}, eta = {line.eta:g}: {g}; a* in [{low:g}, {high:g}); widths "
                    f"{states}" + (f"; running {waiting}" if waiting else "") + f"; {'done: ' if line.done else ''}"
                    f"{line.note}")
    return "\n".join(rows)


def line_inelasticity(study: Study, line: LineResult) -> float:
    """e' of a line, measured in LAMMPS at its runs' dt (cached per k, eta, dt, d) [-]."""
    from lmpgran.engines.lammps.restitution import cached_inelasticity

    return cached_inelasticity(study.point_params(line.bed_height, line.eta, 1e-3, study.narrow_width))


def write_results(study: Study, directory: Path, lines: list[LineResult]) -> Path:
    """boundary.json (per line also e' and e'b', for the phase diagram) and points.csv; returns the JSON's path."""
    import pandas as pd

    record = {"study": study.name, "lines": []}
    for line in lines:
        inelasticity = line_inelasticity(study, line)
        record["lines"].append({**line.to_json(), "monotonic": monotonic(line), "inelasticity": inelasticity,
                                "eb": inelasticity * line.bed_height / study.base.get("diameter", 1.0)})
    path = directory / RESULT_FILE
    write_json(path, record, default=float)
    rows = [{"bed_height": l.bed_height, "eta": l.eta, "gravity": l.gravity, "kind": kind, "width": w.width,
             "seed": w.seed, "state": w.state, "run_time": w.run_time, "run_id": w.run_id, "atom_steps": w.atom_steps,
             **{f"verdict_{k}": (json.dumps(v) if isinstance(v, (list, tuple)) else v) for k, v in w.verdict.items()}}
            for l in lines for kind, w in [*(("width", w) for w in l.widths), *([("narrow", l.narrow)] if l.narrow else []),
                                          *(("replicate", w) for w in l.replicates)]]
    pd.DataFrame(rows).to_csv(directory / POINTS_FILE, index=False)
    return path


def _calibrated_lines(directory: Path) -> set[tuple[float, float]]:
    """(b, eta) of every line in the study's calibration table (refused if it is not one)."""
    table = directory / TABLE_FILE
    if not (table.exists() and table.stat().st_size):
        return set()
    return {(float(r.bed_height), float(r.eta)) for r in calibrate.read_table(table).itertuples()}


def _record_calibrations(lines: list[LineResult], directory: Path) -> None:
    """Add every finished calibration to the study's table (once per line)."""
    table = directory / TABLE_FILE
    present = _calibrated_lines(directory)
    for line in lines:
        if line.calibration is not None and (line.bed_height, line.eta) not in present:
            calibrate.append_to_table(line.calibration, table)


def run_study(study: Study, root: str | Path = "studies", executor: Executor = LocalWorkers(2),
              say: Callable[[str], None] = print,
              judged: Callable[[SimulationParams, RunDirectory, WidthResult], None] | None = None,
              advance: set[tuple[float, float]] | None = None) -> list[LineResult]:
    """Run the study until every line is done (with ``advance``, every line of those (b [d], eta
    [1/tau]), the others' runs given only to workers those lines leave free, so that the study ends
    within one segment of those lines' end); returns the lines (also boundary.json).

    ``executor`` (:mod:`lmpgran.campaign.executors`) runs the tasks; local workers and job steps
    are given the next task as soon as one is free (the search replayed after every task that
    ends, so no core waits for a slow run of another line), Slurm waves all pending tasks at
    once, then a replay.  The progress view is printed whenever a line changes; timing.json
    gets one record per invocation (wall time, atom-steps per stage, tasks, waves).  ``judged``,
    if given, is called once an invocation with each run the search has judged (:func:`line_runs`:
    params, run directory, its result), as it is judged: e.g. to analyse it while the other runs go on.
    """
    directory = study_dir(study, root)
    directory.mkdir(parents=True, exist_ok=True)
    with study_lock(directory):
        return _run_locked(study, root, executor, say, directory, judged, advance)


def study_lock(directory: Path):
    """The lock of a study directory (:func:`lmpgran.io.directories.locked`): one process runs a study."""
    return locked(directory / LOCK_FILE, DirectoryBusyError(
        f"{directory}: the study is being run by another process; wait for it to end, or stop it"))


def _run_locked(study: Study, root: str | Path, executor: Executor, say: Callable[[str], None],
                directory: Path, judged: Callable[[SimulationParams, RunDirectory, WidthResult], None] | None,
                advance: set[tuple[float, float]] | None) -> list[LineResult]:
    """:func:`run_study` under the study's lock: every file read back first, then the study run."""
    timing = store.Timing(directory, executor.mode, executor.cores, _FIX,      # reads timing.json and every manifest
                          spent=lambda: spent_by_kind(directory / store.RUNS_DIR))
    record = planned_record(study, root)
    replay(study, root, record)                 # every file of the study read before anything is written
    _calibrated_lines(directory)
    (directory / STUDY_FILE).write_text(study_toml(study))
    write_json(directory / PLAN_FILE, record)
    throughput, cores = measured_throughput(directory), executor.cores
    say(f"study {study.name}: {len(study.lines)} lines, ~{record['estimated_atom_steps']:.3g} atom-steps, "
        + (f"~{record['estimated_atom_steps'] / throughput / cores / 3600:.2f} h on {cores} cores at "
           f"{throughput:.3g} atom-steps/s each; " if cores else f"at {throughput:.3g} atom-steps/s per core ")
        + "on any number of cores >= ~"
        f"{record['critical_path_atom_steps'] / throughput / 3600:.2f} h (the slowest line's critical path)")
    for key, line in record["lines"].items():
        say(f"  {key}: first g {line['g_start']:.4g}, first width {line['first_width']:g} d, "
            f"~{line['estimated_widths']} widths in ~{line['estimated_rounds']} rounds")
    shown, handed = None, set()

    def look(running: set[str]) -> list[Task]:
        nonlocal shown
        lines = replay(study, root)
        _record_calibrations(lines, directory)
        write_results(study, directory, lines)
        for line in lines if judged is not None else ():
            for _, params, run_dir, result in line_runs(study, line, directory / store.RUNS_DIR):
                if params.run_id not in handed:
                    judged(params, run_dir, result)
                    handed.add(params.run_id)
        view = progress_text(lines, running)
        if view != shown:
            spent = store.spent_atom_steps(directory / store.RUNS_DIR)
            say(f"{sum(line.done for line in lines)}/{len(lines)} lines done, {len(running)} runs given to the "
                f"workers, atom-steps {spent:.3g} spent of ~{max(record['estimated_atom_steps'], spent):.3g} planned\n{view}")
            shown = view
        look.lines = lines
        tasks = [task for line in lines for task in line.pending if task.params.run_id not in running]
        if advance is None:
            return tasks
        first = [line for line in lines if (line.bed_height, line.eta) in advance]
        if all(line.done for line in first):
            return []
        return sorted(tasks, key=lambda task: (task.params.bed_height, task.params.eta) not in advance)

    def done(task: Task, error: str | None) -> None:
        if error:
            raise failed(task, error, "fix it and run the study again to resume")
        timing.count(task.kind)

    with timing.stage("search"):
        executor.run(look, done, directory, say)
    return look.lines


def spent_by_kind(runs_root: Path) -> dict[str, float]:
    """Atom-steps integrated so far under a study's runs/, by kind of run: calibration, narrow, width [-]."""
    spent = {kind: store.spent_atom_steps(runs_root / directory)
             for kind, directory in (("calibration", store.CALIBRATION_RUNS), ("narrow", store.NARROW_RUNS))}
    return {**spent, "width": store.spent_atom_steps(runs_root) - sum(spent.values())}


def study_toml(study: Study) -> str:
    """The study as a study file (what from_toml reads): its settings, then [base] and [rule]."""
    data = asdict(study)              # cm or cm_ratio is None: the calibration rule's one name is written
    rule, base = data.pop("rule"), data.pop("base")
    return store.toml_text({**data, "base": base, "rule": rule})
