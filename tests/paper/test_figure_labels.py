"""Every paper figure of a made-up study with three bed heights (the smoke preset's settings, b' = 20,
30 and 40 instead of its one b' = 10, so that the figures have several b' to tell apart) is drawn,
labelled with units, written as a 200 dpi PNG and an SVG, and does not mislead in the ways
issue 22 listed.  The smoke preset's own run is checked the same way in test_reproduce.py.

The study's numbers are made up, in the shapes the analyses store: P(L) a half-normal peak at 0
(1D, alpha = 2) or a peak at L = 0.5 d^2/tau (2D, alpha at the fit's upper bound), sigma = 0.9 b
at the narrow width, and at b' = 20 six flat points on Eq. (3) for the exponent fit.
"""

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from figure_checks import check_written, keep_figures, label_problems

from lmpgran.analysis.order_parameter import ALPHA_RANGE
from lmpgran.io.dumps import Frame
from lmpgran.paper import figures
from lmpgran.paper.constants import PAPER_PLATEAU_CRITICAL, plateau_law
from lmpgran.paper.reproduce import PRESETS
from lmpgran.paper.solid_transition import TransitionResults

BEDS = (20.0, 30.0, 40.0)
ETAS = {b: (2.0, 6.0) for b in BEDS}
PRESET = replace(PRESETS["smoke"], name="made-up", bed_heights=BEDS, narrow_width=9.0, widths=(9.0, 18.0, 27.0),
                 figure3_bed_height=30.0, figure5_bed_height=20.0, sweep_etas=tuple(ETAS.items()))
CENTRES = np.linspace(0.005, 0.995, 100)             # L [d^2/tau]
#: a disk thrown far above the bed [d]: Fig. 1 must show it
HIGHEST = 150.0


def _p_of_L(one_dimensional: bool) -> pd.DataFrame:
    """A histogram of 400 samples: density [tau/d^2] and its error, which exceeds it in the tail."""
    if one_dimensional:
        density = 2 / (0.1 * math.sqrt(2 * math.pi)) * np.exp(-0.5 * (CENTRES / 0.1) ** 2)
    else:
        density = np.exp(-0.5 * ((CENTRES - 0.5) / 0.1) ** 2) / (0.1 * math.sqrt(2 * math.pi))
    density = np.where(density > 1e-3, density, 0.0)
    return pd.DataFrame({"centre": CENTRES, "density": density, "error": np.sqrt(density / (400 * 0.01)) + 0.01})


def _profile() -> pd.DataFrame:
    """Centres per d x d cell against y - y_CM [d]: a bed of about b = 30 d whose top reaches 1.1 per cell."""
    offset = np.arange(-80.0, 80.0, 1.0)
    value = 1.1 / (1 + np.exp((np.abs(offset) - 15.0) / 2.0))
    return pd.DataFrame({"offset": offset, "value": value, "error": 0.02 + 0 * value, "smoothed": value})


def _run(tmp_path, name: str, width: float, b: float, eta: float, tables: dict) -> str:
    """A run directory with its params.json and an analysis directory holding ``tables``."""
    run = tmp_path / name
    (run / "analysis" / "a").mkdir(parents=True)
    (run / "params.json").write_text(f'{{"params": {{"width": {width}, "bed_height": {b}, "eta": {eta}}}}}')
    for table, frame in tables.items():
        frame.to_parquet(run / "analysis" / "a" / f"{table}.parquet", index=False)
    return str(run)


def made_up_study(tmp_path) -> tuple[pd.DataFrame, TransitionResults]:
    """(results table, transition results) of the made-up study, its run directories under ``tmp_path``."""
    rows, points = [], []
    for b in BEDS:
        sigma = 0.9 * b
        for eta in ETAS[b]:
            eb = eta * b / 20.0
            for a in (*PRESET.widths, 1.2 * b):
                one_dimensional = a < sigma
                name = f"b{b:g}-eta{eta:g}-a{a:g}"
                rows.append({"bed_height": b, "eta": eta, "width": a, "status": "complete", "search_state": None,
                             "run_id": name, "run_path": _run(tmp_path, name, a, b, eta,
                                              {"p_of_L": _p_of_L(one_dimensional)}),
                             "analysis_dir": "analysis/a", "state": "1D" if one_dimensional else "2D",
                             "alpha": 2.0 if one_dimensional else ALPHA_RANGE[1], "gamma0": 50.0, "gamma1": 10.0,
                             "eb": eb, "inelasticity_measured": eb / b, "inelasticity_closed_form": eb / b,
                             "sigma": sigma if a == PRESET.narrow_width else None, "sigma_error": 0.02 * b,
                             "sigma_over_b": 0.9 if a == PRESET.narrow_width else None,
                             "flat_region": eta == max(ETAS[b]),
                             "h_over_b2": float(plateau_law(eb, 0.03, 1.25, 0.5)) if eta == max(ETAS[b]) else 0.0})
        search_eb = [0.5, 1.0, 1.2, 1.3, 1.5, 1.8, 2.2, 2.6] if b == 20.0 else [0.5, 1.0, 1.5]
        for i, eb in enumerate(search_eb):
            flat = eb > 1.25
            points.append({"bed_height": b, "eta": 20.0 * eb / b, "width": PRESET.narrow_width,
                           "run_id": f"s{b:g}-{i}", "search_flat": flat, "search_eb": eb,
                           "search_h_over_b2": float(plateau_law(eb, 0.03, 1.25, 0.5)) if flat else 0.0,
                           "run_path": _run(tmp_path, f"s{b:g}-{i}", PRESET.narrow_width, b, 1.0,
                                            {"packing_profile": _profile()}),
                           "analysis_dir": "analysis/a", "close_packed_level": 1.107})
    points = pd.DataFrame(points)
    points["search_h"] = points["search_h_over_b2"] * points["bed_height"] ** 2
    searches = {b: {"eb_bracket": [1.2, 1.3], "eta_bracket": [24 / b, 26 / b]} for b in BEDS}
    return pd.DataFrame(rows), TransitionResults(searches, points)


