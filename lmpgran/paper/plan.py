"""What a preset will cost, stage by stage, before anything runs (``lmpgran reproduce --plan``).

For each stage: its atom-steps (at most, where the stage's search can stop early), and its
*critical path*, the runs that must follow one another whatever the number of cores: each
stage's wall time on ``cores`` cores is at least the larger of (atom-steps / cores) and that
path, at the throughput the preset's runs measured (or the assumed one).  The stages run one
after another (a search's lines beside eta* before the long runs, its other lines after them).
Estimates follow the stages' own rules:

- eta*: at every b side by side, rounds of ``per_round`` etas; a point is two calibration
  probes, then its measured run (the held probe, transient + averaged time);
- calibrations: every (b, eta) side by side, two probes, then one run held to the run time
  ("at most": every probe and held run the stage allows);
- widths: the grid's points side by side (the longest one the path), or the search of a*
  (:func:`lmpgran.campaign.boundary.planned_record`: its rounds one after another);
- long runs (claim II): both ends of a*'s bracket on each side of eta*, side by side, with a*
  assumed at :data:`lmpgran.paper.long_runs.PLANNED_WIDTH_RATIO` b (the longest run the path).

Before the eta* stage has run, the sweep etas are taken from the middle of the start brackets.

Units: atom-steps [-], times [s].
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from lmpgran.campaign import boundary, calibrate
from lmpgran.errors import LmpgranError
from lmpgran.lifecycle import cost
from lmpgran.paper import long_runs, solid_transition

#: probes a calibration typically needs from the fit's first g before its held run (boundary's estimate too)
TYPICAL_PROBES = 2


def _sweep_etas(preset, directory: Path):
    """The preset with its sweep etas: the measured ones, else those of the start brackets' middles."""
    try:
        return preset.with_sweep_etas(solid_transition.stored_searches(preset, directory)), True
    except LmpgranError:
        guesses = {b: {"eta_bracket": (low, high)} for b, low, high in preset.transition.start_brackets}
        return preset.with_sweep_etas(guesses), False


def _chain(base, transient: float, average: float, held_to: float) -> float:
    """Atom-steps of TYPICAL_PROBES probes of ``base`` and one run of it held to ``held_to`` [tau]."""
    probe = cost.atom_steps(calibrate.probe_params(base, base.gravity, transient, average))
    return TYPICAL_PROBES * probe + cost.atom_steps(calibrate.probe_params(base, base.gravity, transient, average,
                                                                          held_to))


def transition_stage(preset) -> dict:
    """The eta* stage: atom-steps (typical and at most), and the critical path (the slowest b's rounds)."""
    settings = preset.transition
    typical, paths = 0.0, []
    for b, low, high in settings.start_brackets:
        base = solid_transition.search_base(preset, b, high)
        span = math.log(max(high / low, 1 + settings.rel_tolerance)) / math.log(1 + settings.rel_tolerance)
        sections = min(math.ceil(math.log(span) / math.log(settings.per_round + 1)),
                       math.ceil((settings.max_points - 2) / settings.per_round))
        chain = _chain(base, *settings.calibration_times, settings.transient_time + settings.average_time)
        typical += min(2 + sections * settings.per_round, settings.max_points) * chain
        paths.append((1 + sections) * chain)
    return {"atom_steps": typical, "most_atom_steps": solid_transition.most_atom_steps(preset),
            "critical_path_atom_steps": max(paths)}


def calibration_stage(preset) -> dict:
    """The calibrations of g: atom-steps (typical and at most), and the critical path (the slowest (b, eta)'s chain)."""
    chains = [_chain(preset.calibration_base(b, eta), preset.calibration_transient, preset.calibration_average,
                     preset.run_time) for b, eta in preset.sweep_keys()]
    return {"atom_steps": sum(chains), "most_atom_steps": preset.most_calibration_atom_steps(),
            "critical_path_atom_steps": max(chains)}


