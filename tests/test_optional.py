"""Optional and heavy dependencies: what a run and the command import, and what a missing extra says.

Each check runs in a fresh interpreter (``sys.modules`` of this test process holds whatever the
other tests imported).  A missing package is simulated by ``sys.modules[name] = None``, which
makes ``import name`` raise ModuleNotFoundError as an absent package does.
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from lmpgran.errors import LmpgranError, MissingDependencyError
from lmpgran.optional import DISTRIBUTIONS, EXTRAS, require

#: what a run must not import (pyproject.toml's extras plot, analysis, mdanalysis)
OPTIONAL = ("matplotlib", "MDAnalysis", "hmmlearn", "sklearn", "statsmodels", "freud")
#: what neither ``lmpgran --version`` nor ``lmpgran run`` imports: the extras, and the core
#: dependencies that only the analyses and the readers of results need (~0.3 s each to import)
HEAVY = (*OPTIONAL, "scipy", "pandas", "pyarrow")
#: the run path's pyarrow: imported for the Parquet export at the end of a run, never pandas with it

def run_python(code: str, cwd, blocked: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter with the packages ``blocked`` made unimportable."""
    prologue = f"import sys\nfor name in {blocked!r}:\n    sys.modules[name] = None\n"
    return subprocess.run([sys.executable, "-c", prologue + textwrap.dedent(code)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def modules_after(code: str, cwd, packages: tuple[str, ...]) -> list[str]:
    """The modules of ``packages`` (a package or a sub-package: 'scipy.signal') that ``code`` leaves imported."""
    result = run_python(textwrap.dedent(code) + f"\nprint('imported:', *sorted(m for m in sys.modules if any(m == p or "
                                  f"m.startswith(p + '.') for p in {packages!r})))", cwd)
    assert result.returncode == 0, result.stderr
    last_line = result.stdout.splitlines()[-1].split()
    assert last_line[0] == "imported:"
    return last_line[1:]


@pytest.mark.parametrize("code, absent", [
    ("import lmpgran.lifecycle.runner", HEAVY),                    # every run
    ("import lmpgran; lmpgran.run, lmpgran.SimulationParams, lmpgran.RunDirectory", HEAVY),   # the same, API
    ("import lmpgran.cli", HEAVY),
    ("from lmpgran.cli import main\ntry:\n    main(['--version'])\nexcept SystemExit:\n    pass", HEAVY),
    ("import lmpgran.campaign.sweep", (*OPTIONAL, "scipy.signal")),   # a sweep (its table: pandas)
    ("from lmpgran.lifecycle.workers import run_task", (*HEAVY, "tqdm")),   # a sweep's or study's worker
])
def test_runs_and_the_command_import_no_heavy_dependency(code, absent, tmp_path):
    assert modules_after(code, tmp_path, absent) == []


@pytest.mark.lammps
def test_a_run_of_the_command_imports_neither_pandas_nor_scipy_nor_matplotlib(tmp_path):
    # the whole of `lmpgran run` (in-process LAMMPS, the report; no Parquet cache), 9 disks for 1 tau
    code = f"""
        from lmpgran.cli import main
        assert main(["run", "--width", "3", "--bed-height", "3", "--run-time", "1", "--structure-interval", "0.5",
                     "--runs-root", {str(tmp_path / "runs")!r}, "--no-progress"]) == 0
        """
    assert modules_after(code, tmp_path, (*HEAVY, "tqdm")) == []       # no bar drawn: no tqdm either
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert not list(run_dir.glob("*.parquet")) and not (run_dir / "series.png").exists()


def test_require_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "hmmlearn", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'lmpgran\[analysis\]'") as caught:
        require("hmmlearn", extra="analysis")
    assert isinstance(caught.value, ImportError) and isinstance(caught.value, LmpgranError)
    assert "\n" not in str(caught.value)


def test_require_reports_a_missing_dependency_of_the_package_itself(tmp_path, monkeypatch):
    # an installed package whose own import fails is not "the extra is missing": the real error shows
    (tmp_path / "half_installed").mkdir()
    (tmp_path / "half_installed" / "__init__.py").write_text("import lmpgran_test_absent_module\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ModuleNotFoundError) as caught:
        require("half_installed", extra="plot")
    assert not isinstance(caught.value, MissingDependencyError)
    assert caught.value.name == "lmpgran_test_absent_module"


def test_figures_leave_the_backend_alone(tmp_path):
    # a notebook's backend stays as it was, and pyplot (the backend's state machine) is never loaded
    result = run_python("""
        import matplotlib
        matplotlib.use("pdf")
        import pandas as pd
        import lmpgran.paper.figures
        from lmpgran.analysis import plots
        series = pd.DataFrame({"time": [0.0, 1.0], "L": [0.1, 0.2], "L_net": [0.05, 0.1], "cm_y": [30.0, 31.0], "ke": [5.0, 4.0]})
        path = plots.plot_series(series, "series.png")
        print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules, open(path, "rb").read(4))
        """, tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["pdf", "False", r"b'\x89PNG'"]


def test_extras_agree_with_pyproject():
    extras = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    names = {extra: {re.match(r"[A-Za-z0-9_.-]+", requirement).group() for requirement in requirements}
             for extra, requirements in extras.items()}
    distributions = {extra: {DISTRIBUTIONS.get(m, m) for m in modules} for extra, modules in EXTRAS.items()}
    assert {extra: names[extra] for extra in EXTRAS} == distributions
    every_module = set().union(*distributions.values())
    assert names["all"] == every_module and names["test"] == every_module | {"pytest", "hypothesis"}


def test_demo_without_the_analysis_extra_stops_before_running(tmp_path):
    # neither matplotlib nor hmmlearn: one message names the extra that installs both
    runs = tmp_path / "runs"
    result = run_python(f"""
        from lmpgran.cli import main
        sys.exit(main(["demo", "--runs-root", {str(runs)!r}, "--no-progress"]))
        """, tmp_path, blocked=("matplotlib", "hmmlearn"))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "lmpgran: error: hmmlearn is not installed; it comes with the optional extra 'analysis': "
        "pip install 'lmpgran[analysis]'"]
    assert not runs.exists()


def test_run_without_the_plot_extra_completes_and_says_why_there_is_no_plot(tmp_path):
    # a tiny reference-engine run (9 disks, 0.5 tau): the run needs no matplotlib, only its plot (--plot) does
    def run(*extra: str) -> subprocess.CompletedProcess:
        return run_python(f"""
            from lmpgran.cli import main
            sys.exit(main(["run", "--engine", "reference", "--width", "3", "--bed-height", "3", "--run-time", "0.5",
                           "--restart-interval", "0.5", "--runs-root", {str(tmp_path / "runs")!r}, "--no-progress",
                           *{extra!r}]))
            """, tmp_path, blocked=("matplotlib",))

    plain = run()
    assert plain.returncode == 0, plain.stderr
    assert "(plot:" not in plain.stdout
    plotted = run("--plot")                             # the complete run again: only its plot is asked for
    assert plotted.returncode == 0, plotted.stderr
    assert "already complete" in plotted.stdout
    assert "plot: not drawn: matplotlib is not installed; it comes with the optional extra 'plot'" in plotted.stdout
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert (run_dir / "series.dat").exists() and not (run_dir / "series.png").exists()