def _frame(width: float) -> Frame:
    """A hexagonal block of 4-5 disks a row, 10 rows, and one disk at y = HIGHEST."""
    rows = [(x + 0.5 * (j % 2), 1.0 + 0.87 * j) for j in range(10)
            for x in np.arange(-width / 2 + 0.5, width / 2 - 0.5)]
    positions = np.array(rows + [(0.0, HIGHEST)])
    return Frame(step=1000, ids=np.arange(len(positions)), positions=positions, velocities=np.zeros_like(positions),
                 box=np.array([[-width / 2, width / 2], [0.0, 200.0]]))


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """Every figure of the made-up study: (name -> DrawnFigure, name -> its Figure, the study's results)."""
    tmp_path = tmp_path_factory.mktemp("made-up")
    results, measured = made_up_study(tmp_path)
    with pytest.MonkeyPatch.context() as monkeypatch:
        kept = keep_figures(monkeypatch, figures)
        widths = dict(zip(results["run_path"], results["width"]))
        monkeypatch.setattr(figures, "last_frame", lambda run_path: _frame(widths[run_path]))
        files = figures.draw_all(results, PRESET, tmp_path / "figures", measured)
    return files, dict(zip(files, (fig for fig, _ in kept))), results


def legend_texts(ax) -> list[str]:
    return [text.get_text() for text in ax.get_legend().get_texts()]


def test_every_figure_is_labelled_with_units_and_written_as_png_and_svg(drawn):
    files, kept, _ = drawn
    assert list(kept) == list(figures.FIGURES)
    for name, figure in kept.items():
        assert label_problems(figure) == [], name
        check_written(files[name].paths)


def test_fig1_shows_every_disk(drawn):
    _, kept, _ = drawn
    panels = [ax for ax in kept["fig1_snapshots"].axes if getattr(ax, "_colorbar", None) is None]
    assert len(panels) == 4 and all(ax.get_ylim()[1] >= HIGHEST + 0.5 for ax in panels)


def test_fig3_says_its_y_axis_is_a_count_per_cell(drawn):
    (ax,) = drawn[1]["fig3_packing"].axes
    assert ax.get_ylabel().startswith(r"centres per $d\times d$ cell")
    assert "the paper's 'packing fraction': disk centres per d×d cell" in ax.get_legend().get_title().get_text()


def test_fig4_keeps_its_legend_off_the_data_and_its_fits_over_their_points(drawn):
    figure = drawn[1]["fig4_scaling"]
    a, b = figure.axes
    assert not a.get_legend().get_window_extent().overlaps(a.get_window_extent())
    texts = legend_texts(a)
    assert any(t.startswith("b' = 20: (e'b')* in (1.2, 1.3]\n  fit: β = 0.50 [") for t in texts), texts
    (ours,) = [line for line in b.get_lines() if line.get_label().startswith("ours:")]
    assert min(ours.get_xdata()) == pytest.approx(min(eta * b / 20 for b in BEDS for eta in ETAS[b]))


def test_fig6_says_alpha_sits_at_its_bound(drawn):
    (ax,) = drawn[1]["fig6_semilog"].axes
    texts = legend_texts(ax)
    assert any(f"α at bound (≥ {ALPHA_RANGE[1]:g}): 2D" in t for t in texts)
    assert any("α = 2.00: 1D" in t for t in texts)
    assert not any(f"α = {ALPHA_RANGE[1]:.2f}" in t for t in texts)


