"""The ``lmpgran`` command: render, run, demo, plugin build.

Each command imports what it needs in its handler, so that ``lmpgran --version`` and
``lmpgran run`` load none of the analyses, matplotlib, pandas and scipy (tests/test_optional.py
checks it, bench/bench_run_overhead.py times it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from lmpgran import __version__, notes
from lmpgran.analysis.l_definitions import DEFAULT_DEFINITION, DEFINITIONS
from lmpgran.engines.lammps import plugin
from lmpgran.errors import LmpgranError, MissingDependencyError, ParameterError, RunDirectoryError
from lmpgran.io.jsonfile import write_json
from lmpgran.lifecycle.engine import ENGINES, make_engine
from lmpgran.model.params import SimulationParams, field_docs
from lmpgran.optional import require_extra

#: what ``lmpgran --help`` says of the tool
TOOL_DESCRIPTION = ("Simulate and analyse a strongly excited 2D granular bed in a pipe of width a, driven from "
                    "the bottom (Awazu's model): render and run LAMMPS decks, analyse a run's P(L), 1D/2D state, "
                    "packing profile and solid structure, search the phase diagram, and reproduce the paper.")
#: snapshots of ``lmpgran transition`` unless --dump-interval is given [tau]
TRANSITION_DUMP_INTERVAL = 10.0
#: the demo: a narrow pipe (a << b) at eta = 1, about a minute on one core; a dump every 10 tau
#: (~5 MB) for the solid structure and flat region of its analysis
DEMO_PARAMS = {"width": 9.0, "bed_height": 30.0, "eta": 1.0, "gravity": 0.004, "run_time": 3000.0,
               "sample_interval": 0.5, "restart_interval": 250.0, "dump_interval": 10.0}


def _add_param_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("model parameters (override the TOML file)")
    for name, unit, doc, default in field_docs():
        kind = int if name == "seed" else str if isinstance(default, str) else float
        default_text = "t_c/50" if default is None else default
        group.add_argument("--" + name.replace("_", "-"), dest=name, type=kind, default=None,
                           metavar=unit if unit != "-" else kind.__name__.upper(),
                           help=f"{doc} [{unit}] (default {default_text})")


def _params_from_args(args: argparse.Namespace, base: dict | None = None) -> SimulationParams:
    values = dict(base or {})
    if getattr(args, "params_file", None):
        values.update(SimulationParams.from_toml(args.params_file).to_dict())
    for name, *_ in field_docs():
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    return SimulationParams.from_mapping(values)


#: model-parameter flags a study command sets itself, with what sets them instead
OVERRIDDEN_FLAGS = {
    "calibrate": {"run_time": "--transient-time and --average-time (each probe runs their sum)",
                  "dump_interval": "nothing: probes write no dump", "profile_interval": "nothing: probes write no profile"},
    "transition": {"eta": "--eta-low and --eta-high (eta is searched)",
                   "run_time": "--transient-time and --average-time (each run lasts their sum)"},
}


def _refuse_overridden_flags(args: argparse.Namespace, command: str) -> None:
    """Refuse a model-parameter flag that ``command`` would replace, rather than ignore it."""
    for name, instead in OVERRIDDEN_FLAGS[command].items():
        if getattr(args, name) is not None:
            raise ParameterError("--" + name.replace("_", "-"), getattr(args, name),
                                 f"no value: '{command}' sets it from {instead}")


def _add_executor_options(parser) -> None:
    """--workers, --slurm, --partition, --time: what runs a study's runs (:func:`_executor`)."""
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="runs at a time on this machine, one core each (default 2; inside a Slurm allocation "
                             "every run is a job step, SLURM_NTASKS at a time)")
    parser.add_argument("--slurm", action="store_true",
                        help="run each round of runs as a Slurm job array (sbatch --wait) instead")
    parser.add_argument("--partition", default=None, help="with --slurm: the partition (default: the cluster's)")
    parser.add_argument("--time", dest="time_limit", default=None, metavar="HH:MM:SS",
                        help="with --slurm: time limit of each array task (default: the partition's)")


def _executor(args):
    """The executor of --slurm (job arrays), of the Slurm allocation this runs in (job steps), or of
    --workers local processes (lmpgran.campaign.executors)."""
    from lmpgran.campaign import executors

    if args.workers is not None:
        _check_option("--workers", args.workers, "a whole number >= 1", lambda v: v >= 1)
    if args.slurm:
        if args.workers is not None:
            raise ParameterError("--workers", args.workers, "no value with --slurm (the queue decides how many "
                                 "array tasks run at once)")
        return executors.SlurmWaves(_slurm_waves(args))
    steps = executors.JobSteps.of_allocation()
    if steps is None:
        return executors.LocalWorkers(args.workers or 2)
    if args.workers not in (None, steps.ntasks):
        raise ParameterError("--workers", args.workers, f"no value inside a Slurm allocation, or its SLURM_NTASKS = "
                             f"{steps.ntasks} (every run is a job step, as many at a time as the allocation has tasks)")
    print(f"lmpgran: note: inside Slurm allocation {os.environ['SLURM_JOB_ID']}: every run is a job step (srun), "
          f"{steps.ntasks} at a time", file=sys.stderr)
    return steps


def _add_cm_rule_options(parser: argparse.ArgumentParser) -> None:
    """--cm / --cm-ratio: the calibration rule (lmpgran.campaign.calibrate.CmRule); --target-cm is refused by name."""
    rule = parser.add_mutually_exclusive_group()
    rule.add_argument("--cm", type=float, default=None, metavar="d",
                      help="calibrate g to this CM_y [d] at every b (default 60, the paper's rule)")
    rule.add_argument("--cm-ratio", type=float, default=None, metavar="b",
                      help="or to CM_y = this x b (e.g. 2: the rule of lmpgran's studies before the paper's)")
    parser.add_argument("--target-cm", type=float, default=None, help=argparse.SUPPRESS)


def _cm_rule(args: argparse.Namespace):
    """The calibration rule of --cm / --cm-ratio, refusing the old spelling --target-cm by name."""
    from lmpgran.campaign.calibrate import CmRule

    if args.target_cm is not None:
        raise ParameterError("--target-cm", args.target_cm, "the calibration rule's own name: --cm D (the CM "
                             "in d at every b, the paper's 60) or --cm-ratio X (the CM in units of b)")
    return CmRule(args.cm, args.cm_ratio)


def _check_option(option: str, value, accepted: str, ok) -> None:
    """Refuse a command-line option, by its name, unless ``ok(value)``."""
    if not ok(value):
        raise ParameterError(option, value, accepted)


