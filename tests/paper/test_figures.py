"""The figures module leaves matplotlib's backend to its caller (a notebook keeps its own)."""

import subprocess
import sys

import pytest


def test_importing_the_figures_keeps_the_callers_backend():
    # the old module called matplotlib.use("Agg") at import: this printed "agg"
    code = "import matplotlib; matplotlib.use('svg'); import lmpgran.paper.figures; print(matplotlib.get_backend())"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "svg\n"


def test_figure_4a_draws_the_fit_and_the_bracket_of_made_up_search_points():
    """Six flat points on Eq. (3) with h0 = 0.03, (e'b')* = 1.3, beta = 0.5 (made up), two without a flat
    region: the panel shows the fitted exponent and the search's bracket."""
    import numpy as np
    import pandas as pd

    from lmpgran.analysis.plots import subplots
    from lmpgran.paper import figures
    from lmpgran.paper.constants import plateau_law
    from lmpgran.paper.reproduce import PRESETS
    from lmpgran.paper.solid_transition import TransitionResults

    eb = np.array([1.0, 1.25, 1.35, 1.5, 1.7, 2.0, 2.4, 2.9])
    flat = eb > 1.3
    h = np.where(flat, plateau_law(eb, 0.03, 1.3, 0.5), 0.0)
    points = pd.DataFrame({"bed_height": 15.0, "eta": eb * 3, "width": 9.0, "run_id": [f"r{i}" for i in range(8)],
                           "run_path": "/nowhere", "search_flat": flat, "search_h": h * 225, "search_h_over_b2": h,
                           "search_eb": eb})
    measured = TransitionResults({15.0: {"eb_bracket": [1.25, 1.35], "eta_bracket": [3.75, 4.05]}}, points)
    _, ax = subplots(figsize=(6, 4))
    figures._figure4a(ax, pd.DataFrame(), PRESETS["quick"], measured)
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert any(label.startswith("b' = 15: (e'b')* in (1.25, 1.35]\n  fit: β = 0.50 [") and "(e'b')* = 1.300" in label
               for label in labels), labels
    assert any(label.startswith("paper: h0 |e'b' − 0.282|^0.3") for label in labels)


def test_the_phase_diagram_of_a_study_draws_closed_and_open_brackets(tmp_path, monkeypatch):
    """A made-up boundary.json: a resolved bracket, one open above (1D up to the widest width), one open
    below: all three kinds are drawn and both files written; a replicate against its bracket is a cross."""
    import math

    from lmpgran.paper import figures

    def line(b, eb, a_star, note, replicates=(), any_seed=None):
        return {"bed_height": b, "eta": 1.0, "eb": eb, "a_star": a_star, "done": True, "note": note,
                "replicates": [{"width": w, "state": s, "run_id": f"r{w:g}"} for w, s in replicates],
                "replicates_against": [f"r{w:g}" for w, s in replicates if (s == "1D") != (w == a_star[0])],
                "a_star_any_seed": any_seed or a_star}

    record = {"study": "made-up", "lines": [line(20.0, 0.8, [17.0, 18.0], "resolved", [(17.0, "2D"), (18.0, "2D")],
                                                 [15.0, 17.0]),
                                            line(30.0, 1.5, [40.0, math.inf], "no 2D or bistable width up to 40 d"),
                                            line(40.0, 2.5, [0.0, 3.0], "no 1D width down to 3 d")]}
    drawn, real = [], figures.subplots

    def keep(*args, **kwargs):
        drawn.append(real(*args, **kwargs))
        return drawn[-1]

    monkeypatch.setattr(figures, "subplots", keep)
    paths = figures.boundary_phase_diagram(record, tmp_path / "phase_diagram")
    assert [p.name for p in paths] == ["phase_diagram.png", "phase_diagram.svg"]
    assert all(p.stat().st_size > 1000 for p in paths)
    (_, ax), = drawn          # the seed against the bracket (2D at its 1D end 17 d) is one cross at 17/20
    crosses = [l for l in ax.get_lines() if l.get_marker() == "x"]
    assert [tuple(l.get_ydata()) for l in crosses] == [(17.0 / 20.0,)]
    assert "another seed against the bracket" in [text.get_text() for text in ax.get_legend().get_texts()]
    (bar,) = [l for l in ax.get_lines() if l.get_alpha() == 0.3]        # [15, 17) over both seeds
    assert tuple(bar.get_ydata()) == (15.0 / 20.0, 17.0 / 20.0)


