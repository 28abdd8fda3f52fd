"""The report module: no import of the figures (that circle is broken), and its number formatting."""

import ast
import inspect
import math

from lmpgran.paper import report
from lmpgran.paper.formatting import number, plus_minus


def _imported_modules(module) -> set[str]:
    """Every module an ``import`` or ``from ... import`` anywhere in ``module`` (functions too) names."""
    found = set()
    for node in ast.walk(ast.parse(inspect.getsource(module))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            found |= {node.module} | {f"{node.module}.{alias.name}" for alias in node.names}
    return found


def test_report_does_not_import_the_figures():
    # figures imports the estimators; the report gets captions and paths from draw_all instead
    assert "lmpgran.paper.figures" not in _imported_modules(report)


def test_numbers_are_written_to_three_significant_digits():
    assert number(0.28153) == "0.282" and number(1234.5) == "1.23e+03" and number(0.0094, 5) == "0.0094"
    assert (number(None), number(math.nan), number(math.inf), number(-math.inf)) == ("n/a", "n/a", "∞", "-∞")
    assert plus_minus(1.2345, 0.0567) == "1.23 ± 0.057"          # the error to 2 significant digits
    assert plus_minus(1.2345, math.nan) == plus_minus(1.2345, None) == "1.23"


def test_the_cost_counts_every_invocation_that_ran_including_one_stopped_in_a_stage(tmp_path):
    """A made-up timing.json: a run killed in its search (1800 + 300 + 3600 s), its resumption (60 + 600 s)
    and a report-only invocation: 6360 s = 1.77 h over two invocations, the stopped one named."""
    import json

    import pandas as pd

    invocations = [
        {"started": "2026-01-01 09:00:00", "mode": "run", "workers": 2, "unfinished_stage": "search",
         "stages": {"transition": 1800.0, "calibrations": 300.0, "search": 3600.0}, "total_s": 5700.0},
        {"started": "2026-01-01 11:00:00", "mode": "run", "workers": 2,
         "stages": {"transition": 60.0, "search": 600.0}, "total_s": 660.0},
        {"started": "2026-01-01 12:00:00", "mode": "report", "workers": 2, "stages": {"report": 1.0}, "total_s": 1.0}]
    (tmp_path / "timing.json").write_text(json.dumps({"invocations": invocations}))
    text = report._timing_section(tmp_path, pd.DataFrame({"wall_time_s": [], "n_atoms": [], "steps": []}))
    assert text == ("Wall time of the 2 invocation(s) that ran or analysed (the first started 2026-01-01 09:00:00, "
                    "the last 2026-01-01 11:00:00, 2 workers): **1.77 h** (transition 31.0 min, calibrations 5.0 min, "
                    "search 70.0 min); 1 of them stopped in a stage (search), counted to their last record.")


def test_the_solid_transition_section_opens_with_the_brackets_and_their_ratio_to_the_paper():
    """Made-up searches at b' = 20 and 30: the first paragraph gives both brackets, and at b' = 30
    (e'b')* in (1.04, 1.11] is 1.04/0.282 = 3.7 to 1.11/0.282 = 3.9 times the paper's."""
    from types import SimpleNamespace

    from lmpgran.paper import reproduce

    searches = {20.0: {"eta_bracket": [2.592, 2.8], "eb_bracket": [1.25, 1.347], "converged": True},
                30.0: {"eta_bracket": [1.423, 1.509], "eb_bracket": [1.04, 1.11], "converged": False}}
    text = report._solid_transition_answer(reproduce.PRESETS["full"], SimpleNamespace(searches=searches))
    assert text.startswith("**The answer.** ")
    text = text.replace("\\*", "*")               # Markdown's escaped asterisks
    assert "b' = 20: eta* in (2.592, 2.8], (e'b')* in (1.25, 1.35]" in text
    assert "b' = 30: eta* in (1.423, 1.509], (e'b')* in (1.04, 1.11] (not converged)" in text
    assert "ours is 3.7-3.9 times its (e'b')*" in text and "CM = 60 d" in text


def test_the_long_runs_section_gives_each_runs_dwells_and_the_cycles_a_search_run_holds():
    """One switching run above eta* (mean dwells 700 and 1000 tau: a run of at most 11000 tau holds
    11000 / 1700 = 6.5 cycles), one run with no analysis yet: both rows are there, the second says why."""
    from dataclasses import replace

    import pandas as pd

    from lmpgran.paper.reproduce import PRESETS

    preset = replace(PRESETS["full"], run_time=11000.0)
    nan = math.nan
    switching = {"bed_height": 30.0, "eta": 2.28, "side": "above", "width": 24.0, "run_time": 50000.0,
                 "state": "bistable", "state_reason": "", "analysis_error": None, "run_id": "aaaa",
                 "switching_rate": 0.00059, "switching_rate_low": 0.0004, "switching_rate_high": 0.0008,
                 "dwell_low_mean": 700.0, "dwell_low_low": 560.0, "dwell_low_high": 850.0, "dwells_low": 14,
                 "dwell_high_mean": 1000.0, "dwell_high_low": 800.0, "dwell_high_high": 1200.0, "dwells_high": 13,
                 "occupancy_low": 0.41, "solid_fraction_low": 0.096, "solid_fraction_high": 0.009,
                 "period": nan, "period_autocorrelation": nan, "period_autocorrelation_error": nan}
    unanalysed = {**{k: nan for k in switching}, "bed_height": 30.0, "eta": 2.28, "side": "above", "width": 25.0,
                  "run_time": 50000.0, "state": None, "state_reason": None, "run_id": "bbbb",
                  "analysis_error": "its run is running"}
    text = report._long_runs_section(preset, pd.DataFrame([switching, unanalysed]))
    assert ("| 30 | 2.28 | above | 24 | 50000 | bistable | 0.59 [0.4, 0.8] | 700 [560, 850] (14) | "
            "1000 [800, 1200] (13) | 0.41 | 0.096 / 0.009 | - | `aaaa` |") in text
    assert "| 30 | 2.28 | above | 25 | 50000 | no analysis (its run is running) |" in text
    unstarted = {**unanalysed, "width": 26.0, "run_time": math.nan, "analysis_error": "its run is missing"}
    assert "| 30 | 2.28 | above | 26 | - | no analysis (its run is missing) |" in report._long_runs_section(
        preset, pd.DataFrame([switching, unanalysed, unstarted]))
    assert "a = 24 d at b' = 30: 6.5" in text
    assert report._long_runs_section(replace(preset, long_runs=None), pd.DataFrame([switching])) == ""


def test_a_star_p_is_written_with_its_interval_and_without_an_estimate_where_the_verdicts_are_separated():
    fitted = {"level": 0.5, "estimate": 16.43, "interval": [15.21, 17.93], "separated": False}
    assert report.crossing_text(fitted) == "p = 0.5: 16.4 [15.2, 17.9]"
    separated = {"level": 0.1, "estimate": None, "interval": [24.31, None], "separated": True}
    assert report.crossing_text(separated) == "p = 0.1: no estimate (verdicts separated) [24.3, ∞]"
    falling = {"level": 0.5, "estimate": None, "interval": [None, None], "separated": False}
    assert "no crossing" in report.crossing_text(falling)
    # a line the search has not reached: its crossing holds no verdict, so it is not "separated" either
    unrun = {"level": 0.5, "estimate": None, "interval": [None, None], "separated": True, "trials": 0}
    assert report.crossing_text(unrun) == "p = 0.5: no verdicts yet"