def _check_directory_option(option: str, path: Path | None) -> None:
    """Refuse, before anything is written, a directory option that is a file or cannot be created or written."""
    if path is None:
        return
    existing = next(p for p in (Path(path).absolute(), *Path(path).absolute().parents) if p.exists())
    if not existing.is_dir():
        raise ParameterError(option, str(path), f"a directory or a path where one can be made ({existing} is a file)")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ParameterError(option, str(path), f"a writable directory ({existing} is not writable)")


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs-root", default="runs", type=Path, metavar="DIR",
                        help="directory holding one sub-directory per run id (default runs)")
    parser.add_argument("--engine", choices=ENGINES, default="python",
                        help="python: the LAMMPS Python module in this process; lmp: the lmp executable; "
                             "reference: the NumPy reference simulator, into <run id>-reference (default python)")
    parser.add_argument("--np", dest="n_procs", type=int, default=1, metavar="N",
                        help="MPI ranks, with --engine lmp: mpirun -np N lmp (default 1)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_sweep_parser(commands) -> None:
    parser = commands.add_parser(
        "sweep", help="parameter sweeps: run locally, or export/submit/collect a Slurm job array",
        description="A sweep file (TOML) holds [base] parameters and a [grid] of lists; its points are their "
                    "Cartesian product, one run directory each. See docs/sweeps.md.")
    sub = parser.add_subparsers(dest="sweep_command", required=True)
    run = sub.add_parser("run", help="run every point not yet complete, in parallel worker processes",
                         description="Run the points of a sweep locally; complete points are skipped, interrupted "
                                     "ones resumed, failed ones recorded (they never stop the others).")
    run.add_argument("sweep_file", type=Path, help="TOML sweep file ([base], [grid], optional name)")
    run.add_argument("--sweeps-root", type=Path, default=Path("sweeps"), metavar="DIR",
                     help="directory of the sweep directories: <DIR>/<sweep name>/ (default sweeps)")
    run.add_argument("--runs-root", type=Path, default=None, metavar="DIR",
                     help="directory of the run directories (default <sweep directory>/runs)")
    run.add_argument("--workers", type=int, default=None, metavar="N",
                     help="points run at the same time, one core each (default: all cores)")
    run.add_argument("--engine", choices=ENGINES, default="python",
                     help="engine of every point, as for 'lmpgran run' (default python)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    export = sub.add_parser("export", help="write a self-contained Slurm job-array directory",
                            description="Write decks, beds, the plugin source with build_plugin.sh, submit.sbatch "
                                        "and README.txt into a directory to copy to a cluster.")
    export.add_argument("sweep_file", type=Path, help="TOML sweep file ([base], [grid], optional name)")
    export.add_argument("-o", "--output", type=Path, required=True, metavar="DIR", help="directory to write")
    export.add_argument("--lmp", default="lmp", metavar="COMMAND", help="LAMMPS executable on the cluster (default lmp)")
    export.add_argument("--plugin-path", default=None, metavar="PATH",
                        help="a plugin already built on the cluster (default: DIR/plugin/, built by build_plugin.sh)")
    export.add_argument("--mpi", dest="srun_mpi", default=None, metavar="TYPE",
                        help="srun --mpi type: pmi2 for MPICH (also the LAMMPS wheel's), pmix for Open MPI "
                             "(default: the cluster's MpiDefault)")
    export.add_argument("--ntasks", type=int, default=1, metavar="N", help="MPI ranks per point (default 1)")
    export.add_argument("--partition", default=None, help="Slurm partition (default: the cluster's default)")
    export.add_argument("--time", dest="time_limit", default=None, metavar="HH:MM:SS",
                        help="time limit of each array task (default: the partition's)")
    export.add_argument("--lmpgran", dest="lmpgran_command", default="lmpgran", metavar="COMMAND",
                        help="lmpgran on the cluster, which runs each point (default lmpgran)")
    submit = sub.add_parser("submit", help="sbatch an exported directory's job array (and wait for it)",
                            description="Submit DIR/submit.sbatch from DIR; by default wait until every task ended.")
    submit.add_argument("directory", type=Path, metavar="DIR", help="directory written by 'lmpgran sweep export'")
    submit.add_argument("--no-wait", action="store_true", help="return after submitting")
    collect = sub.add_parser("collect", help="summary table of an exported sweep's results",
                             description="Read what the array tasks left in DIR into DIR/sweep_summary.parquet "
                                         "and .csv.")
    collect.add_argument("directory", type=Path, metavar="DIR", help="directory written by 'lmpgran sweep export'")


def _print_sweep_summary(summary, directory: Path) -> int:
    from lmpgran.campaign import sweep

    counts = ", ".join(f"{n} {status}" for status, n in summary["status"].value_counts().items())
    print(f"{len(summary)} points: {counts}; summary: {directory / sweep.SUMMARY_CSV}")
    for row in summary[summary["status"] != "complete"].itertuples():
        print(f"  point {row.point} ({row.run_id}): {row.status}"
              + (f": {str(row.error).splitlines()[0]}" if isinstance(row.error, str) else ""))
    return 0 if (summary["status"] == "complete").all() else 1


def _sweep(args) -> int:
    from lmpgran.campaign import slurm, sweep

    if args.sweep_command == "run":
        swept = sweep.Sweep.from_toml(args.sweep_file)
        _check_directory_option("--sweeps-root", args.sweeps_root)
        _check_directory_option("--runs-root", args.runs_root)
        summary = sweep.run_sweep(swept, args.sweeps_root, args.runs_root, args.workers, args.engine,
                                  progress=False if args.no_progress else None, say=print)
        return _print_sweep_summary(summary, args.sweeps_root / swept.name)
    if args.sweep_command == "export":
        _check_directory_option("--output", args.output)
        directory = slurm.export_slurm(sweep.Sweep.from_toml(args.sweep_file), args.output, args.lmp,
                                       args.plugin_path, args.srun_mpi, args.ntasks, args.partition, args.time_limit,
                                       args.lmpgran_command)
        print(f"wrote {directory}; on the cluster: plugin/build_plugin.sh LAMMPS_SRC 'VERSION' && "
              f"sbatch {slurm.SBATCH_FILE} (see {directory / 'README.txt'})")
        return 0
    if args.sweep_command == "submit":
        job = slurm.submit(args.directory, wait=not args.no_wait)
        print(f"submitted job {job.job_id}")
        if job.exit_codes is None:
            return 0
        failed = {task: code for task, code in job.exit_codes.items() if code}
        print(f"{len(job.exit_codes)} tasks ended, {len(failed)} with a non-zero exit code {failed or ''}; "
              f"summary: lmpgran sweep collect {args.directory}")
        return 1 if failed else 0
    return _print_sweep_summary(slurm.collect(args.directory), args.directory)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lmpgran", description=TOOL_DESCRIPTION,
        epilog="Every command has its own --help with each option and its unit. Units: LAMMPS lj with m = 1 "
               "(lengths in d, times in tau).")
    parser.add_argument("--version", action="version", version=f"lmpgran {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)

    render = commands.add_parser("render", help="write deck, bed and params.json without running",
                                 description="Render the LAMMPS deck of one parameter set into a directory.")
    render.add_argument("params_file", nargs="?", type=Path, help="TOML file of parameters (name = value)")
    render.add_argument("-o", "--output", type=Path, metavar="DIR",
                        help="directory to write into (default runs/<run id>)")
    render.add_argument("--plugin-file", type=Path, metavar="PATH",
                        help="bottom/reset plugin the deck loads (default: build for the installed wheel)")
    _add_param_options(render)

    run = commands.add_parser("run", help="run one simulation (resumes an interrupted one)",
                              description="Run, resume, or find finished, the simulation of a parameter set, "
                                          "or of a run directory that holds a params.json (e.g. an exported "
                                          "sweep point).")
    run.add_argument("params_file", nargs="?", type=Path, metavar="PARAMS_OR_RUN_DIR",
                     help="TOML file of parameters (name = value), or a run directory")
    _add_run_options(run)
    run.add_argument("--until", type=float, default=None, metavar="TAU",
                     help="stop at this time, at the first restart checkpoint at or after it, and mark the run "
                          "stopped; running it again (with a later --until or none) continues it [tau]")
    run.add_argument("--plot", action="store_true",
                     help="also draw series.png, L(t), CM_y(t) and KE(t) (needs matplotlib; ~0.8 s more per run; "
                          "again on a complete run draws it if missing)")
    lmp = run.add_argument_group("the lmp engine elsewhere (e.g. a Slurm task)")
    lmp.add_argument("--lmp", dest="lmp_command", metavar="COMMAND",
                     help="the LAMMPS executable (default: the wheel's)")
    lmp.add_argument("--launcher", metavar="WORDS", help="put before it instead of mpirun, e.g. 'srun --mpi=pmi2 -n 4'")
    lmp.add_argument("--plugin-file", type=Path, metavar="PATH",
                     help="bottom/reset plugin built for that LAMMPS (default: build for the installed wheel)")
    _add_param_options(run)

    demo = commands.add_parser("demo", help="run a small built-in case (a = 9 d, b = 30 d, eta = 1)",
                               description="Run the built-in demo, about a minute on one core, and summarise it.")
    _add_run_options(demo)

    ana = commands.add_parser(
        "analyze", help="P(L), 1D/2D state, packing profile, h and sigma of a run",
        description="Analyse a finished run directory and write analysis/<settings key>/ into it: settings.json, "
                    "summary.json, Parquet tables and one PNG per analysis (analysis/index.json lists every "
                    "key). The transient is dropped first (MSER-5 on CM_y, at least 10 % of the run, or "
                    "--discard-time); e' is measured in LAMMPS once per k, eta, dt and d, and cached.")
    ana.add_argument("run_dir", type=Path, help="run directory (runs/<run id>)")
    ana.add_argument("--definition", choices=DEFINITIONS, default=DEFAULT_DEFINITION,
                     help="L = |sum x v_y|/N (net, default: the form that vanishes without convection) or "
                          "sum |x v_y|/N (printed in the paper)")
    ana.add_argument("--discard-time", type=float, default=None, metavar="tau",
                     help="start of the analysed window [tau] (default: end of the transient)")
    ana.add_argument("--bootstrap", type=int, default=200, metavar="N", help="bootstrap replicates (default 200)")

    cal = commands.add_parser(
        "calibrate", help="find g giving a target CM_y in a narrow pipe",
        description="Find the gravity g for which the steady CM_y of a narrow pipe (a << b; default a = 9 d) "
                    "matches the calibration rule (--cm, default 60 d at every b, as the paper does for each "
                    "(eta, b); or --cm-ratio x b). Every probe starts "
                    "from the lattice bed at rest and is an ordinary run under --runs-root (reused when repeated).")
    cal.add_argument("params_file", nargs="?", type=Path, help="TOML file of parameters (name = value)")
    _add_cm_rule_options(cal)
    cal.add_argument("--g-start", type=float, default=None, metavar="d/tau^2",
                     help="first probe's g [d/tau^2] (default: the gravity parameter)")
    cal.add_argument("--transient-time", type=float, default=1000.0, metavar="tau",
                     help="start of every probe never averaged [tau] (default 1000)")
    cal.add_argument("--average-time", type=float, default=2000.0, metavar="tau",
                     help="averaging window of every probe [tau] (default 2000)")
    cal.add_argument("--tolerance", type=float, default=0.02, metavar="FRACTION",
                     help="accept |CM - target| <= tolerance * target, or within 2 standard errors (default 0.02)")
    cal.add_argument("--max-probes", type=int, default=12, metavar="N", help="most probes to run (default 12)")
    cal.add_argument("--hold-time", type=float, default=None, metavar="tau",
                     help="the g found must also give the target CM averaged from --transient-time to this time: "
                          "the chosen probe is continued to it and g corrected on the continued runs (default: "
                          "the probe window only)")
    cal.add_argument("--runs-root", type=Path, default=Path("runs/calibration"), metavar="DIR",
                     help="where the probe runs go (default runs/calibration)")
    cal.add_argument("--table", type=Path, default=Path("runs/calibrations.csv"), metavar="CSV",
                     help="calibration table the result is added to (default runs/calibrations.csv)")
    _add_param_options(cal)

    tr = commands.add_parser(
        "transition", help="locate eta* and (e'b')* where the narrow pipe's solid structure appears",
        description="Bracket the critical dissipation eta* of a narrow pipe (default a = 9 d): at every eta, g "
                    "is calibrated to the rule's CM (--cm, default the paper's 60 d; or --cm-ratio), the pipe is run "
                    "with dumps, and its solid structure gives the flat-region length h. The bracket [eta-low, "
                    "eta-high] is widened until its ends differ, then k-sected in log eta (--workers points "
                    "per round). Everything is cached: the same command again reuses every run.")
    tr.add_argument("params_file", nargs="?", type=Path, help="TOML file of parameters (name = value)")
    tr.add_argument("--eta-low", type=float, default=0.5, metavar="1/tau", help="lower end of the start (0.5)")
    tr.add_argument("--eta-high", type=float, default=4.0, metavar="1/tau", help="upper end of the start (4)")
    _add_cm_rule_options(tr)
    tr.add_argument("--rel-tolerance", type=float, default=0.1, metavar="FRACTION",
                    help="stop when eta_high / eta_low <= 1 + this (default 0.1)")
    tr.add_argument("--max-points", type=int, default=12, metavar="N", help="most etas measured (default 12)")
    tr.add_argument("--transient-time", type=float, default=1000.0, metavar="tau",
                    help="start of every run never averaged [tau] (default 1000)")
    tr.add_argument("--average-time", type=float, default=2000.0, metavar="tau",
                    help="averaged part of every measured run [tau] (default 2000); the chosen calibration probe "
                         "is continued over the measured run and g corrected until that run's CM is on target")
    tr.add_argument("--probe-times", type=float, nargs=2, default=None, metavar=("TRANSIENT", "AVERAGE"),
                    help="each calibration probe's transient and averaged window [tau] (default 1000 2000)")
    tr.add_argument("--min-flat-length", type=float, default=None, metavar="d",
                    help="least h of a flat region [d] (default 3: about three close-packed rows)")
    tr.add_argument("--flat-by", choices=("solid", "profile", "packed"), default="solid",
                    help="what decides a flat region, >= --min-flat-length long: the solid-order h (default); the "
                         "plateau of the d x d profile (within 10 %% of its maximum, slope under 5 %% of it per d); "
                         "packed: that plateau denser than random close packing too (>= 0.926 of the close-packed level)")
    tr.add_argument("--from-start", action="store_true",
                    help="average every snapshot and the CM from t = 0, no transient cut (what a run averaged from "
                         "its start bed shows; the same runs, a variant of the sensitivity study)")
    tr.add_argument("--seeds", type=int, default=1, metavar="N",
                    help="runs per eta, seeds --seed .. --seed + N - 1, their snapshots pooled (default 1)")
    tr.add_argument("--root", type=Path, default=Path("transition"), metavar="DIR",
                    help="runs under DIR/runs, results under DIR/<b, k, a, CM, averaged time> (default transition)")
    _add_executor_options(tr)
    _add_param_options(tr)

    bd = commands.add_parser(
        "boundary", help="the phase diagram by search: bracket a* of each (b, eta) of a study file",
        description="For each (b, eta) line of a study file: calibrate g (to the study's cm, default the paper's 60 d, or cm_ratio x b; from a fit "
                    "through the study's calibrations), then bisect the width between a 1D run and a 2D or "
                    "bistable one from a* ~ first_width b, each run advanced in segments only until its state "
                    "is decided (or its cap: undecided). Prints the plan and its cost first, one progress view "
                    "per wave; writes boundary.json, points.csv and timing.json. Interrupted, the same command "
                    "resumes. Study files: examples/boundary-*.toml.")
    bd.add_argument("study_file", type=Path, help="TOML study file (lines = [[b, eta], ...], [base], [rule])")
    bd.add_argument("--root", type=Path, default=Path("studies"), metavar="DIR",
                    help="the study goes to DIR/<name>/ (default studies)")
    bd.add_argument("--plan", action="store_true", help="print the plan and its estimated cost, run nothing")
    _add_executor_options(bd)

    xc = commands.add_parser(
        "crosscheck", help="compare LAMMPS with the NumPy reference simulator",
        description="Cross-check LAMMPS against the independent NumPy reference on one parameter set: contact "
                    "forces of random overlapping configurations, trajectories from one identical state, and "
                    "the statistics (mean CM_y, mean L, P(L)) of independent runs with different seeds.")
    xc.add_argument("params_file", nargs="?", type=Path, help="TOML file of parameters (name = value)")
    xc.add_argument("--configs", type=int, default=20, metavar="N", help="random configurations for forces (default 20)")
    xc.add_argument("--steps", type=int, default=2000, metavar="N", help="steps of the trajectory comparison (default 2000)")
    xc.add_argument("--seeds", type=int, default=2, metavar="N",
                    help="independent runs per engine for the statistics (default 2; 0 skips them)")
    xc.add_argument("--discard-time", type=float, default=None, metavar="tau",
                    help="transient dropped from each run of the statistics [tau] (default: a quarter of run_time)")
    xc.add_argument("--output", type=Path, default=Path("runs/crosscheck"), metavar="DIR",
                    help="directory for the runs of the statistics and the report (default runs/crosscheck)")
    _add_param_options(xc)

    rep = commands.add_parser(
        "reproduce", help="reproduce the paper: calibrations, sweeps, analyses, Figs. 1-7 and a report",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="""Reproduce Awazu's paper at one of three scales, into ROOT/<preset>/ (report.md, figures/).

Every preset first locates eta* (where the narrow pipe's solid structure appears) at a = 9 d
(smoke: 5 d), g calibrated to the paper's CM = 60 d (smoke: 0.75 b), then measures the widths at 0.5, 0.8, 1.25 and 2 x the
measured eta* (smoke: 0.5 and 2): a grid of widths (smoke, quick) or a search of a* (full).
For claim II (coexistence) the two ends of a*'s bracket at the eta just below and just above
eta* are then run again for far longer and cut into 1D and 2D dwells by a two-state model.

  --smoke   pipeline check, a few minutes: b' = 10, two eta, two widths, 120 tau runs (long: 240)
  --quick   under an hour on 2 cores (--plan): b' = 15 (half the paper's bed): eta* searched with
            1000 + 8000 tau runs, then 8 widths 5-40 d, 5000 tau runs (long runs: 1.5e4 tau)
  --full    the paper's study (b' = 20, 30, 40; eta* at each; four eta; CM = 60 d; runs capped at
            1.1e4 tau; long runs of 5e4 tau at b' = 20 and 30).  Here (or with --slurm, in waves
            of job arrays) a* of each (b, eta) is searched to 1 d, each run stopped once its state
            is decided (lmpgran boundary): --plan gives each stage's cost.  Or the brute-force grid of
            22 widths up to 5b' (tens of core-hours), for a cluster:
              lmpgran reproduce --full --export DIR    locate eta* and calibrate g here, then
                                                       write one Slurm job array per (b, eta)
                                                       into DIR with DIR/submit_all.sh
              (copy DIR to the cluster, build the plugin, run DIR/submit_all.sh, copy DIR back)
              lmpgran reproduce --full --collect DIR   read the outputs back, analyse, draw, report

Everything is resumable: transition points, calibration probes and sweep points are runs cached
by run id, so the same command again skips what is done and resumes what was interrupted.
--report-only redraws the figures and rewrites the report from the stored analyses without
running anything; it refuses while a run is missing, unfinished or has no readable analysis,
unless --allow-missing is given (the report then lists them and the claims that lost each).
One process at a time works in a preset directory.""")
    which = rep.add_mutually_exclusive_group(required=True)
    for name in ("smoke", "quick", "full"):
        which.add_argument("--" + name, dest="preset", action="store_const", const=name,
                           help=f"the {name} preset (see above)")
    action = rep.add_mutually_exclusive_group()
    action.add_argument("--report-only", action="store_true",
                        help="figures and report from stored results; nothing is run or analysed")
    action.add_argument("--export", type=Path, metavar="DIR", help="--full: calibrate, then write the job arrays to DIR")
    action.add_argument("--collect", type=Path, metavar="DIR", help="--full: collect DIR's outputs, analyse, report")
    action.add_argument("--slurm", action="store_true",
                        help="run the runs of every stage (eta*, calibrations, sweeps or search) as Slurm job arrays, "
                             "one wave at a time (this machine only plans and analyses)")
    action.add_argument("--plan", action="store_true",
                        help="print each stage's atom-steps, wall time on --workers cores (or the allocation's "
                             "tasks) and critical path; run and write nothing")
    rep.add_argument("--allow-missing", action="store_true",
                     help="--report-only: report without the runs that are missing, unfinished or not analysed, "
                          "saying which claims lost which runs")
    rep.add_argument("--root", type=Path, default=Path("reproduce"), metavar="DIR",
                     help="directory of the preset directories (default reproduce)")
    rep.add_argument("--workers", type=int, default=None, metavar="N",
                     help="runs at a time on this machine, one core each (default 2; inside a Slurm allocation "
                          "every run is a job step, SLURM_NTASKS at a time); with --plan, the cores planned for")
    rep.add_argument("--lmp", default="lmp", metavar="COMMAND", help="--export: LAMMPS executable on the cluster")
    rep.add_argument("--mpi", dest="srun_mpi", default="pmi2", metavar="TYPE",
                     help="--export: srun --mpi type (default pmi2, for MPICH; pmix for Open MPI)")
    rep.add_argument("--partition", default=None, help="--export, --slurm: Slurm partition")
    rep.add_argument("--time", dest="time_limit", default="04:00:00", metavar="HH:MM:SS",
                     help="--export, --slurm: time limit of each array task (default 04:00:00: the longest "
                          "grid run, a' = 200 at b' = 40, takes ~2.5 h at 2e7 atom-steps/s)")
    rep.add_argument("--no-progress", action="store_true", help="no progress bars")

    runs = commands.add_parser(
        "runs", help="list the runs under a directory: status, key parameters, time done, state",
        description="List every run directory under ROOT (searched below; each holds a params.json): its id, "
                    "status, width, bed_height, eta, k, gravity, seed, run_time, the time done [tau] and the "
                    "1D/2D state of its latest analysis. Directories that cannot be read are listed as "
                    "unreadable with the reason. From Python: lmpgran.runs_table(ROOT, where={...}).")
    runs.add_argument("root", nargs="?", type=Path, default=Path("runs"), metavar="ROOT",
                      help="directory of run directories (default runs)")
    runs.add_argument("--where", action="append", default=[], metavar="NAME=VALUE",
                      help="list only runs with this parameter value (any parameter, status or state; "
                           "numbers match as numbers: eta=1 is eta=1.0); repeatable, all must hold")

    pk = commands.add_parser(
        "pack", help="pack a study directory without its bulk, to go on elsewhere",
        description="Write ROOT (a preset, study or sweeps directory) into ARCHIVE (.tar.xz) with what its stages "
                    "replay and its report reads: complete, analysed runs keep params, status, manifest, series, "
                    "structure, analyses and their dump's last frame; other runs go whole; running ones are left "
                    "out (stop the study first). With --after, only what those archives lack. See docs/studies.md.")
    pk.add_argument("root", type=Path, metavar="ROOT", help="the study directory to pack")
    pk.add_argument("archive", type=Path, metavar="ARCHIVE", help="the new .tar.xz (never overwritten)")
    pk.add_argument("--after", action="append", default=[], type=Path, metavar="ARCHIVE",
                    help="an earlier archive of ROOT: files it holds unchanged are left out (repeatable)")
    up = commands.add_parser(
        "unpack", help="rebuild a study directory from archives written by lmpgran pack",
        description="Extract ARCHIVE... in order into --into DIR (made if missing), modification times kept; then "
                    "run the study's command with that directory to go on.")
    up.add_argument("archives", nargs="+", type=Path, metavar="ARCHIVE", help="archives, oldest first")
    up.add_argument("--into", required=True, type=Path, metavar="DIR", help="the study directory to rebuild")

    _add_sweep_parser(commands)

    plug = commands.add_parser("plugin", help="build the bottom/reset LAMMPS plugin")
    plug_commands = plug.add_subparsers(dest="plugin_command", required=True)
    build = plug_commands.add_parser(
        "build", help="compile the plugin",
        description="Compile the bottom/reset plugin. Without --include: for the installed LAMMPS wheel "
                    "(cached). With --include: for a site LAMMPS (its src/ directory and an MPI compiler).")
    build.add_argument("--include", action="append", default=[], type=Path, metavar="DIR",
                       help="header directory of the target LAMMPS (repeatable; its src/, and mpi.h's)")
    build.add_argument("--compiler", default=None, metavar="CXX", help="C++ compiler (default $CXX or g++)")
    build.add_argument("--lammps-version", default=None, metavar="TEXT",
                       help="version text of the target LAMMPS, e.g. '22 Jul 2025' (needed with --include)")
    build.add_argument("-o", "--output", type=Path, metavar="PATH",
                       help=f"where to write {plugin.PLUGIN_FILE} (needed with --include)")
    return parser


def _render(args) -> int:
    from lmpgran.engines.lammps import deck
    from lmpgran.lifecycle import runner
    from lmpgran.lifecycle.rundir import RunDirectory

    params = _params_from_args(args)
    _check_directory_option("--output", args.output)
    plugin_file = args.plugin_file or plugin.ensure_wheel_plugin()
    text = deck.render_deck(params, plugin_file)      # validates the plugin path before anything is written
    run_dir = RunDirectory(args.output) if args.output else RunDirectory.for_params(params)
    if run_dir.is_complete:
        deck_file = run_dir / deck.DECK_NAME
        if run_dir.params().canonical_json() != params.canonical_json() \
                or not deck_file.exists() or deck_file.read_text() != text:
            raise RunDirectoryError(f"{run_dir.path} holds a finished run whose files differ from this render "
                                    f"(parameters or deck, e.g. the plugin path); render into another directory "
                                    "with -o DIR")
        print(f"{run_dir.path} holds the finished run of this very deck: nothing written")
        return 0
    bed = runner.initial_bed(params, run_dir.path.parent)
    run_dir.write_params(params)
    deck.write_deck_files(run_dir.path, params, plugin_file, bed)
    print(f"wrote {run_dir / deck.DECK_NAME} (run id {params.run_id}); run it there with: lmp -in {deck.DECK_NAME}")
    return 0


def _report(result, plot: bool) -> None:
    """What a finished ``runner.run`` did; with ``plot``, series.png of its series (when matplotlib is installed)."""
    from lmpgran.engines.lammps import deck

    run_dir = result.run_dir
    if result.already_done:
        print(f"run {run_dir.path} is already {run_dir.status()['state']} at step {result.end_step}: nothing to do")
    elif result.end_step < run_dir.params().n_steps:
        print(f"run {run_dir.path} stopped at step {result.end_step} of {run_dir.params().n_steps} as asked; "
              "running it again without --until continues it")
    series = run_dir.series_columns(cache=False)
    late = series["time"] >= series["time"][-1] / 2
    manifest = run_dir.manifest()
    figure = run_dir / "series.png"
    if plot and not (result.already_done and figure.exists()):    # a no-op rerun writes nothing
        try:
            from lmpgran.analysis import plots
        except MissingDependencyError as exc:
            figure = f"not drawn: {exc}"
        else:
            params = run_dir.params()
            plots.plot_series(run_dir.series(), figure,
                              f"a = {params.width:g} d, b = {params.bed_height:g} d, eta = {params.eta:g}, "
                              f"g = {params.gravity:g}, e'b' = {params.inelasticity_times_height:.3g}")
    print(f"run directory: {run_dir.path}")
    print(f"  {manifest['n_atoms']} particles, {manifest.get('end_step', manifest['n_steps'])} steps, {manifest['wall_time_s']:.1f} s, "
          f"{manifest['atom_steps_per_s']:.3g} atom-steps/s")
    print(f"  second half: <CM_y> = {series['cm_y'][late].mean():.2f} d, <L_net> = {series['L_net'][late].mean():.3f} "
          f"d^2/tau (the L of the analyses), bottom resets = {int(series['resets'][-1])}")
    plotted = f" (plot: {figure})" if plot else ""
    print(f"  series: {run_dir / 'series.dat'}{plotted}")
    print(f"  deck: {run_dir / deck.DECK_NAME}; log: {run_dir / 'log.lammps'}")


def _run(args, base: dict | None = None) -> int:
    from lmpgran.engines.lammps.process import one_core_environment

    one_core_environment()                  # before numpy is imported
    from lmpgran.lifecycle import runner
    from lmpgran.lifecycle.rundir import RunDirectory

    _check_directory_option("--runs-root", args.runs_root)
    progress = False if args.no_progress else None
    options = {name: getattr(args, name) for name in ("lmp_command", "launcher", "plugin_file")
               if getattr(args, name, None) is not None}
    if options and args.engine != "lmp":
        raise LmpgranError("--lmp, --launcher and --plugin-file go with --engine lmp")
    engine = make_engine(args.engine, args.n_procs, **options)
    source = getattr(args, "params_file", None)
    if source is not None and source.is_dir():
        overrides = [name for name, *_ in field_docs() if getattr(args, name) is not None]
        if overrides:
            raise LmpgranError(f"{source} is a run directory: its params.json decides; parameter flags "
                               f"(--{overrides[0].replace('_', '-')}) are refused")
        _print_run_plan(RunDirectory(source), engine, args.until)
        _report(runner.run_directory(source, engine=engine, progress=progress, until=args.until),
                args.plot)
    else:
        params = _params_from_args(args, base)
        _print_run_plan(RunDirectory.for_params(params, args.runs_root, engine), engine,
                        args.until, params)
        _report(runner.run(params, args.runs_root, engine=engine, progress=progress, until=args.until), args.plot)
    return 0


def _print_run_plan(run_dir, engine, until: float | None, params: SimulationParams | None = None) -> None:
    """The plan line of a run that will advance: disks, steps left, atom-steps, estimated time."""
    from lmpgran.lifecycle import cost, runner

    params = params or run_dir.params()
    end_step = runner.stop_step(params, until)
    done = runner.reached_step(run_dir)
    if done is not None and done >= end_step:          # the run will do nothing
        return
    reached = int(run_dir.status().get("step", 0))     # where it resumes, to within a restart interval
    rate, measured = cost.measured_throughput(run_dir.path.parent)
    ranks = getattr(engine, "n_procs", 1)
    print(cost.plan_text(f"run {run_dir.path.name}: {params.n_disks} disks, steps {reached}..{end_step} of "
                         f"{params.n_steps} ({params.run_time:g} tau)", float(params.n_disks) * (end_step - reached),
                         ranks, rate, measured), flush=True)


def _analyze(args) -> int:
    require_extra("analysis")                           # one message for all that the analyses need
    from lmpgran.analysis import run_analysis
    from lmpgran.engines.lammps import restitution
    from lmpgran.lifecycle.rundir import RunDirectory

    run_dir = RunDirectory(args.run_dir)
    if not (run_dir / "params.json").exists():
        raise LmpgranError(f"{args.run_dir} is not a run directory (no params.json)")
    run_dir.params()                         # a corrupt params.json is refused before anything else is said
    _check_option("--bootstrap", args.bootstrap, "a whole number >= 0 of replicates (0: none)", lambda v: v >= 0)
    if args.discard_time is not None:
        run_analysis.check_discard(args.run_dir, run_dir.series(), args.discard_time, "--discard-time")
    if not run_dir.is_complete:
        print(f"lmpgran: note: {args.run_dir} is not complete ({run_dir.status()['state']}); "
              "analysing what was written so far", file=sys.stderr)
    out = run_dir / "analysis"
    made = not out.exists()
    try:
        summary = run_analysis.analyze_run(args.run_dir, args.definition, args.discard_time, args.bootstrap,
                                           restitution.cached_inelasticity(run_dir.params()))
    except Exception:
        if made and out.is_dir() and not any(out.iterdir()):
            out.rmdir()                       # a refused analysis leaves no empty analysis/
        raise
    print(run_analysis.format_summary(summary))
    print(f"written: {run_dir.path / summary['analysis_dir']} (summary.json, " + ", ".join(
        Path(f).name for f in summary["figures"].values()) + ")")
    return 0


def _calibrate(args) -> int:
    from lmpgran.campaign import calibrate
    from lmpgran.lifecycle import cost

    _refuse_overridden_flags(args, "calibrate")
    cm_rule = _cm_rule(args)
    base = _params_from_args(args)
    cm_rule.check_for(base.bed_height)
    target = cm_rule.target(base.bed_height)
    _check_directory_option("--runs-root", args.runs_root)
    print(f"calibrating g for eta = {base.eta}, b = {base.bed_height} d, k = {base.k}, V = {base.bottom_velocity}, "
          f"a = {base.width} d: target CM_y = {target:g} d ({cm_rule.text()})")
    try:
        planned = calibrate.most_atom_steps(base, args.transient_time, args.average_time, args.max_probes,
                                            args.hold_time)
    except ParameterError:
        planned = None                      # calibrate() below refuses the settings, naming them
    if planned is not None:
        rate, measured = cost.measured_throughput(args.runs_root)
        print(cost.plan_text(f"up to {args.max_probes} probes of {args.transient_time + args.average_time:g} tau",
                             planned, 1, rate, measured, bound=True), flush=True)

    def show(probe: calibrate.Probe) -> None:
        flag = "" if probe.steady else "  (halves disagree: not steady)"
        window = f" to {args.hold_time:g} tau" if probe.held else ""
        print(f"  g = {probe.gravity:.6g}: CM_y{window} = {probe.cm:.2f} +- {probe.cm_error:.2f} d{flag}")

    result = calibrate.calibrate(base, target, args.g_start, args.transient_time, args.average_time,
                                 args.tolerance, args.max_probes, args.runs_root, args.table, progress=show,
                                 hold_time=args.hold_time)
    if result.converged:
        verdict = "converged"
    elif result.probes and not result.chosen.steady:
        verdict = ("NOT converged: the chosen probe is not steady (the halves of its window disagree; "
                   + ("a longer --hold-time" if result.hold_time else "--hold-time") + " averages past the drift)")
    else:
        verdict = "NOT converged (best probe shown)"
    print(f"g = {result.gravity:.6g} d/tau^2: CM_y = {result.cm:.2f} +- {result.cm_error:.2f} d, {verdict}; "
          f"{len(result.probes)} probes, {result.atom_steps:.3g} atom-steps, {result.wall_time:.0f} s; table {args.table}")
    return 0 if result.converged else 1


def _slurm_waves(args):
    """The run_wave of --slurm (each wave a job array), --partition and --time checked first."""
    import functools

    from lmpgran.campaign import slurm

    slurm.check_settings(partition=args.partition, time_limit=args.time_limit)
    return functools.partial(slurm.run_wave, partition=args.partition, time_limit=args.time_limit)


def _boundary(args) -> int:
    import time

    require_extra("analysis")
    from lmpgran.campaign import boundary, executors

    _check_directory_option("--root", args.root)
    executor = _executor(args)
    study = boundary.Study.from_toml(args.study_file)
    if args.plan:
        record = boundary.plan(study, args.root)
        rate = boundary.measured_throughput(boundary.study_dir(study, args.root))
        cores = executors.cores_of(executor)
        print(json.dumps(record, indent=2))
        print(f"~{record['estimated_atom_steps'] / rate / cores / 3600:.2f} h on {cores} cores at "
              f"{rate:.3g} atom-steps/s each; on any number of cores (Slurm) >= ~"
              f"{record['critical_path_atom_steps'] / rate / 3600:.2f} h, the slowest line's critical path "
              "(per_round > 1 shortens it)")
        return 0
    lines = boundary.run_study(study, args.root, executor,
                               say=lambda text: print(f"[{time.strftime('%H:%M:%S')}] {text}", flush=True))
    directory = boundary.study_dir(study, args.root)
    from lmpgran.paper.figures import boundary_phase_diagram     # matplotlib: the analysis extra, required above

    drawn = boundary_phase_diagram(json.loads((directory / boundary.RESULT_FILE).read_text()),
                                   directory / "phase_diagram")
    print(f"results: {directory / boundary.RESULT_FILE}; phase diagram: {drawn[0]}")
    return 0 if all(line.done and boundary.monotonic(line) for line in lines) else 1


def _transition(args) -> int:
    require_extra("analysis")
    from lmpgran.analysis.flat_region import MIN_FLAT_LENGTH
    from lmpgran.campaign import executors, store, transition
    from lmpgran.lifecycle import cost

    _refuse_overridden_flags(args, "transition")
    base = _params_from_args(args)
    _check_directory_option("--root", args.root)
    executor = _executor(args)
    cm_rule = _cm_rule(args)
    cm_rule.check_for(base.bed_height)
    target = cm_rule.target(base.bed_height)
    probe_times = transition.CALIBRATION_TIMES if args.probe_times is None else tuple(args.probe_times)
    min_flat_length = MIN_FLAT_LENGTH if args.min_flat_length is None else args.min_flat_length
    label = (f"b{base.bed_height:g}-k{base.k:g}-a{base.width:g}-cm{target:g}-t{args.average_time:g}"
             + (f"-s{args.seeds}" if args.seeds > 1 else "")
             + (f"-h{args.min_flat_length:g}" if args.min_flat_length is not None else "")
             + ("-from-start" if args.from_start else "") + ("" if args.flat_by == "solid" else f"-{args.flat_by}")
             + (f"-bed-{base.start_from}" if base.start_from else "")
             + (f"-probes{probe_times[0]:g}+{probe_times[1]:g}" if probe_times != transition.CALIBRATION_TIMES else ""))
    print(f"locating eta* at a = {base.width:g} d, b = {base.bed_height:g} d, k = {base.k:g}, CM = {target:g} d "
          f"(flat region: h >= {min_flat_length:g} d)")

    transition.check_measurement(base, args.transient_time, args.average_time,
                                 args.dump_interval or TRANSITION_DUMP_INTERVAL, calibration_times=probe_times,
                                 seeds=args.seeds, min_flat_length=min_flat_length,
                                 from_start=args.from_start, flat_by=args.flat_by)
    try:
        planned = transition.most_atom_steps(base, args.eta_high, args.max_points, args.transient_time,
                                             args.average_time, probe_times, seeds=args.seeds)
    except ParameterError as exc:
        raise ParameterError("--eta-high", args.eta_high, f"an eta the model accepts ({exc})") from None
    rate, measured = cost.measured_throughput(args.root / store.RUNS_DIR)
    print(cost.plan_text(f"up to {args.max_points} etas, each calibrated and run {args.seeds} time(s) for "
                         f"{args.transient_time + args.average_time:g} tau", planned, executors.cores_of(executor), rate,
                         measured, bound=True), flush=True)

    def show(p: transition.TransitionPoint) -> None:
        print(f"  eta = {p.eta:.4g}: g = {p.gravity:.4g} (CM {p.cm:.1f} d{'' if p.calibrated else ', NOT calibrated'}), "
              f"e'b' = {p.eb:.3f}, solid fraction {p.solid_fraction:.3f} +- {p.solid_fraction_error:.3f}, "
              f"h = {p.h:.2f} d, d x d plateau {p.plateau_level:.3f} (close-packed {p.close_packed_level:.3f}), "
              f"profile plateau {p.profile_plateau:.1f} d at {p.profile_plateau_level:.3f}, from {p.window_start:.0f} tau: {'flat region' if p.flat else 'no flat region'}"
              + ("" if p.stationary else " (NOT stationary: the window's halves differ)")
              + f"; CM of the averaged run {p.run_cm:.1f} d"
              + ("" if p.cm_on_target else f" (OFF the target {target:g} d by more than the calibration tolerance)")
              + (f"; h by seed {', '.join(f'{h:.2f}' for h in p.h_by_seed)} d" if len(p.h_by_seed) > 1 else ""))

    search = transition.locate_transition(
        base, args.eta_low, args.eta_high, cm_rule, args.rel_tolerance, args.max_points, executor,
        args.root / store.RUNS_DIR, show, transient_time=args.transient_time, average_time=args.average_time,
        dump_interval=args.dump_interval or TRANSITION_DUMP_INTERVAL, calibration_times=probe_times, seeds=args.seeds,
        min_flat_length=min_flat_length, from_start=args.from_start, flat_by=args.flat_by)
    path = transition.write_search(search, args.root / label)
    (low, high), (eb_low, eb_high) = search.eta_bracket, search.eb_bracket
    print(f"eta* in ({low:.4g}, {high:.4g}] 1/tau, (e'b')* in ({eb_low:.4g}, {eb_high:.4g}]"
          + ("" if search.monotonic else "; NOT monotonic: flat and non-flat points interleave")
          + ("" if search.settled else "; NOT settled: an end of the bracket is not stationary (longer --average-time)")
          + ("" if search.converged else "; bracket wider than --rel-tolerance") + f"; {path}")
    return 0 if search.converged and search.monotonic and search.settled else 1


def _crosscheck(args) -> int:
    from lmpgran.validation import forces, statistics, trajectories

    params = _params_from_args(args)
    _check_option("--configs", args.configs, "a whole number >= 1 of configurations", lambda v: v >= 1)
    _check_option("--steps", args.steps, "a whole number >= 1 of steps", lambda v: v >= 1)
    _check_option("--seeds", args.seeds, f"a whole number of runs per engine in [0, {statistics.MAX_SEEDS}] "
                  f"(LAMMPS seeds 1..N, reference 101..100+N)", lambda v: 0 <= v <= statistics.MAX_SEEDS)
    if args.seeds and args.discard_time is not None:
        _check_option("--discard-time", args.discard_time, f"a number of tau in [0, run_time = {params.run_time:g})",
                      lambda v: 0.0 <= v < params.run_time)
    _check_directory_option("--output", args.output)
    out = args.output / params.run_id
    out.mkdir(parents=True, exist_ok=True)
    force = forces.force_parity(params, n_configs=args.configs)
    print(f"forces ({force.n_configs} configurations, {force.n_contacts} contacts, {force.n_grazing} grazing): "
          f"max relative difference {force.max_rel_diff_capped:.2g} with the gran/hooke cap reproduced, "
          f"{force.max_rel_diff_exact_unbound:.2g} where the cap does not bind "
          f"({force.n_cap_binding} contacts where it does): {'pass' if force.passed else 'FAIL'}")
    path = trajectories.trajectory_parity(params, n_steps=args.steps)
    horizon = f"all {path.n_steps} steps" if path.horizon is None else f"{path.horizon} steps"
    print(f"trajectories ({path.n_atoms} disks, {path.n_steps} steps after {path.warmup_steps}): positions within "
          f"{path.tolerance:g} d for {horizon} (e-folding of the difference every {path.e_folding_steps:.0f} steps): "
          f"{'pass' if path.passed else 'FAIL'}")
    passed = force.passed and path.passed
    report = {"run_id": params.run_id, "params": params.to_dict(),
              "forces": {k: v for k, v in vars(force).items()},
              "trajectory": {"horizon": path.horizon, "horizon_exact": path.horizon_exact,
                             "e_folding_steps": path.e_folding_steps, "passed": path.passed}}
    if args.seeds:
        from lmpgran.analysis import plots  # before the runs: a missing extra is said at once
        from lmpgran.lifecycle import cost

        rate, measured = cost.measured_throughput(out / "runs")
        print(cost.plan_text(f"statistics: {args.seeds} runs per engine of {params.run_time:g} tau (the NumPy "
                             "reference engine runs several times slower than LAMMPS)",
                             2 * args.seeds * cost.atom_steps(params), 1, rate, measured), flush=True)
        stats = statistics.statistical_parity(params, tuple(range(1, args.seeds + 1)),
                                              tuple(range(101, 101 + args.seeds)), args.discard_time, out / "runs")
        for comparison in (stats.cm_y, stats.L):
            print(f"mean {comparison.name}: LAMMPS {comparison.lammps.mean:.4g} +- {comparison.lammps.error:.2g}, "
                  f"reference {comparison.reference.mean:.4g} +- {comparison.reference.error:.2g} {comparison.unit}: "
                  f"z = {comparison.z:.2f} (< {comparison.threshold:g}: {'pass' if comparison.passed else 'FAIL'})")
        print(f"P(L): KS p = {stats.ks_pvalue:.3g} (> {stats.p_threshold:g}: "
              f"{'pass' if stats.ks_pvalue > stats.p_threshold else 'FAIL'})")
        figure = plots.plot_distributions(stats.histogram_edges, {"LAMMPS": stats.density_lammps,
                                                                  "reference": stats.density_reference},
                                          out / "p_of_L.png", r"$L$ [$d^2/\tau$]")
        print(f"P(L) of both engines: {figure}")
        report["statistics"] = {"cm_z": stats.cm_y.z, "L_z": stats.L.z, "ks_pvalue": stats.ks_pvalue,
                                "passed": stats.passed}
        passed = passed and stats.passed
    write_json(out / "crosscheck.json", report, default=float)
    print(f"report: {out / 'crosscheck.json'}")
    return 0 if passed else 1


def _runs(args) -> int:
    from lmpgran.lifecycle import catalog

    print(catalog.format_table(catalog.runs_table(args.root, args.where)))
    return 0


def _pack(args) -> int:
    from lmpgran.campaign import archive

    packed = archive.pack(args.root, args.archive, args.after)
    print(f"{packed.archive}: {packed.members} files, {packed.bytes_read / 1e6:.1f} MB read, "
          f"{packed.bytes_written / 1e6:.1f} MB written; runs: {packed.thinned} thinned, {packed.whole} whole, "
          f"{packed.running} running (left out)")
    return 0


def _unpack(args) -> int:
    from lmpgran.campaign import archive

    print(f"{args.into}: {archive.unpack(args.archives, args.into)} files unpacked")
    return 0


def _plugin_build(args) -> int:
    if not args.include:
        print(plugin.ensure_wheel_plugin(args.compiler))
        return 0
    if not args.lammps_version or not args.output:
        raise LmpgranError("with --include, also give --lammps-version (e.g. '22 Jul 2025') and --output PATH")
    _check_option("--lammps-version", args.lammps_version,        # it becomes a C string literal of the plugin
                  "the version text of the target LAMMPS: letters, digits, spaces and . : _ - (e.g. '22 Jul 2025')",
                  lambda v: v.isascii() and all(c.isalnum() or c in " .:_-" for c in v))
    print(plugin.build_plugin(args.output, args.include, args.lammps_version, args.compiler))
    return 0


def _reproduce(args) -> int:
    require_extra("analysis")
    from lmpgran.campaign import slurm
    from lmpgran.paper import reproduce

    _check_directory_option("--root", args.root)
    _check_directory_option("--export", args.export)
    if args.export:                          # before the calibrations that precede the export
        slurm.check_settings(args.lmp, args.srun_mpi, 1, args.partition, args.time_limit)

    if (args.export or args.collect) and args.preset != "full":
        raise LmpgranError("--export and --collect go with --full (the smaller presets run their grids here, "
                           "or with --slurm as job arrays)")
    if args.allow_missing and not args.report_only:
        raise LmpgranError("--allow-missing goes with --report-only (a run reports every point it has, and lists "
                           "those without an analysis)")
    if args.plan:
        from lmpgran.campaign import executors
        from lmpgran.paper import plan

        _check_option("--workers", args.workers, "a whole number >= 1", lambda v: v is None or v >= 1)
        steps = executors.JobSteps.of_allocation()
        cores = args.workers or (steps.ntasks if steps else 2)
        print(plan.plan_text(plan.plan(reproduce.PRESETS[args.preset], args.root, cores)))
        return 0
    executor = _executor(args)
    mode = "report" if args.report_only else "export" if args.export else "collect" if args.collect else "run"
    reproduce.reproduce(reproduce.PRESETS[args.preset], args.root, executor, mode, args.export or args.collect,
                        args.lmp, args.srun_mpi, args.partition, args.time_limit,
                        progress=False if args.no_progress else None, allow_missing=args.allow_missing)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    notes.install()
    try:
        if args.command == "render":
            return _render(args)
        if args.command == "run":
            return _run(args)
        if args.command == "analyze":
            return _analyze(args)
        if args.command == "runs":
            return _runs(args)
        if args.command == "pack":
            return _pack(args)
        if args.command == "unpack":
            return _unpack(args)
        if args.command == "crosscheck":
            return _crosscheck(args)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "transition":
            return _transition(args)
        if args.command == "boundary":
            return _boundary(args)
        if args.command == "demo":
            require_extra("analysis")                   # before the run: a missing extra is said at once
            from lmpgran.analysis import run_analysis
            from lmpgran.engines.lammps import restitution
            from lmpgran.lifecycle.rundir import RunDirectory

            args.params_file, args.plot, args.until = None, True, None    # the demo draws series.png, runs whole
            for name, *_ in field_docs():
                setattr(args, name, None)
            _run(args, DEMO_PARAMS)
            run_dir = RunDirectory.for_params(SimulationParams.from_mapping(DEMO_PARAMS), args.runs_root)
            summary = run_analysis.analyze_run(run_dir.path,
                                               inelasticity=restitution.cached_inelasticity(run_dir.params()))
            print("analysis (lmpgran analyze):\n  " + run_analysis.format_summary(summary).replace("\n", "\n  "))
            print(f"  figures: {run_dir.path / summary['analysis_dir']}")
            return 0
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "reproduce":
            return _reproduce(args)
        return _plugin_build(args)
    except LmpgranError as exc:
        print(f"lmpgran: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lmpgran: interrupted; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
