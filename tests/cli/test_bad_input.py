"""A corpus of bad input to the lmpgran command: every case is refused with the CLI's error exit code,
one line naming the field, option or file, no traceback, and nothing written.

Each case runs in an empty directory holding only the files of FILES (and of the case), so the
default output paths (runs/, sweeps/, runs/crosscheck) would show up in it if anything were written.
"""

import json
import shutil
import subprocess
import sys
import time

import pytest
from conftest import file_tree

from lmpgran import cli
from lmpgran.campaign.sweep import MAX_POINTS_VARIABLE
from lmpgran.engines.lammps import plugin
from lmpgran.lifecycle import runner
from lmpgran.model.params import MAX_DISKS_VARIABLE, SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

#: exit code of every refusal (LmpgranError and argparse's usage errors alike)
ERROR_EXIT = 2
PLUGIN = "/opt/lmpgran/bottomresetplugin.so"
RENDER = ["render", "-o", "out", "--plugin-file", PLUGIN]
SWEEP = b"[base]\nrun_time = 1.0\nsample_interval = 0.05\n[grid]\nwidth = [9, 10]\n"
CALIBRATION_COLUMNS = b"eta,bed_height,k,bottom_velocity,diameter,width,target_cm,gravity,converged\n"
#: files in every case's directory
FILES = {
    "afile": b"",
    "adir/.keep": b"",
    "ok.toml": b"width = 9.0\n",
    "sweep.toml": SWEEP,
    "garbage.csv": b"\x89PNG\r\n\x1a\n\x00\x00garbage",
    "wrongcolumns.csv": b"a,b\n1,2\n",
    "textvalues.csv": CALIBRATION_COLUMNS + b"x,y,z,w,v,u,t,s,r\n",
}


def _sweep_file(text: str) -> dict:
    return {"s.toml": text.encode()}


def _calibrated(table: str) -> dict:
    return _sweep_file(f'[base]\ngravity = "calibrated"\nrun_time = 1.0\n[calibration]\ntable = "{table}"\n')


BIG_GRID = _sweep_file("[grid]\nwidth = [" + ", ".join(str(9.0 + i) for i in range(3000)) + "]\neta = ["
                       + ", ".join(str(0.001 * (i + 1)) for i in range(3000)) + "]\n")

