"""Progress outside a terminal and the cost of a plan: lines in a log, throughput from manifests."""

import json
import re

import pytest

from lmpgran.lifecycle import cost
from lmpgran.lifecycle.progress import ProgressView


def test_outside_a_terminal_progress_is_a_line_per_interval_and_a_closing_one(monkeypatch, capsys):
    monkeypatch.setenv("LMPGRAN_PROGRESS_SECONDS", "1e-9")        # every update is due
    with ProgressView(10, 2, "point", "sweep x") as view:        # capsys: stderr is no terminal
        view.update_to(5, "a")
        view.update()
    lines = capsys.readouterr().err.splitlines()
    assert [re.sub(r"^\[\d\d:\d\d:\d\d\] ", "", line) for line in lines] == [
        "sweep x: 5/10 points (50 %), a", "sweep x: 6/10 points (60 %), a"]


def test_short_work_prints_no_line_and_disabled_progress_nothing(monkeypatch, capsys):
    monkeypatch.setenv("LMPGRAN_PROGRESS_SECONDS", "3600")
    with ProgressView(10, 0, "step", "run y") as view:
        view.update_to(10)
    with ProgressView(10, 0, "step", "run z", enabled=False) as view:
        view.update_to(10)
    assert capsys.readouterr().err == ""


def test_throughput_is_the_median_of_readable_manifests_else_the_assumed_one(tmp_path):
    assert cost.measured_throughput(tmp_path) == (cost.ASSUMED_THROUGHPUT, False)
    for name, rate in (("a", 1e7), ("b", 4e7), ("c", 2e7)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "manifest.json").write_text(json.dumps({"atom_steps_per_s": rate}))
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "manifest.json").write_text("garbage")               # skipped, not fatal
    assert cost.measured_throughput(tmp_path) == (2e7, True)


def test_plan_text_divides_the_atom_steps_by_rate_and_workers():
    # 9e9 atom-steps at 2e7 per core on 2 cores: 225 s = 3.75 min, shown in whole minutes
    text = cost.plan_text("sweep s", 9e9, 2, 2e7, True)
    assert text == ("plan: sweep s: ~9e+09 atom-steps, ~4 min on 2 cores at 2e+07 atom-steps/s each "
                    "(measured by earlier runs)")
    assert cost.plan_text("x", 1e6, 1, 3e7, False, bound=True).endswith(
        "at most 1e+06 atom-steps, under 1 s on 1 core at 3e+07 atom-steps/s each (assumed: no run measured yet)")
    assert cost.duration_text(3 * 3600) == "3.0 h" and cost.duration_text(59) == "59 s"


@pytest.mark.parametrize("value", ["x", "-1", "0"])
def test_a_bad_interval_falls_back_to_the_default(monkeypatch, value):
    from lmpgran.lifecycle import progress
    monkeypatch.setenv("LMPGRAN_PROGRESS_SECONDS", value)
    assert progress.line_seconds() == progress.LINE_SECONDS