def test_fig7_tells_the_bed_heights_apart(drawn):
    _, kept, results = drawn
    (ax,) = kept["fig7_phase_diagram"].axes
    sigma_lines = [line for line in ax.get_lines() if line.get_marker() not in ("None", "", None)]
    assert len(sigma_lines) == len(BEDS)                           # one line of our sigma per b'
    assert len({line.get_marker() for line in sigma_lines}) == len({line.get_color() for line in sigma_lines}) == 3
    assert all(np.all(np.diff(line.get_xdata()) >= 0) for line in sigma_lines)     # drawn in order of e'b'
    shapes = {tuple(np.round(c.get_paths()[0].vertices.ravel(), 3)) for c in ax.collections}
    assert len(shapes) == len(BEDS)                                # the state points: one marker per b'
    assert sum(len(c.get_offsets()) for c in ax.collections) == len(results)
    texts = legend_texts(ax)
    assert f"paper's (e'b')* = {PAPER_PLATEAU_CRITICAL:g}" in texts and {"1D", "2D"} <= set(texts)
    # our (e'b')* bracket of each b' (the made-up transition stage's: (1.2, 1.3] at every b'), in its colour
    bands = [(x_span(patch), patch.get_facecolor()[:3]) for patch in ax.patches]
    assert [span for span, _ in bands] == [(1.2, 1.3)] * len(BEDS)
    assert len({colour for _, colour in bands}) == len(BEDS)
    assert "our (e'b')* bracket, in the colour of its b'" in texts


def x_span(patch) -> tuple[float, float]:
    """The data x range a patch covers (its path in the patch's own coordinates: data x for axvspan), to 1e-6."""
    x = patch.get_patch_transform().transform(patch.get_path().vertices)[:, 0]
    return round(float(x.min()), 6), round(float(x.max()), 6)


def test_the_phase_diagram_of_a_search_draws_brackets_with_a_title(tmp_path, monkeypatch):
    """boundary.json of a made-up search: a resolved bracket [1D, 2D) per b' is a bar from a filled to a
    hollow marker, each b' in its own marker and colour, under a title that names what it shows."""
    kept = keep_figures(monkeypatch, figures)
    record = {"study": "search", "lines": [
        {"bed_height": b, "eta": 1.0, "eb": eb, "a_star": [0.8 * b, 0.9 * b], "done": True, "note": "resolved",
         "replicates": [], "replicates_against": []} for b, eb in ((20.0, 1.0), (30.0, 1.0), (40.0, 1.5))]}
    paths = figures.boundary_phase_diagram(record, tmp_path / "fig7_search")
    check_written(paths)
    ((figure, ax),) = kept
    assert label_problems(figure) == []
    assert ax.get_title() == "Fig. 7: phase diagram from the a* search"
    ends = [line for line in ax.get_lines() if line.get_marker() not in ("None", "")]
    filled = [line for line in ends if line.get_markerfacecolor() != "white"]
    hollow = [line for line in ends if line.get_markerfacecolor() == "white"]
    assert [tuple(line.get_ydata()) for line in filled] == [(0.8,)] * 3        # the 1D end a = 0.8 b
    assert [tuple(line.get_ydata()) for line in hollow] == [(0.9,)] * 3        # the 2D end a = 0.9 b
    assert len({line.get_marker() for line in filled}) == len({line.get_color() for line in filled}) == 3
    assert "a* bracket [1D, 2D): filled end 1D, hollow end 2D/bistable" in legend_texts(ax)
    assert len(ax.patches) == 0 and "our (e'b')* bracket, in the colour of its b'" not in legend_texts(ax)
    # with the transition stage's (e'b')* brackets: each finite one shaded, an open one left out
    figures.boundary_phase_diagram(record, tmp_path / "fig7_critical", {20.0: (0.9, 0.95), 30.0: (1.1, math.inf)})
    ax = kept[-1][1]
    assert [x_span(patch) for patch in ax.patches] == [(0.9, 0.95)]
    assert "our (e'b')* bracket, in the colour of its b'" in legend_texts(ax)


def test_every_figure_is_drawn_for_a_study_cut_off_before_one_eta_ran(tmp_path, monkeypatch):
    """A study stopped (or reported with --allow-missing) before its search reached the highest eta of
    Fig. 1's b: every figure is still written, and Fig. 1's two panels there say there is no run yet
    (the paper-size study's report crashed in Fig. 1 on it)."""
    results, measured = made_up_study(tmp_path)
    b, high = PRESET.figure3_bed_height, max(ETAS[PRESET.figure3_bed_height])
    cut = results[~((results["bed_height"] == b) & (results["eta"] == high))]
    kept = keep_figures(monkeypatch, figures)
    widths = dict(zip(cut["run_path"], cut["width"]))
    monkeypatch.setattr(figures, "last_frame", lambda run_path: _frame(widths[run_path]))
    files = figures.draw_all(cut, PRESET, tmp_path / "figures", measured)
    assert list(files) == list(figures.FIGURES)
    for name in files:
        check_written(files[name].paths)
    fig1 = dict(zip(files, (fig for fig, _ in kept)))["fig1_snapshots"]
    panels = [ax for ax in fig1.axes if getattr(ax, "_colorbar", None) is None]
    said = [[text.get_text() for text in ax.texts] for ax in panels]
    assert said[:2] == [["no run at this eta yet"]] * 2 and said[2:] == [[], []]
    assert all(f"= {high:g}" in ax.get_title() for ax in panels[:2])
