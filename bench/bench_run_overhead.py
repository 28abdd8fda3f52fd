"""Whole-process cost of ``lmpgran run`` against the bare LAMMPS binary on the same deck.

A (lmpgran): the environment's ``lmpgran run`` console script on the demo-sized case (a = 9 d,
   b = 30 d, 270 disks, eta = 1, g = 0.004, the default sampling) for ``--run-time`` tau
   (default 300, ~600000 steps), each time into a fresh runs root (a complete run directory is
   not run again): interpreter start, imports, deck and bed, in-process LAMMPS, status files,
   Parquet export, manifest and the printed report -- everything a user waits for.
B (lmp):     the in.lammps and bed.data that A just wrote, copied to a fresh directory and run by
   the wheel's LAMMPS binary itself (``lammps_env.lmp_binary()``, not its Python wrapper ``lmp``):
   ``lmp -in in.lammps -log none -screen none -nocite``.

A runs with Python's bytecode cache on, as after any ``pip install`` (pip byte-compiles the
package): PYTHONDONTWRITEBYTECODE is removed from its environment, and the untimed first run
writes the cache of an editable install.  With the variable set (this sandbox sets it) every
run compiled lmpgran's ~28 modules from source, 0.05-0.1 s of each run.

Both are timed by the wall clock around the subprocess, alternating (A B A B ...) after one
untimed pair (plugin build, disk cache).  Printed: per pair the wall and CPU times (children's
rusage) and whether A and B wrote byte-identical series.dat (they integrate the same
trajectory); then the median ratio A/B with its min/max and the fastest-run ratio, and the
fixed overhead median(A_i - B_i) [s].  Targets: ratio <= 1.1, overhead <= 0.3 s.

Also the start-up alone: ``lmpgran --version`` against ``python -c pass`` (the interpreter's own
start), alternating for ``--rounds`` rounds.  Target: ``lmpgran --version`` <= 10x.

Run: .venv/bin/python bench/bench_run_overhead.py [--pairs 7] [--run-time 300] [--rounds 7]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _ratios import report

from lmpgran.engines.lammps import lammps_env

TARGET_RATIO = 1.1
TARGET_OVERHEAD = 0.3       # [s]
TARGET_VERSION_RATIO = 10.0
#: the environment of lmpgran's processes: Python's bytecode cache on, as in an ordinary install
CACHED_BYTECODE = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
#: the demo's pipe and bed (lmpgran.cli.DEMO_PARAMS) with the default sampling
CASE = ["--width", "9", "--bed-height", "30", "--eta", "1", "--gravity", "0.004"]


def timed(command: list[str], **kwargs) -> tuple[float, float]:
    """Wall and CPU time [s] (user + system, children's rusage) of ``command``, which must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, **kwargs)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run_lmpgran(run_time: float, scratch: Path) -> tuple[float, float, Path]:
    """Wall and CPU time of ``lmpgran run`` into a fresh runs root, and the run directory it made."""
    runs_root = Path(tempfile.mkdtemp(prefix="lmpgran-", dir=scratch))
    lmpgran = str(Path(sys.executable).with_name("lmpgran"))
    wall, cpu = timed([lmpgran, "run", *CASE, "--run-time", f"{run_time:g}", "--runs-root", str(runs_root),
                       "--no-progress"], env=CACHED_BYTECODE)
    (run_dir,) = runs_root.iterdir()
    return wall, cpu, run_dir


def run_bare_lmp(run_dir: Path, scratch: Path) -> tuple[float, float, Path]:
    """Wall and CPU time of the LAMMPS binary on a copy of ``run_dir``'s deck and bed, and that copy."""
    work = Path(tempfile.mkdtemp(prefix="lmp-", dir=scratch))
    for name in ("in.lammps", "bed.data"):
        shutil.copy(run_dir / name, work)
    binary, env = lammps_env.lmp_binary()
    wall, cpu = timed(binary + ["-in", "in.lammps", "-log", "none", "-screen", "none", "-nocite"], cwd=work, env=env)
    return wall, cpu, work


def startup(rounds: int) -> None:
    """Print ``lmpgran --version`` against ``python -c pass``, whole processes in alternation."""
    commands = {"python -c pass": [sys.executable, "-c", "pass"],
                "lmpgran --version": [str(Path(sys.executable).with_name("lmpgran")), "--version"]}
    for command in commands.values():
        timed(command, env=CACHED_BYTECODE)             # untimed: disk cache, bytecode cache
    times = {label: [] for label in commands}
    for _ in range(rounds):
        for label, command in commands.items():
            times[label].append(timed(command, env=CACHED_BYTECODE)[0])
    for label, samples in times.items():
        print(f"{label:18s} median {statistics.median(samples):.3f} s (min {min(samples):.3f}, "
              f"max {max(samples):.3f}; {rounds} rounds)")
    report("lmpgran --version / python -c pass", times["lmpgran --version"], times["python -c pass"],
           TARGET_VERSION_RATIO)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=7, help="A/B pairs (default 7)")
    parser.add_argument("--run-time", type=float, default=300.0, help="simulated time per run [tau] (default 300)")
    parser.add_argument("--rounds", type=int, default=7, help="rounds of the start-up comparison (default 7)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="bench-run-overhead-") as tmp:
        scratch = Path(tmp)
        warm_dir = run_lmpgran(5.0, scratch)[2]         # untimed: plugin build, disk cache
        run_bare_lmp(warm_dir, scratch)
        walls_a, walls_b, cpus_a, cpus_b = [], [], [], []
        for pair in range(1, args.pairs + 1):
            wall_a, cpu_a, run_dir = run_lmpgran(args.run_time, scratch)
            wall_b, cpu_b, lmp_dir = run_bare_lmp(run_dir, scratch)
            same = (run_dir / "series.dat").read_bytes() == (lmp_dir / "series.dat").read_bytes()
            walls_a.append(wall_a)
            walls_b.append(wall_b)
            cpus_a.append(cpu_a)
            cpus_b.append(cpu_b)
            print(f"pair {pair}: lmpgran run {wall_a:6.3f} s (cpu {cpu_a:6.3f} s)   lmp {wall_b:6.3f} s "
                  f"(cpu {cpu_b:6.3f} s)   ratio {wall_a / wall_b:.3f}   overhead {wall_a - wall_b:6.3f} s   "
                  f"series.dat identical: {'yes' if same else 'NO'}", flush=True)
    report("lmpgran run / lmp, wall", walls_a, walls_b, TARGET_RATIO)
    report("lmpgran run / lmp, CPU ", cpus_a, cpus_b, TARGET_RATIO)
    overheads = [a - b for a, b in zip(walls_a, walls_b)]
    overhead = statistics.median(overheads)
    print(f"fixed overhead lmpgran run - lmp: median {overhead:.3f} s (min {min(overheads):.3f}, max "
          f"{max(overheads):.3f}), fastest runs {min(walls_a) - min(walls_b):.3f} s; target <= {TARGET_OVERHEAD:g} s: "
          f"{'met' if overhead <= TARGET_OVERHEAD else 'NOT met'}")
    startup(args.rounds)


if __name__ == "__main__":
    main()