# (id, argv, files of the case, environment, text the message must hold)
CASES = [
    # ---- flags: resource bounds ------------------------------------------------------------------
    ("bed-height-1e9", RENDER + ["--bed-height", "1e9"], {}, {}, "parameter 'bed_height' = 1000000000.0"),
    ("width-1e5-bed-1e4", RENDER + ["--width", "1e5", "--bed-height", "1e4"], {}, {}, "make 1000000000 disks"),
    ("width-1e300", RENDER + ["--width", "1e300"], {}, {}, "parameter 'width' = 1e+300"),
    ("diameter-1e-300", RENDER + ["--diameter", "1e-300"], {}, {}, "diameter = 1e-300 d"),
    ("k-1e308", RENDER + ["--k", "1e308"], {}, {}, "parameter 'k' = 1e+308"),
    ("run-time-1e300", RENDER + ["--run-time", "1e300"], {}, {}, "parameter 'run_time' = 1e+300"),
    ("dt-1e-300", RENDER + ["--dt", "1e-300"], {}, {}, "parameter 'run_time' = 100.0"),
    ("restart-interval-1e300", RENDER + ["--restart-interval", "1e300"], {}, {}, "parameter 'restart_interval'"),
    ("profile-interval-1e300", RENDER + ["--profile-interval", "1e300"], {}, {}, "parameter 'profile_interval'"),
    ("dump-interval-1e300", RENDER + ["--dump-interval", "1e300"], {}, {}, "parameter 'dump_interval'"),
    ("width-400-digits", RENDER + ["--width", "1" + "0" * 400], {}, {}, "parameter 'width' = inf"),
    ("seed-400-digits", RENDER + ["--seed", "1" + "0" * 400], {}, {}, "parameter 'seed' = 1000"),
    ("max-disks-env", RENDER, {}, {MAX_DISKS_VARIABLE: "100"}, "at most 100 disks"),
    ("max-disks-env-garbage", RENDER, {}, {MAX_DISKS_VARIABLE: "lots"}, f"parameter '{MAX_DISKS_VARIABLE}'"),
    # ---- flags: values ---------------------------------------------------------------------------
    ("width-nan", RENDER + ["--width", "nan"], {}, {}, "parameter 'width' = nan"),
    ("eta-inf", RENDER + ["--eta", "inf"], {}, {}, "parameter 'eta' = inf"),
    ("eta-negative", RENDER + ["--eta", "-1"], {}, {}, "parameter 'eta' = -1.0"),
    ("eta-overdamped", RENDER + ["--eta", "200"], {}, {}, "underdamped"),
    ("seed-0", RENDER + ["--seed", "0"], {}, {}, "parameter 'seed' = 0"),
    ("seed-2^32", RENDER + ["--seed", "4294967296"], {}, {}, "parameter 'seed' = 4294967296"),
    ("gravity-negative", RENDER + ["--gravity", "-0.1"], {}, {}, "parameter 'gravity'"),
    ("velocity-0", RENDER + ["--bottom-velocity", "0"], {}, {}, "parameter 'bottom_velocity'"),
    ("sample-over-run", RENDER + ["--sample-interval", "200"], {}, {}, "parameter 'sample_interval'"),
    ("initial-velocity-negative", RENDER + ["--initial-velocity", "-1"], {}, {}, "parameter 'initial_velocity'"),
    ("bed-layout-hex", RENDER + ["--bed-layout", "hexagonal"], {}, {}, "parameter 'bed_layout'"),
    ("width-below-d", RENDER + ["--width", "0.5"], {}, {}, "parameter 'width' = 0.5"),
    ("dt-above-bound", RENDER + ["--dt", "0.01"], {}, {}, "parameter 'dt' = 0.01"),
    # ---- flags: names and paths ------------------------------------------------------------------
    ("plugin-newline", ["render", "-o", "out", "--plugin-file", "x.so\n"], {}, {}, r"parameter 'plugin_file' = 'x.so\n'"),
    ("plugin-space", ["render", "-o", "out", "--plugin-file", "a b.so"], {}, {}, "parameter 'plugin_file'"),
    ("plugin-shell", ["render", "-o", "out", "--plugin-file", "$(rm -rf).so"], {}, {}, "parameter 'plugin_file'"),
    ("output-is-file", ["render", "-o", "afile", "--plugin-file", PLUGIN], {}, {}, "parameter '--output' = 'afile'"),
    ("output-under-file", ["render", "-o", "afile/sub", "--plugin-file", PLUGIN], {}, {}, "afile is a file"),
    ("run-width-0", ["run", "--width", "0"], {}, {}, "parameter 'width' = 0.0"),
    ("run-np-python", ["run", "--np", "2"], {}, {}, "parameter 'n_procs' = 2"),
    ("run-np-0-lmp", ["run", "--engine", "lmp", "--np", "0"], {}, {}, "parameter 'n_procs' = 0"),
    ("run-runs-root-file", ["run", "--runs-root", "afile"], {}, {}, "parameter '--runs-root' = 'afile'"),
    ("demo-runs-root-file", ["demo", "--runs-root", "afile/x"], {}, {}, "parameter '--runs-root'"),
    ("reproduce-root-file", ["reproduce", "--smoke", "--root", "afile"], {}, {}, "parameter '--root' = 'afile'"),
    ("plugin-build-include", ["plugin", "build", "--include", "adir"], {}, {}, "also give --lammps-version"),
    ("plugin-build-version-quote", ["plugin", "build", "--include", "adir", "-o", "p.so", "--lammps-version",
                                    '22 Jul 2025"\n#include </etc/passwd>'], {}, {}, "parameter '--lammps-version'"),
    # ---- TOML files of parameters ----------------------------------------------------------------
    ("toml-binary", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"\x89PNG\r\n\x1a\n\x00"}, {},
     "'<file>' = 'p.toml' is refused: expected UTF-8 text"),
    ("toml-utf16", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": "width = 9.0\n".encode("utf-16")}, {},
     "expected UTF-8 text (byte 0xff"),
    ("toml-dev-zero", RENDER[:1] + ["/dev/zero"] + RENDER[1:], {}, {}, "'/dev/zero' is refused: expected a file of at most"),
    ("toml-directory", RENDER[:1] + ["adir"] + RENDER[1:], {}, {}, "'<file>' = 'adir' is refused: expected a readable file"),
    ("toml-missing", RENDER[:1] + ["nosuch.toml"] + RENDER[1:], {}, {}, "'nosuch.toml' is refused: expected a readable file"),
    ("toml-400-digit-width", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"width = 1" + b"0" * 400 + b"\n"}, {},
     "parameter 'width' = 1000"),
    ("toml-400-digit-seed", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"seed = 1" + b"0" * 400 + b"\n"}, {},
     "parameter 'seed' = 1000"),
    ("toml-5000-digit-int", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"k = " + b"7" * 5000 + b"\n"}, {},
     "expected valid TOML (Exceeds the limit"),
    ("toml-string-width", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b'width = "9"\n'}, {}, "parameter 'width' = '9'"),
    ("toml-array-width", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"width = [9]\n"}, {}, "parameter 'width' = [9]"),
    ("toml-table-width", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"width = {a = 1}\n"}, {}, "parameter 'width'"),
    ("toml-date-width", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"width = 1979-05-27\n"}, {},
     "parameter 'width' = datetime.date"),
    ("toml-bool-eta", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"eta = true\n"}, {}, "parameter 'eta' = True"),
    ("toml-unknown-key", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"colour = 3\n"}, {}, "parameter 'colour'"),
    ("toml-newline-key", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b'"a\\nb" = 3\n'}, {}, r"parameter 'a\nb'"),
    ("toml-section", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"[base]\nwidth = 9\n"}, {}, "parameter 'base'"),
    ("toml-syntax", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"width = \n"}, {}, "expected valid TOML"),
    ("toml-nul", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"width = 9\x00\n"}, {}, "expected valid TOML"),
    ("toml-deep", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"x = " + b"[" * 100_000}, {}, "expected valid TOML"),
    ("toml-layout-newline", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b'bed_layout = "square\\n"\n'}, {},
     "parameter 'bed_layout'"),
    ("toml-nan", RENDER[:1] + ["p.toml"] + RENDER[1:], {"p.toml": b"gravity = nan\n"}, {}, "parameter 'gravity' = nan"),
    # ---- sweep files -----------------------------------------------------------------------------
    ("sweep-base-5", ["sweep", "run", "s.toml"], _sweep_file("base = 5\n"), {}, "base = 5: expected a table"),
    ("sweep-grid-string", ["sweep", "run", "s.toml"], _sweep_file('grid = "x"\n'), {}, "grid = 'x': expected a table"),
    ("sweep-calibration-5", ["sweep", "run", "s.toml"], _sweep_file("calibration = 5\n"), {}, "calibration = 5"),
    ("sweep-table-5", ["sweep", "run", "s.toml"], _sweep_file("[calibration]\ntable = 5\n"), {}, "table = 5"),
    ("sweep-cm-string", ["sweep", "run", "s.toml"], _sweep_file('[calibration]\ncm = "60"\n'), {},
     "'cm' = '60'"),
    ("sweep-cm-negative", ["sweep", "run", "s.toml"], _sweep_file("[calibration]\ncm = -1\n"), {},
     "'cm' = -1"),
    ("sweep-cm-old-spelling", ["sweep", "run", "s.toml"], _sweep_file("[calibration]\ntarget_cm = 60\n"), {},
     "'target_cm' = 60 is refused: expected the calibration rule's own name, 'cm'"),
    ("sweep-cm-both", ["sweep", "run", "s.toml"], _sweep_file("[calibration]\ncm = 60\ncm_ratio = 2\n"), {},
     "'cm_ratio' = 2 is refused"),
    ("sweep-calibration-key", ["sweep", "run", "s.toml"], _sweep_file("[calibration]\ncolour = 1\n"), {},
     "unknown [calibration] keys ['colour']"),
    ("sweep-name-newline", ["sweep", "run", "s.toml"], _sweep_file('name = "x\\n"\n'), {}, r"name = 'x\n'"),
    ("sweep-name-slash", ["sweep", "run", "s.toml"], _sweep_file('name = "../evil"\n'), {}, "name = '../evil'"),
    ("sweep-name-too-long", ["sweep", "run", "s.toml"], _sweep_file(f'name = "{"n" * 300}"\n'), {}, "at most 100 letters"),
    ("reproduce-export-time", ["reproduce", "--full", "--export", "exp", "--time", "4h\n"], {}, {},
     r"parameter 'time_limit' = '4h\n'"),
    ("reproduce-slurm-time", ["reproduce", "--full", "--slurm", "--time", "4h\n"], {}, {},
     r"parameter 'time_limit' = '4h\n'"),
    ("reproduce-collect-quick", ["reproduce", "--quick", "--collect", "x"], {}, {}, "go with --full"),
    ("sweep-name-number", ["sweep", "run", "s.toml"], _sweep_file("name = 5\n"), {}, "name = 5"),
    ("sweep-9e6-points", ["sweep", "run", "s.toml"], BIG_GRID, {}, "9000000 points"),
    ("sweep-max-points-env", ["sweep", "run", "sweep.toml"], {}, {MAX_POINTS_VARIABLE: "1"}, "2 points"),
    ("sweep-empty-list", ["sweep", "run", "s.toml"], _sweep_file("[grid]\nwidth = []\n"), {}, "width = []"),
    ("sweep-grid-scalar", ["sweep", "run", "s.toml"], _sweep_file("[grid]\nwidth = 9\n"), {}, "width = 9"),
    ("sweep-base-list", ["sweep", "run", "s.toml"], _sweep_file("[base]\nwidth = [9, 10]\n"), {}, "is a list"),
    ("sweep-base-and-grid", ["sweep", "run", "s.toml"], _sweep_file("[base]\nwidth = 9\n[grid]\nwidth = [10]\n"), {},
     "'width' is in both"),
    ("sweep-unknown-section", ["sweep", "run", "s.toml"], _sweep_file("[grids]\nwidth = [9]\n"), {},
     "unknown top-level keys ['grids']"),
    ("sweep-bad-point", ["sweep", "run", "s.toml"], _sweep_file("[grid]\neta = [1.0, -1.0]\n"), {},
     "grid point 1 (eta=-1.0)"),
    ("sweep-duplicate-point", ["sweep", "run", "s.toml"], _sweep_file("[grid]\nwidth = [9, 9.0]\n"), {},
     "are the same parameter set"),
    ("sweep-bed-too-big", ["sweep", "run", "s.toml"], _sweep_file("[grid]\nbed_height = [30, 1e9]\n"), {},
     "grid point 1 (bed_height=1000000000.0)"),
    ("sweep-calibrated-no-table", ["sweep", "run", "s.toml"], _calibrated("none.csv"), {}, "none.csv does not exist"),
    ("sweep-calibrated-garbage", ["sweep", "run", "s.toml"], _calibrated("garbage.csv"), {}, "cannot be read as CSV"),
    ("sweep-calibrated-columns", ["sweep", "run", "s.toml"], _calibrated("wrongcolumns.csv"), {},
     "column 'eta' is missing"),
    ("sweep-calibrated-text", ["sweep", "run", "s.toml"], _calibrated("textvalues.csv"), {}, "column 'eta' is of type"),
    ("sweep-calibrated-dir", ["sweep", "run", "s.toml"], _calibrated("adir"), {}, "calibration table adir"),
    ("sweep-file-binary", ["sweep", "run", "s.toml"], {"s.toml": b"\xff\xfe\x00\x01"}, {}, "sweep file s.toml: expected UTF-8"),
    ("sweep-file-dev-zero", ["sweep", "run", "/dev/zero"], {}, {}, "sweep file /dev/zero: expected a file of at most"),
    ("sweep-file-missing", ["sweep", "run", "nosuch.toml"], {}, {}, "sweep file nosuch.toml: expected a readable file"),
    ("sweep-file-syntax", ["sweep", "run", "s.toml"], _sweep_file("[grid\n"), {}, "not valid TOML"),
    ("sweep-points-garbage", ["sweep", "run", "sweep.toml", "--sweeps-root", "sw"],
     {"sw/d45b41901a8a/points.csv": b"\xff\x00garbage"}, {}, "is not a points table written by lmpgran"),
    ("sweep-workers-0", ["sweep", "run", "sweep.toml", "--workers", "0"], {}, {}, "parameter 'workers' = 0"),
    ("sweep-sweeps-root-file", ["sweep", "run", "sweep.toml", "--sweeps-root", "afile"], {}, {}, "'--sweeps-root'"),
    ("sweep-runs-root-file", ["sweep", "run", "sweep.toml", "--runs-root", "afile/r"], {}, {}, "'--runs-root'"),
    ("export-time-newline", ["sweep", "export", "sweep.toml", "-o", "exp", "--time", "01:00\n"], {}, {},
     r"parameter 'time_limit' = '01:00\n'"),
    ("export-partition-space", ["sweep", "export", "sweep.toml", "-o", "exp", "--partition", "a b"], {}, {},
     "parameter 'partition'"),
    ("export-mpi-newline", ["sweep", "export", "sweep.toml", "-o", "exp", "--mpi", "pmi2\n"], {}, {},
     "parameter 'srun_mpi'"),
    ("export-ntasks-0", ["sweep", "export", "sweep.toml", "-o", "exp", "--ntasks", "0"], {}, {},
     "parameter 'ntasks_per_point' = 0"),
    ("export-lmp-empty", ["sweep", "export", "sweep.toml", "-o", "exp", "--lmp", ""], {}, {}, "parameter 'lmp_command'"),
    ("export-output-file", ["sweep", "export", "sweep.toml", "-o", "afile"], {}, {}, "parameter '--output' = 'afile'"),
    ("collect-not-exported", ["sweep", "collect", "adir"], {}, {}, "sweep file adir/sweep.toml: expected a readable"),
    ("submit-not-exported", ["sweep", "submit", "afile"], {}, {}, "afile has no submit.sbatch"),
    # ---- calibrate -------------------------------------------------------------------------------
    # flags the command would replace are refused, not ignored
    ("calibrate-run-time", ["calibrate", "--run-time", "5"], {}, {}, "'--run-time' = 5.0 is refused"),
    ("calibrate-dump-interval", ["calibrate", "--dump-interval", "1"], {}, {}, "'--dump-interval' = 1.0"),
    ("calibrate-profile-interval", ["calibrate", "--profile-interval", "1"], {}, {}, "'--profile-interval' = 1.0"),
    ("transition-eta", ["transition", "--eta", "2"], {}, {}, "'--eta' = 2.0 is refused"),
    ("transition-run-time", ["transition", "--run-time", "5"], {}, {}, "'--run-time' = 5.0 is refused"),
    ("calibrate-table-dir", ["calibrate", "--table", "adir"], {}, {}, "calibration table adir is not a file"),
    ("calibrate-table-garbage", ["calibrate", "--table", "garbage.csv"], {}, {}, "garbage.csv cannot be read as CSV"),
    ("calibrate-table-columns", ["calibrate", "--table", "wrongcolumns.csv"], {}, {}, "column 'eta' is missing"),
    ("calibrate-table-under-file", ["calibrate", "--table", "afile/t.csv"], {}, {}, "cannot be created"),
    ("calibrate-tolerance", ["calibrate", "--tolerance", "2"], {}, {}, "parameter 'tolerance' = 2.0"),
    ("calibrate-max-probes", ["calibrate", "--max-probes", "1"], {}, {}, "parameter 'max_probes' = 1"),
    ("calibrate-cm-nan", ["calibrate", "--cm", "nan"], {}, {}, "parameter 'cm' = nan"),
    ("calibrate-old-spelling", ["calibrate", "--target-cm", "60"], {}, {},
     "'--target-cm' = 60.0 is refused: expected the calibration rule's own name: --cm D"),
    ("calibrate-g-start", ["calibrate", "--g-start", "-1"], {}, {}, "parameter 'g_start' = -1.0"),
    ("calibrate-average-short", ["calibrate", "--average-time", "1"], {}, {}, "parameter 'average_time' = 1.0"),
    ("calibrate-probe-too-long", ["calibrate", "--transient-time", "1e300"], {}, {},
     "parameter 'transient_time + average_time' = 1e+300"),
    ("calibrate-not-narrow", ["calibrate", "--width", "40"], {}, {}, "width = 40.0 d is not narrow"),
    ("calibrate-runs-root-file", ["calibrate", "--runs-root", "afile"], {}, {}, "parameter '--runs-root'"),
    ("calibrate-bad-param", ["calibrate", "--k", "1e308"], {}, {}, "parameter 'k'"),
    # ---- crosscheck ------------------------------------------------------------------------------
    ("crosscheck-configs", ["crosscheck", "--configs=-1"], {}, {}, "parameter '--configs' = -1"),
    ("crosscheck-steps", ["crosscheck", "--steps=-5"], {}, {}, "parameter '--steps' = -5"),
    ("crosscheck-seeds-negative", ["crosscheck", "--seeds=-1"], {}, {}, "parameter '--seeds' = -1"),
    ("crosscheck-seeds-overlap", ["crosscheck", "--seeds=101"], {}, {}, "parameter '--seeds' = 101"),
    ("crosscheck-discard", ["crosscheck", "--discard-time", "1e9"], {}, {}, "parameter '--discard-time'"),
    ("crosscheck-discard-nan", ["crosscheck", "--discard-time", "nan"], {}, {}, "parameter '--discard-time' = nan"),
    ("crosscheck-output-file", ["crosscheck", "--output", "afile"], {}, {}, "parameter '--output' = 'afile'"),
    ("crosscheck-bad-param", ["crosscheck", "--width", "0"], {}, {}, "parameter 'width'"),
    # ---- transition: refused before any calibration runs -----------------------------------------
    ("transition-wide-pipe", ["transition", "--width", "40"], {}, {}, "width = 40.0 d is not narrow"),
    ("transition-eta-high-overdamped", ["transition", "--eta-high", "200"], {}, {},
     "'--eta-high' = 200.0 is refused: expected an eta the model accepts"),
    ("transition-bracket-reversed", ["transition", "--eta-low", "2", "--eta-high", "1"], {}, {},
     "parameter 'eta_low' = 2.0"),
    ("transition-eta-nan", ["transition", "--eta-low", "nan"], {}, {}, "parameter 'eta_low' = nan"),
    ("transition-average-negative", ["transition", "--average-time", "-5"], {}, {}, "parameter 'average_time' = -5.0"),
    ("transition-transient-nan", ["transition", "--transient-time", "nan"], {}, {},
     "parameter 'transient_time' = nan"),
    ("transition-dump-too-sparse", ["transition", "--dump-interval", "1e6"], {}, {}, "parameter 'dump_interval'"),
    ("transition-probe-endless", ["transition", "--probe-times", "100", "inf"], {}, {},
     "parameter 'calibration_times' = (100.0, inf) is refused"),
    ("transition-probe-no-window", ["transition", "--probe-times", "100", "0"], {}, {},
     "parameter 'calibration_times' = (100.0, 0.0) is refused"),
    ("transition-workers-0", ["transition", "--workers", "0"], {}, {}, "parameter '--workers' = 0"),
    ("transition-seeds-0", ["transition", "--seeds", "0"], {}, {}, "parameter 'seeds' = 0"),
    ("transition-flat-length-0", ["transition", "--min-flat-length", "0"], {}, {}, "parameter 'min_flat_length' = 0.0"),
    ("transition-flat-length-nan", ["transition", "--min-flat-length", "nan"], {}, {}, "parameter 'min_flat_length' = nan"),
    ("transition-seeds-past-the-last", ["transition", "--seed", "2147483647", "--seeds", "2"], {}, {},
     "parameter 'seeds' = 2"),
    ("transition-max-points-1", ["transition", "--max-points", "1"], {}, {}, "parameter 'max_points' = 1"),
    ("transition-seeds-huge", ["transition", "--seeds", "2147483647"], {}, {},
     "parameter 'seeds' = 2147483647 is refused: expected a whole number in [1, 100]"),
    ("transition-cm-below-bed", ["transition", "--cm", "10"], {}, {}, "parameter 'cm' = 10.0 is refused: expected a CM above b/2"),
    ("transition-ratio-below-bed", ["transition", "--cm-ratio", "0.4"], {}, {}, "parameter 'cm_ratio' = 0.4"),
    ("transition-old-spelling", ["transition", "--target-cm", "60"], {}, {}, "'--target-cm' = 60.0 is refused"),
    ("transition-root-is-a-file", ["transition", "--root", "afile"], {}, {}, "--root"),
    # ---- run: options of the lmp engine -----------------------------------------------------------
    ("run-lmp-option-without-lmp", ["run", "ok.toml", "--launcher", "srun -n 2"], {}, {},
     "--lmp, --launcher and --plugin-file go with --engine lmp"),
    ("run-launcher-unbalanced-quote", ["run", "ok.toml", "--engine", "lmp", "--launcher", "srun '-n"], {}, {},
     "parameter 'launcher'"),
    ("run-dir-with-flags", ["run", "run", "--width", "7"], {}, {}, "params.json decides"),
    # ---- analyze (of the finished run copied to run/) -------------------------------------------
    ("analyze-discard-nan", ["analyze", "run", "--discard-time", "nan"], {}, {}, "parameter '--discard-time' = nan"),
    ("analyze-discard-negative", ["analyze", "run", "--discard-time", "-1"], {}, {}, "parameter '--discard-time' = -1.0"),
    ("analyze-discard-past-end", ["analyze", "run", "--discard-time", "1e9"], {}, {}, "parameter '--discard-time'"),
    ("analyze-discard-few-left", ["analyze", "run", "--discard-time", "19.9"], {}, {}, "leaving the >= 10 samples"),
    ("analyze-bootstrap", ["analyze", "run", "--bootstrap", "-1"], {}, {}, "parameter '--bootstrap' = -1"),
    ("analyze-not-a-run", ["analyze", "adir"], {}, {}, "adir is not a run directory"),
    ("analyze-missing", ["analyze", "nosuch"], {}, {}, "nosuch is not a run directory"),
    ("analyze-garbage-params", ["analyze", "junk"], {"junk/params.json": b"{not json"}, {}, "junk/params.json"),
    # ---- corrupt or edited files of the finished run copied to run/ ------------------------------
    ("status-garbage", ["analyze", "run"], {"run/status.json": b"{not json"}, {}, "run/status.json: not readable"),
    ("status-list", ["run", "run"], {"run/status.json": b"[]"}, {}, "run/status.json: holds a list"),
    ("status-empty-object", ["run", "run"], {"run/status.json": b"{}"}, {}, "run/status.json: 'state' is missing, expected one of 'running'"),
    ("status-binary", ["analyze", "run"], {"run/status.json": b"\xff\xfe\x00\x01"}, {}, "run/status.json"),
    ("manifest-garbage", ["run", "run"], {"run/manifest.json": b"garbage"}, {}, "run/manifest.json: not readable"),
    ("params-edited", ["analyze", "run"], {"run/params.json": "EDITED"}, {}, "was edited after the run started"),
    ("params-edited-run", ["run", "run"], {"run/params.json": "EDITED"}, {}, "was edited after the run started"),
    ("series-parquet-truncated", ["analyze", "run"], {"run/series.parquet": b"PAR1\x00\x00"}, {},
     "series.parquet: unreadable"),

    # ---- render into the finished run, with another plugin ---------------------------------------
    ("render-over-finished-run", ["render", "run.toml", "-o", "run", "--plugin-file", PLUGIN], {}, {},
     "holds a finished run whose files differ"),
]