def widths_stage(preset, root: str | Path, per_round: int | None = None) -> dict:
    """The widths: the search of a* (its plan, at the preset's per_round unless given) for a preset with
    search settings, else the grid."""
    if preset.search is None:
        points = [cost.atom_steps(swept) for b, eta in preset.sweep_keys()
                  for swept in preset.sweep_at(b, eta, 1e-3).points]
        return {"atom_steps": sum(points), "most_atom_steps": sum(points), "critical_path_atom_steps": max(points)}
    gravities = {(b, eta): preset.calibration_base(b, eta).gravity for b, eta in preset.sweep_keys()}
    study = preset.search_study(gravities)
    if per_round is not None:
        study = replace(study, per_round=per_round)
    record = boundary.planned_record(study, Path(root) / preset.name)
    return {"atom_steps": record["estimated_atom_steps"], "most_atom_steps": None,
            "critical_path_atom_steps": record["critical_path_atom_steps"], "per_round": study.per_round}


def long_runs_stage(preset) -> dict:
    """Claim II's long runs: atom-steps (each run_time long; at most, max_run_time) and the critical
    path (the longest run at run_time)."""
    total, longest = long_runs.planned_atom_steps(preset)
    return {"atom_steps": total, "most_atom_steps": long_runs.planned_atom_steps(preset, longest=True)[0],
            "critical_path_atom_steps": longest}


def plan(preset, root: str | Path, cores: int) -> dict:
    """Every stage's atom-steps, critical path and wall time on ``cores`` cores [s] at the measured
    (or assumed) throughput, and the whole preset's."""
    directory = Path(root) / preset.name
    preset, measured_etas = _sweep_etas(preset, directory)
    rate, measured = cost.measured_throughput(directory)
    stages = {"transition": transition_stage(preset), "calibrations": calibration_stage(preset),
              "search" if preset.search is not None else "sweeps": widths_stage(preset, root)}
    if preset.long_runs is not None:
        stages["long runs"] = long_runs_stage(preset)
    if preset.search is not None:             # the search's rounds widened to the cores (per_round: widths per line)
        wide = max(1, min(boundary.MAX_PER_ROUND, cores // len(preset.sweep_keys())))
        if wide > preset.search.get("per_round", 1):
            stages["search, wider"] = widths_stage(preset, root, per_round=wide)
    for stage in stages.values():
        stage["wall_s"] = max(stage["atom_steps"] / cores, stage["critical_path_atom_steps"]) / rate
        stage["critical_path_s"] = stage["critical_path_atom_steps"] / rate
    chosen = [stage for name, stage in stages.items() if name != "search, wider"]
    return {"preset": preset.name, "cores": cores, "throughput": rate, "throughput_measured": measured,
            "sweep_etas_measured": measured_etas, "stages": stages,
            "wall_s": sum(s["wall_s"] for s in chosen), "critical_path_s": sum(s["critical_path_s"] for s in chosen)}


def plan_text(record: dict) -> str:
    """The plan as a table: per stage atom-steps (typical, at most), wall time on the cores, critical path."""
    rows = [f"plan of preset {record['preset']} on {record['cores']} cores at {record['throughput']:.3g} atom-steps/s "
            f"each ({'measured by earlier runs' if record['throughput_measured'] else 'assumed: no run measured yet'}); "
            f"sweep etas {'as measured' if record['sweep_etas_measured'] else 'from the start brackets (eta* not yet measured)'}",
            f"  {'stage':<15}{'atom-steps':>12}{'at most':>11}{'wall':>9}{'critical path':>15}"]
    for name, stage in record["stages"].items():
        most = "-" if stage["most_atom_steps"] is None else f"{stage['most_atom_steps']:.3g}"
        rows.append(f"  {name:<15}{stage['atom_steps']:>12.3g}{most:>11}{cost.duration_text(stage['wall_s']):>9}"
                    f"{cost.duration_text(stage['critical_path_s']):>15}")
    rows.append(f"  {'in all':<15}{'':>12}{'':>11}{cost.duration_text(record['wall_s']):>9}"
                f"{cost.duration_text(record['critical_path_s']):>15}")
    rows.append("  wall: the larger of atom-steps / cores and the critical path (the runs that follow one another "
                "whatever the cores); the stages run one after another.")
    if "search, wider" in record["stages"]:
        rows.append(f"  'search, wider': the same search with per_round = {record['stages']['search, wider']['per_round']} "
                    "widths per line per round, as the cores allow (not in the sum: the preset's per_round keeps its "
                    "runs, and so its cache, independent of the cores)")
    return "\n".join(rows)
