"""The command's notes: a warning is one line 'lmpgran: note: ...', a note of one kind is shown once."""

import subprocess
import sys

import pytest

from lmpgran.lifecycle import runner
from lmpgran.model.params import SimulationParams


def _stderr_of(code: str) -> list[str]:
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return result.stderr.splitlines()


def test_warnings_are_one_line_notes_and_a_kind_is_shown_once():
    lines = _stderr_of(
        "import warnings\n"
        "from lmpgran import notes\n"
        "notes.install()\n"
        "for n in (601, 3004, 61):\n"
        "    warnings.warn_explicit(f'{n} samples hold fewer than two blocks', UserWarning, notes.__file__, n)\n"
        "warnings.warn_explicit('Set all atom types to 1', UserWarning, '/env/lib/site-packages/MDAnalysis/x.py', 7)\n")
    assert lines == ["lmpgran: note: 601 samples hold fewer than two blocks",
                     "lmpgran: note: MDAnalysis says: Set all atom types to 1",
                     "lmpgran: note: 2 more like: 601 samples hold fewer than two blocks"]


def test_a_worker_of_a_command_that_shows_notes_shows_them_too(monkeypatch):
    monkeypatch.setenv("LMPGRAN_NOTES", "1")
    lines = _stderr_of("import warnings\nfrom lmpgran import notes\nnotes.install_if_asked()\n"
                       "warnings.warn_explicit('left out', UserWarning, notes.__file__, 1)\n")
    assert lines == ["lmpgran: note: left out"]


@pytest.mark.lammps
def test_analyze_of_a_short_run_says_what_it_could_not_do_in_notes_not_warnings(tmp_path):
    """20 tau hold fewer than two bootstrap blocks: the analysis says so, as a note with no source line."""
    params = SimulationParams(width=9.0, bed_height=10.0, gravity=0.02, run_time=20.0, sample_interval=0.05)
    run_dir = runner.run(params, tmp_path, progress=False).run_dir
    result = subprocess.run([sys.executable, "-m", "lmpgran.cli", "analyze", str(run_dir.path), "--bootstrap", "20"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert lines and all(line.startswith("lmpgran: note: ") for line in lines), lines
    assert any("fewer than two bootstrap blocks" in line for line in lines)
    assert "Warning" not in result.stderr and ".py:" not in result.stderr
