"""Throughput of the rendered deck against LAMMPS settings that leave the physics alone.

Cases (as in bench_reference.py): a = 9 d, b = 30 d (270 disks) and a = 40 d, b = 50 d (2000
disks), each "fluid" (g = 0.003 after 10 tau from the lattice: the bed thrown up by the bottom)
and "dense" (g = 1.0 after 20 tau: a bed on the bottom, ~1-2 contacts per disk); "N~270-steady",
only when asked for, is the demo's bed (g = 0.004) after 1000 tau, its steady state.  The
warm-up is one run of the deck ending in ``write_data``; every timed run starts from that file.

Variants are text edits of the rendered deck or ways of starting it; "before" is the deck as it
was before the neighbour list was checked every ``neigh_every`` steps (``every 1``).  Each run is
the wheel's ``lmp`` in a fresh directory, alternating with the deck as rendered ("deck": deck V1
deck V2 ... per round).  Printed per case: the median atom-steps/s of the "Loop time", per
second of wall time and per second of CPU time in the loop (LAMMPS's "CPU use", all threads
and ranks: a busy shared machine disturbs it less), the median, min and max of the ratios
variant/deck within a round, the Pair/Neigh/Comm/Output/Modify/Other split (medians over the
runs), the neighbour-list builds of the first run, and the largest difference of its series.dat
(L, L_net, CM_y, KE, resets) from the deck's, relative to the column's rms: 0 or ~1e-12 is the
same trajectory; O(1) after ~1e4 steps in a dense bed is round-off amplified by the chaos.

``--statistics TAU``: instead of timing, one run of TAU of "deck" and of each variant per case,
and the steady means of CM_y, KE and L_net with batch-means errors (lmpgran.analysis.timeseries),
for variants that change the order of the force sums and hence the trajectory.

Run: .venv/bin/python bench/bench_lammps_settings.py [--steps 20000] [--rounds 3]
     [--cases N~270-fluid,...] [--variants before,omp-2,...] [--statistics TAU]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lmpgran.analysis.timeseries import steady_mean
from lmpgran.engines.lammps import deck, lammps_env, plugin
from lmpgran.model.bed import build_bed, write_data_file
from lmpgran.model.params import SimulationParams

#: (label, width [d], bed height [d], g [d/tau^2], warm-up [tau])
CASES = (("N~270-fluid", 9.0, 30.0, 0.003, 10.0), ("N~270-dense", 9.0, 30.0, 1.0, 20.0),
         ("N~2000-fluid", 40.0, 50.0, 0.003, 10.0), ("N~2000-dense", 40.0, 50.0, 1.0, 20.0),
         ("N~270-steady", 9.0, 30.0, 0.004, 1000.0))
DEFAULT_CASES = tuple(case[0] for case in CASES[:4])
NEIGHBOR = re.compile(r"^neighbor\s.*$", re.MULTILINE)
NEIGH_MODIFY = re.compile(r"^neigh_modify\s.*$", re.MULTILINE)
LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps", re.MULTILINE)
SECTION = re.compile(r"^(Pair|Neigh|Comm|Output|Modify|Other)\s*\|.*\|\s*(\S+)\s*$", re.MULTILINE)
CPU_USE = re.compile(r"^(\S+)% CPU use with (\d+) MPI tasks", re.MULTILINE)
BUILDS = re.compile(r"^Neighbor list builds = (\d+)\s*\nDangerous builds = (\d+)", re.MULTILINE)
SERIES_COLUMNS = ("L", "L_net", "CM_y", "KE", "resets")


@dataclass(frozen=True)
class Variant:
    """A way of running the deck: ``edits`` (regex, replacement) on its text, ``extra`` commands
    before its run, extra ``lmp`` arguments, MPI ranks and OpenMP threads."""
    edits: tuple[tuple[re.Pattern, str], ...] = ()
    extra: str = ""
    args: tuple[str, ...] = ()
    ranks: int = 1
    threads: int = 1


def _neighbor(skin: float = deck.NEIGHBOR_SKIN, every: int | str = "${neigh_every}") -> Variant:
    return Variant(edits=((NEIGHBOR, f"neighbor        {skin} bin"),
                          (NEIGH_MODIFY, f"neigh_modify    delay 0 every {every} check yes")))


OMP_2 = ("-sf", "omp", "-pk", "omp", "2")
VARIANTS = {
    "deck": Variant(),
    "before": _neighbor(every=1),
    "skin-0.1": _neighbor(0.1), "skin-0.2": _neighbor(0.2), "skin-0.5": _neighbor(0.5),
    "every-2": _neighbor(every=2), "every-10": _neighbor(every=10),
    "sort-off": Variant(extra="atom_modify sort 0 0.0"),
    "sort-100": Variant(extra="atom_modify sort 100 0.0"),
    "timer-full": Variant(extra="timer full"),
    "omp-1": Variant(args=("-sf", "omp", "-pk", "omp", "1")),
    "omp-2": Variant(args=OMP_2, threads=2),
    "mpi-2": Variant(ranks=2),
    "mpi-2-balance": Variant(ranks=2, extra="fix lb all balance 1000 1.1 shift y 10 1.05"),
}


@dataclass
class Timing:
    """One run: atom-steps per second of wall and of CPU time in the loop [1/s], the time split
    [% of the loop], neighbour builds (all, dangerous) and its series.dat rows."""
    rate: float
    cpu_rate: float
    split: dict[str, float] = field(default_factory=dict)
    builds: tuple[int, int] = (0, 0)
    series: np.ndarray | None = None


def _params(width: float, height: float, gravity: float, run_time: float) -> SimulationParams:
    return SimulationParams(width=width, bed_height=height, gravity=gravity, run_time=run_time,
                            sample_interval=0.05, restart_interval=run_time)


def _lmp_command(variant: Variant) -> tuple[list[str], dict]:
    binary, env = lammps_env.lmp_binary()
    env = dict(env or os.environ, OMP_NUM_THREADS=str(variant.threads))
    if variant.ranks > 1:
        binary = [lammps_env.executable("mpirun"), "-np", str(variant.ranks), *binary]
    return binary, env


def run_deck(text: str, data_file: Path, variant: Variant, scratch: Path, after: str = "") -> tuple[str, Path]:
    """Run deck ``text`` (its ``bed_file`` = ``data_file``) as ``variant``, then the commands
    ``after``, in a fresh directory; return the log's text and the directory."""
    for pattern, replacement in variant.edits:
        text, count = pattern.subn(replacement, text)
        if count != 1:
            raise RuntimeError(f"the rendered deck has {count} lines matching {pattern.pattern!r}, expected 1")
    text = f"{deck.split_run_command(text)}{variant.extra}\n{deck.RUN_COMMAND}\n{after}\n"
    work = Path(tempfile.mkdtemp(dir=scratch))
    (work / "in.lammps").write_text(text)
    binary, env = _lmp_command(variant)
    done = subprocess.run([*binary, "-in", "in.lammps", "-var", "bed_file", str(data_file), "-log", "log.lammps",
                           "-screen", "none", "-nocite", *variant.args], cwd=work, env=env,
                          stdout=subprocess.DEVNULL)
    log = (work / "log.lammps").read_text()
    if done.returncode:
        raise RuntimeError(f"lmp failed ({done.returncode}) in {work}; the log ends:\n{log[-1000:]}")
    return log, work


