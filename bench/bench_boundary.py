"""The adaptive a* search against the grid it replaces, on a reduced case: cost and bracket.

Case: ``examples/boundary-reduced.toml`` (b' = 15, a = 9 d calibration, eta = 3 below and 9
above eta*, runs capped at 5000 tau).  Run in one invocation:

- **adaptive**: :func:`lmpgran.campaign.boundary.run_study` (calibration, bisection from
  a* ~ 0.9 b', each run stopped when its state is decided); its atom-steps are what its
  manifests say, calibration probes included;
- **grid**: at each line's calibrated g, every width of ``--widths`` (default the quick
  preset's widths up to 30 d) run to the cap in its own runs root (no run shared with the
  adaptive search) and judged by the same stopping rule on the whole run; its bracket is
  [widest 1D width, narrowest 2D or bistable width).  Its atom-steps are its runs' plus the
  same calibration.

Printed: per line both brackets and whether the adaptive one lies inside the grid's (they
"agree"), and the atom-steps and wall-time ratios adaptive / grid.  Target: atom-steps ratio
<= 0.5 with every line agreeing.

Run: .venv/bin/python bench/bench_boundary.py [--root DIR] [--workers 2] [--widths 5 9 12 17 20 24 30]

Measured (2 shared cores): atom-steps ratio 0.472, both lines agree (search [16, 17) and
[12, 13) d, grid [12, 17) d for both); bench/README.md has the output.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from lmpgran.campaign import boundary, stopping, store
from lmpgran.lifecycle import runner

STUDY_FILE = Path(__file__).resolve().parents[1] / "examples" / "boundary-reduced.toml"


def grid_run(task: tuple[dict, str]) -> tuple[float, str, float]:
    """Worker: one grid width run to its cap; (width, state, atom-steps)."""
    values, root = task
    from lmpgran.model.params import SimulationParams

    params = SimulationParams.from_mapping(values)
    run_dir = runner.run(params, root, progress=False).run_dir
    study = boundary.Study.from_toml(STUDY_FILE)
    series = run_dir.series()
    verdict = stopping.judge(series["time"].to_numpy(), series["L_net"].to_numpy(), study.rule)
    return params.width, verdict.state, float(params.n_disks * params.n_steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", type=Path, default=Path("bench-boundary"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--widths", type=float, nargs="+", default=[5.0, 9.0, 12.0, 17.0, 20.0, 24.0, 30.0])
    args = parser.parse_args()
    study = boundary.Study.from_toml(STUDY_FILE)

    started = time.perf_counter()
    lines = boundary.run_study(study, args.root / "adaptive", args.workers, say=lambda text: None)
    adaptive_wall = time.perf_counter() - started
    directory = boundary.study_dir(study, args.root / "adaptive")
    adaptive_steps = store.spent_atom_steps(directory / "runs")
    calibration_steps = store.spent_atom_steps(directory / "runs" / "calibration")

    tasks = [(study.point_params(line.bed_height, line.eta, line.gravity, width).to_dict(),
              str(args.root / "grid" / "runs")) for line in lines for width in args.widths]
    started = time.perf_counter()
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=context, max_tasks_per_child=1) as pool:
        results = list(pool.map(grid_run, tasks))
    grid_wall = time.perf_counter() - started
    grid_steps = calibration_steps + sum(r[2] for r in results)

    agree = True
    per_line = len(args.widths)
    for i, line in enumerate(lines):
        states = {w: s for w, s, _ in results[i * per_line:(i + 1) * per_line]}
        low, high = boundary.bracket(states)
        inside = low <= line.a_star[0] and line.a_star[1] <= high
        agree = agree and inside
        print(f"b = {line.bed_height:g}, eta = {line.eta:g}, g = {line.gravity:.4g}: adaptive a* in "
              f"[{line.a_star[0]:g}, {line.a_star[1]:g}) from {len(line.widths)} widths ({line.note}); grid a* in "
              f"[{low:g}, {high:g}) from {per_line} widths "
              + " ".join(f"{w:g}:{s}" for w, s in sorted(states.items()))
              + f"; {'agree' if inside else 'DISAGREE'}")
    ratio = adaptive_steps / grid_steps
    print(f"atom-steps: adaptive {adaptive_steps:.3g}, grid {grid_steps:.3g} (calibration {calibration_steps:.3g} "
          f"in both): ratio {ratio:.3f}; wall: adaptive {adaptive_wall:.0f} s, grid {grid_wall:.0f} s "
          f"(ratio {adaptive_wall / grid_wall:.3f}) on {args.workers} workers; target ratio <= 0.5 with every "
          f"line agreeing: {'met' if ratio <= 0.5 and agree else 'NOT met'}")


if __name__ == "__main__":
    main()