def test_the_phase_diagram_draws_a_star_p_where_seeds_disagree(tmp_path, monkeypatch):
    """a*_0.5 = 16.4 d in [15.2, 17.9] at b' = 20 is a diamond at 0.82 with bars to 0.76 and 0.895; a line
    whose verdicts are separated (no estimate) in [24.3, 26.6] at b' = 30 is a bar alone, from 0.81 to
    0.887; one separated and open upwards draws none."""
    from lmpgran.paper import figures

    def line(b, a_star, median):
        return {"bed_height": b, "eta": 1.0, "eb": 0.8, "a_star": a_star, "done": True, "note": "resolved",
                "replicates": [], "replicates_against": [], "a_star_any_seed": a_star,
                "a_star_p": [median, {**median, "level": 0.1}]}

    record = {"study": "made-up", "lines": [
        line(20.0, [16.0, 17.0], {"level": 0.5, "estimate": 16.4, "interval": [15.2, 17.9], "separated": False}),
        line(30.0, [25.0, 26.0], {"level": 0.5, "estimate": None, "interval": [24.3, 26.6], "separated": True}),
        line(40.0, [30.0, 31.0], {"level": 0.5, "estimate": None, "interval": [29.2, None], "separated": True})]}
    drawn, real = [], figures.subplots
    monkeypatch.setattr(figures, "subplots", lambda *a, **k: drawn.append(real(*a, **k)) or drawn[-1])
    figures.boundary_phase_diagram(record, tmp_path / "phase_diagram")
    (_, ax), = drawn
    (diamond,) = [l for l in ax.get_lines() if l.get_marker() == "D"]
    assert tuple(diamond.get_ydata()) == pytest.approx((16.4 / 20.0,))
    bars = sorted(c.get_segments()[0][:, 1].tolist() for c in ax.collections if len(c.get_segments()) == 1)
    assert bars == [pytest.approx([15.2 / 20.0, 17.9 / 20.0]), pytest.approx([24.3 / 30.0, 26.6 / 30.0])]


def test_the_phase_diagram_of_a_search_draws_its_verdicts(tmp_path, monkeypatch):
    """Made-up search results at b' = 20: a width the search left undecided at its cap is drawn as
    undecided even where its analysis found a state (bistable); a point without a verdict (the narrow
    pipe) is drawn by its analysis's state."""
    import pandas as pd
    from matplotlib.colors import to_rgb

    from lmpgran.paper import figures
    from lmpgran.paper.reproduce import PRESETS
    from lmpgran.paper.solid_transition import TransitionResults

    drawn, real = [], figures.subplots

    def keep(*args, **kwargs):
        drawn.append(real(*args, **kwargs))
        return drawn[-1]

    monkeypatch.setattr(figures, "subplots", keep)
    rows = [{"bed_height": 20.0, "eta": 2.0, "width": a, "eb": 1.0, "state": state, "search_state": verdict,
             "flat_region": a == 9.0, "sigma": 18.0, "sigma_error": 0.5, "sigma_over_b": 0.9}
            for a, state, verdict in ((9.0, "1D", None), (18.0, "1D", "1D"), (20.0, "bistable", "undecided"),
                                      (22.0, "2D", "2D"))]
    no_transition = TransitionResults(searches={}, points=pd.DataFrame())
    paths = figures.figure7(pd.DataFrame(rows), PRESETS["full"], tmp_path, no_transition)
    assert all(path.stat().st_size > 0 for path in paths)
    (_, ax), = drawn
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert labels[:3] == ["1D", "2D", "undecided at the cap"] and "bistable" not in labels
    sizes = {tuple(c.get_facecolor()[0][:3]): len(c.get_offsets()) for c in ax.collections}
    assert sizes == {to_rgb(figures.STATE_COLOURS[state]): n for state, n in (("1D", 2), ("2D", 1), ("undecided", 1))}