def warm_state(params: SimulationParams, plugin_file: Path, scratch: Path) -> Path:
    """Data file of the deck's state after ``params.run_time`` from the lattice bed."""
    write_data_file(build_bed(params), params, scratch / "lattice.data")
    run_deck(deck.render_deck(params, plugin_file), scratch / "lattice.data", VARIANTS["deck"], scratch,
             after=f"write_data {scratch / 'warm.data'} nocoeff")
    return scratch / "warm.data"


def timed_run(params: SimulationParams, data_file: Path, variant: Variant, plugin_file: Path,
              scratch: Path) -> Timing:
    """``params.n_steps`` steps of the deck from ``data_file`` as ``variant``."""
    log, work = run_deck(deck.render_deck(params, plugin_file), data_file, variant, scratch)
    loops = LOOP.findall(log)
    if len(loops) != 1:
        raise RuntimeError(f"expected one 'Loop time' line in {work / 'log.lammps'}, found {len(loops)}")
    seconds, _, steps = loops[0]
    rate = build_bed(params).n_atoms * int(steps) / float(seconds)
    cpu_use, ranks = CPU_USE.search(log).groups()          # per rank, all its threads
    table = log.split("MPI task timing breakdown")[1].split("\n\n")[0]     # not timer full's thread table
    builds = BUILDS.search(log)
    return Timing(rate=rate, cpu_rate=rate / (float(cpu_use) / 100.0 * int(ranks)),
                  split={name: float(percent) for name, percent in SECTION.findall(table)},
                  builds=(int(builds[1]), int(builds[2])) if builds else (0, 0),
                  series=np.loadtxt(work / "series.dat", ndmin=2))


def drift(series: np.ndarray, reference: np.ndarray) -> str:
    """Largest |difference| of each series.dat column relative to the reference's rms of it."""
    if series.shape != reference.shape:
        return f"shape {series.shape} != {reference.shape}"
    scale = np.sqrt(np.mean(reference[:, 1:] ** 2, axis=0))
    deviation = np.max(np.abs(series[:, 1:] - reference[:, 1:]), axis=0) / np.where(scale > 0, scale, 1.0)
    return " ".join(f"{name} {value:.1e}" for name, value in zip(SERIES_COLUMNS, deviation))


def _summary(values: list[float]) -> str:
    return f"{statistics.median(values):.3g} (min {min(values):.3g} max {max(values):.3g})"