#: argparse's own refusals: usage, then one error line naming the option
USAGE_CASES = [
    ("calibrate-cm-and-ratio", ["calibrate", "--cm", "60", "--cm-ratio", "2"], "not allowed with argument --cm"),
    ("width-not-a-number", ["render", "--width", "abc"], "argument --width: invalid float value: 'abc'"),
    ("seed-float", ["render", "--seed", "1.5"], "argument --seed: invalid int value: '1.5'"),
    ("engine-unknown", ["run", "--engine", "gromacs"], "argument --engine: invalid choice: 'gromacs'"),
    ("definition-unknown", ["analyze", "run", "--definition", "gross"], "argument --definition: invalid choice"),
    ("bootstrap-float", ["analyze", "run", "--bootstrap", "1.5"], "argument --bootstrap: invalid int value"),
    ("no-command", [], "the following arguments are required: command"),
]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A complete 20 tau run of a small bed (18 disks, k = 500), read once (its Parquet caches written,
    so that what a case writes is its own doing), and its parameters as TOML."""
    params = SimulationParams(width=3.0, bed_height=6.0, k=500.0, eta=1.0, gravity=0.05, run_time=20.0,
                              restart_interval=100.0, profile_interval=0.5)
    run_dir = runner.run(params, tmp_path_factory.mktemp("finished"), progress=False).run_dir
    run_dir.series(), run_dir.profile()
    toml = "".join(f"{name} = {json.dumps(value)}\n" for name, value in params.to_dict().items() if value is not None)
    return run_dir.path, toml


def _prepare(tmp_path, monkeypatch, finished_run, files, env):
    shutil.copytree(finished_run[0], tmp_path / "run")       # files of the case under run/ replace its own
    for name, data in {**FILES, **files}.items():
        if data == "EDITED":                                    # params.json with the width changed by hand
            edited = json.loads((tmp_path / name).read_text())
            edited["params"]["width"] += 1.0
            data = json.dumps(edited).encode()
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    (tmp_path / "run.toml").write_text(finished_run[1])
    monkeypatch.chdir(tmp_path)
    for name, value in env.items():
        monkeypatch.setenv(name, value)


@pytest.mark.parametrize("argv,files,env,expected", [pytest.param(*case[1:], id=case[0]) for case in CASES])
def test_bad_input_is_refused_in_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys, finished_run,
                                                             argv, files, env, expected):
    _prepare(tmp_path, monkeypatch, finished_run, files, env)
    before = file_tree(tmp_path)
    started = time.perf_counter()
    code = cli.main(argv)
    elapsed = time.perf_counter() - started
    err = capsys.readouterr().err
    assert code == ERROR_EXIT
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("lmpgran: error: "), err
    assert expected in lines[0]
    assert file_tree(tmp_path) == before
    assert elapsed < 10.0       # refused before any work (a run or a calibration takes far longer)


@pytest.mark.parametrize("argv,expected", [pytest.param(*case[1:], id=case[0]) for case in USAGE_CASES])
def test_bad_usage_is_refused_by_argparse_and_writes_nothing(tmp_path, monkeypatch, capsys, finished_run,
                                                             argv, expected):
    _prepare(tmp_path, monkeypatch, finished_run, {}, {})
    before = file_tree(tmp_path)
    with pytest.raises(SystemExit) as exited:
        cli.main(argv)
    err = capsys.readouterr().err
    assert exited.value.code == ERROR_EXIT
    assert err.splitlines()[0].startswith("usage: lmpgran")
    assert expected in err.splitlines()[-1]
    assert file_tree(tmp_path) == before


def test_the_corpus_is_large_enough():
    assert len(CASES) + len(USAGE_CASES) >= 60


def test_render_of_the_same_deck_into_a_finished_run_writes_nothing(tmp_path, monkeypatch, capsys, finished_run):
    _prepare(tmp_path, monkeypatch, finished_run, {}, {})
    before = file_tree(tmp_path)
    argv = ["render", "run.toml", "-o", "run", "--plugin-file", str(plugin.ensure_wheel_plugin())]
    assert cli.main(argv) == 0
    assert "holds the finished run of this very deck: nothing written" in capsys.readouterr().out
    assert file_tree(tmp_path) == before


def test_the_command_as_a_process_prints_no_traceback(tmp_path):
    """The cases above run cli.main in-process; this one the module as a program (its exit code, its stderr)."""
    done = subprocess.run([sys.executable, "-m", "lmpgran.cli", "render", "/dev/zero", "-o", "out"], cwd=tmp_path,
                          capture_output=True, text=True)
    assert done.returncode == ERROR_EXIT
    assert done.stderr.startswith("lmpgran: error: ") and len(done.stderr.splitlines()) == 1
    assert "Traceback" not in done.stderr and not any(tmp_path.iterdir())
