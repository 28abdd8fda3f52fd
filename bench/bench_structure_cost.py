"""Step-time cost of sampling the solid structure in situ (``structure_interval`` = 1 tau) against none.

The demo's case (a = 9 d, b = 30 d, 270 disks, eta = 1, g = 0.004) from its dense lattice bed: the
deck rendered with ``structure_interval = 1`` (compute solid/atom with its occasional neighbour
list, structure.dat and solid_profile.dat every ~2000 steps) and with 0, both with the default
in-situ series and row profile, run by ``lmp`` in alternation (with, without, with, ...) from the
same data file (its lattice bed) for ``--steps`` steps (default 100000, ~50 tau; 20000-step runs
are too short for a shared machine's noise).  The step time
of a run is its "Loop time" over its steps (start-up and setup excluded).  The ratios with /
without of each pair and their median are printed.  Target: <= 1.10.

Run: .venv/bin/python bench/bench_structure_cost.py [--pairs 10] [--steps 100000]

Measured (2 shared cores): median ratio 1.04 (pairs 0.79-1.34), fastest-run ratio 0.98.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
from pathlib import Path

from _ratios import report

from lmpgran.engines.lammps import deck, lammps_env, plugin
from lmpgran.model.bed import build_bed, write_data_file
from lmpgran.model.params import SimulationParams

TARGET = 1.10
LOOP_TIME = re.compile(r"^Loop time of (\S+) on 1 procs for (\d+) steps", re.MULTILINE)
DEMO = SimulationParams(width=9.0, bed_height=30.0, eta=1.0, gravity=0.004, run_time=3000.0, sample_interval=0.5,
                        restart_interval=250.0)


def step_time(params: SimulationParams, steps: int, plugin_file: Path, scratch: Path) -> float:
    """Seconds per step of ``steps`` steps of the deck of ``params`` run by lmp in a fresh directory."""
    work = Path(tempfile.mkdtemp(dir=scratch))
    write_data_file(build_bed(params), params, work / "bed.data")
    text = deck.split_run_command(deck.render_deck(params, plugin_file)) + f"run {steps}\n"
    (work / "in.lammps").write_text(text)
    command = [lammps_env.executable("lmp"), "-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite"]
    subprocess.run(command, cwd=work, check=True, stdout=subprocess.DEVNULL)
    (seconds, done), = LOOP_TIME.findall((work / "log.lammps").read_text())
    return float(seconds) / int(done)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=10, help="alternating pairs of runs")
    parser.add_argument("--steps", type=int, default=100000, help="steps of each run")
    args = parser.parse_args()
    plugin_file = plugin.ensure_wheel_plugin()
    with_structure = DEMO.replace(structure_interval=1.0)
    print(f"case: a = {DEMO.width:g} d, b = {DEMO.bed_height:g} d, {DEMO.n_disks} disks, dt = {DEMO.time_step:.4g} tau; "
          f"structure every {with_structure.structure_every} steps, {args.steps} steps per run")
    times_on, times_off = [], []
    with tempfile.TemporaryDirectory() as scratch:
        for _ in range(args.pairs):
            times_on.append(step_time(with_structure, args.steps, plugin_file, Path(scratch)))
            times_off.append(step_time(DEMO, args.steps, plugin_file, Path(scratch)))
    print(f"step time without {min(times_off) * 1e6:.2f} us, with {min(times_on) * 1e6:.2f} us (fastest runs)")
    report("structure every 1 tau / none", times_on, times_off, TARGET)


if __name__ == "__main__":
    main()