def _case(label: str, plugin_file: Path, scratch: Path) -> tuple[tuple, Path]:
    """The case's (label, width, height, g, warm-up) and the data file of its warmed-up state."""
    case = next(case for case in CASES if case[0] == label)
    _, width, height, gravity, warmup = case
    case_dir = Path(tempfile.mkdtemp(prefix=label, dir=scratch))
    return case, warm_state(_params(width, height, gravity, warmup), plugin_file, case_dir)


def benchmark(label: str, names: list[str], steps: int, rounds: int, plugin_file: Path, scratch: Path) -> None:
    """Time ``names`` against the deck on one case, deck V1 deck V2 ... ``rounds`` times; print."""
    (_, width, height, gravity, warmup), data_file = _case(label, plugin_file, scratch)
    params = _params(width, height, gravity, steps * _params(width, height, gravity, warmup).time_step)
    pairs = {name: [] for name in names}                 # (deck run, variant run), one after the other
    for _ in range(rounds):
        for name in names:
            pairs[name].append(tuple(timed_run(params, data_file, VARIANTS[which], plugin_file, data_file.parent)
                                     for which in ("deck", name)))
    print(f"\n{label}: N = {build_bed(params).n_atoms}, {params.n_steps} steps from the state after {warmup:g} tau, "
          f"{rounds} rounds; atom-steps/s per second of wall | of CPU time in the loop; "
          f"neigh_every = {deck.neighbor_check_every(params)}")
    decks = [run for runs in pairs.values() for run, _ in runs]
    for name, runs in (("deck", [(run, run) for run in decks]), *pairs.items()):
        variant = [run for _, run in runs]
        line = f"  {name:14s} {_summary([run.rate for run in variant])} | {_summary([run.cpu_rate for run in variant])}"
        if name != "deck":
            line += (f"; / deck {_summary([run.rate / partner.rate for partner, run in runs])}"
                     f" | {_summary([run.cpu_rate / partner.cpu_rate for partner, run in runs])}")
        print(line)
        split = " ".join(f"{key} {statistics.median(run.split[key] for run in variant):4.1f}"
                         for key in variant[0].split)
        first = variant[0]
        print(f"  {'':14s} % {split} (medians); neighbour builds {first.builds[0]} (dangerous {first.builds[1]})")
        if name != "deck":
            print(f"  {'':14s} series.dat vs deck: {drift(first.series, decks[0].series)}")


def compare_statistics(label: str, names: list[str], run_time: float, plugin_file: Path, scratch: Path) -> None:
    """One run of ``run_time`` [tau] of the deck and of each of ``names`` on one case; print the
    steady means of CM_y, KE and L_net with batch-means errors."""
    (_, width, height, gravity, warmup), data_file = _case(label, plugin_file, scratch)
    params = _params(width, height, gravity, run_time)
    print(f"\n{label}: {params.n_steps} steps ({run_time:g} tau) from the state after {warmup:g} tau; "
          "steady mean +- batch-means error (MSER-5 transient cut)")
    means = {}
    for name in ("deck", *names):
        series = timed_run(params, data_file, VARIANTS[name], plugin_file, data_file.parent).series
        means[name] = {column: steady_mean(series[:, 1 + SERIES_COLUMNS.index(column)])
                       for column in ("CM_y", "KE", "L_net")}
        text = "  ".join(f"{column} {m.mean:.5g} +- {m.error:.2g}" for column, m in means[name].items())
        if name != "deck":
            text += "; (variant - deck)/error: " + " ".join(
                f"{(m.mean - means['deck'][column].mean) / np.hypot(m.error, means['deck'][column].error):+.2f}"
                for column, m in means[name].items())
        print(f"  {name:14s} {text}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps of every timed run (default 20000)")
    parser.add_argument("--rounds", type=int, default=3, help="alternations deck/variant (default 3)")
    parser.add_argument("--cases", default=",".join(DEFAULT_CASES),
                        help=f"comma-separated, of: {', '.join(case[0] for case in CASES)}")
    parser.add_argument("--variants", default="before", help=f"comma-separated, of: {', '.join(VARIANTS)}")
    parser.add_argument("--statistics", type=float, metavar="TAU",
                        help="compare steady means over runs of TAU instead of timing")
    args = parser.parse_args(argv)
    names = args.variants.split(",")
    labels = args.cases.split(",")
    unknown = [name for name in names if name not in VARIANTS] + [
        label for label in labels if label not in {case[0] for case in CASES}]
    if unknown or "deck" in names:
        parser.error(f"unknown cases or variants {unknown}, or 'deck' among the variants (it is the reference)")
    plugin_file = plugin.ensure_wheel_plugin()
    with tempfile.TemporaryDirectory(prefix="bench-lammps-settings-") as scratch:
        for label in labels:
            if args.statistics:
                compare_statistics(label, names, args.statistics, plugin_file, Path(scratch))
            else:
                benchmark(label, names, args.steps, args.rounds, plugin_file, Path(scratch))


if __name__ == "__main__":
    main()
