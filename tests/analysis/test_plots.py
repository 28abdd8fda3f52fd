"""The figures of a run: labelled with units, written as 200 dpi PNG and SVG, error bars that stay
above zero, the series' L_net; the packing-profile figure shades a flat region only where the solid
structure has one.

Snapshots of known structure (tests/analysis/test_structure.py): a dilute gas holds no solid
disk (h = 0), a 15 d hexagonal block above it is solid throughout (h = 14.9 d).  The figure is
drawn on a Figure's Axes and read back: its shaded spans (axvspan: the Axes' patches; the
error band is a collection) and its legend.
"""

import numpy as np
import pandas as pd
import pytest
from figure_checks import check_written, keep_figures, label_problems
from test_structure import A, dilute_gas, hexagonal_columns

from lmpgran.analysis import plots
from lmpgran.analysis.dimension_state import DimensionState
from lmpgran.analysis.order_parameter import ALPHA_RANGE, OrderParameter
from lmpgran.analysis.flat_region import analyse_snapshots
from lmpgran.analysis.packing import PackingProfile
from lmpgran.io.dumps import Frame


def frames_of(snapshots):
    return [Frame(step=i, ids=np.arange(len(p)), positions=p, velocities=np.zeros_like(p),
                  box=np.array([[-A / 2, A / 2], [0.0, 100.0]])) for i, p in enumerate(snapshots)]


def drawn(snapshots, with_structure=True):
    """(Axes with the packing profile of the snapshots drawn, their StructureSummary)."""
    frames = frames_of(snapshots)
    cells = PackingProfile(frames, A, n_bootstrap=0).run().results.cells
    structure = analyse_snapshots(frames, A)
    _, ax = plots.subplots(figsize=(8, 4))
    plots.draw_packing_profile(ax, cells, structure if with_structure else None)
    return ax, structure


def legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_gas_is_drawn_without_a_flat_region():
    ax, structure = drawn([dilute_gas(0.1, 0.0, 60.0, seed) for seed in range(3)])
    assert not structure.flat_region and structure.h == 0.0
    assert len(ax.patches) == 0                                      # nothing shaded
    assert not any("flat region" in text for text in legend_texts(ax))
    assert ax.get_title().startswith("no flat region: h = 0.00 d")


def test_a_solid_block_is_shaded_over_its_solid_rows():
    gas = dilute_gas(0.1, 0.0, 20.0, seed=7)
    ax, structure = drawn([np.concatenate([gas, hexagonal_columns(15, 20.5)])] * 2)
    assert structure.flat_region
    (span,) = ax.patches
    low, high = span.get_x(), span.get_x() + span.get_width()
    # phi > 1/2 over the block: from the bottom of its lowest disks to the top of its highest,
    # 15 d of centres plus d/2 of stagger plus a disk, less the corner disks' share (the h of
    # test_structure's block, 14.9 d), so the span is at least h and at most one d longer
    assert structure.h <= high - low <= structure.h + 1.0
    assert f"flat region (solid row fraction > 1/2): h = {structure.h:.2f} d" in legend_texts(ax)


def test_without_a_structure_nothing_is_shaded_and_the_title_says_why():
    ax, structure = drawn([np.concatenate([dilute_gas(0.1, 0.0, 20.0, seed=7), hexagonal_columns(15, 20.5)])],
                          with_structure=False)
    assert structure.flat_region and len(ax.patches) == 0           # a flat region, but the figure was not told
    assert "flat region unknown" in ax.get_title()


@pytest.mark.parametrize("flat", [False, True])
def test_the_solid_structure_figure_is_written(tmp_path, flat):
    gas = dilute_gas(0.1, 0.0, 20.0, seed=7)
    snapshots = [np.concatenate([gas, hexagonal_columns(15, 20.5)])] if flat else [gas]
    path = plots.plot_solid_structure(analyse_snapshots(snapshots, A), tmp_path / "solid.png")
    assert path.stat().st_size > 0


# ----- every figure of a run: labels with units, 200 dpi PNG and SVG, honest error bars ----------

def made_up_series(n=4000, seed=3) -> pd.DataFrame:
    """A run's series: L_net half-normal of scale 0.05 d^2/tau, the printed L larger, every 0.05 tau."""
    rng = np.random.default_rng(seed)
    L_net = np.abs(rng.normal(0.0, 0.05, n))
    return pd.DataFrame({"step": np.arange(n) * 10, "time": 0.05 * np.arange(n), "L_net": L_net,
                         "L": L_net + rng.uniform(0.2, 0.3, n), "cm_y": 20 + rng.normal(0, 1, n),
                         "ke": rng.uniform(1, 2, n)})


def test_the_series_figure_draws_L_net_the_analyses_use(tmp_path, monkeypatch):
    kept = keep_figures(monkeypatch, plots)
    series = made_up_series()
    path = plots.plot_series(series, tmp_path / "series.png", "made up")
    check_written([path, path.with_suffix(".svg")])
    ((figure, axes),) = kept
    assert label_problems(figure) == []
    analysed, printed = axes[0].get_lines()
    np.testing.assert_array_equal(analysed.get_ydata(), series["L_net"])
    np.testing.assert_array_equal(printed.get_ydata(), series["L"])
    assert analysed.get_label().startswith(r"$L_{net}=|\sum_i x_i v_{y,i}|/N$ [$d^2/\tau$]")
    assert printed.get_alpha() < 1                                  # the printed L only faint beside it


def test_the_P_of_L_figure_keeps_its_error_bars_above_zero(tmp_path, monkeypatch):
    """400 samples leave the tail's bins with errors as large as their counts: on the linear panel the
    lower bars stop at 0, on the semi-log panel such bins have no bar."""
    kept = keep_figures(monkeypatch, plots)
    order = OrderParameter(made_up_series(400), n_bootstrap=20).run().results
    path = plots.plot_order_parameter(order, tmp_path / "p_of_L.png", "net")
    check_written([path, path.with_suffix(".svg")])
    ((figure, (linear, log)),) = kept
    assert label_problems(figure) == [] and linear.get_ylabel() == r"$P(L)$ [$\tau/d^2$]"
    lower_ends = [[min(s[:, 1]) for s in bars.get_segments()] for bars in
                  (next(c for c in ax.collections if c.get_segments()) for ax in (linear, log))]
    hist = order.histogram
    assert min(lower_ends[0]) == 0.0 and all(end >= 0 for end in lower_ends[0])      # clipped, not below
    assert all(end > 0 for end in lower_ends[1])
    assert len(lower_ends[1]) == int(np.sum((hist.density > 0) & (hist.density - hist.error > 0)))
    assert linear.get_title().startswith(plots.alpha_text(order.gennorm.alpha))


def test_alpha_at_an_end_of_its_search_range_is_said_to_be_a_bound():
    low, high = ALPHA_RANGE
    assert plots.alpha_text(high) == f"α at bound (≥ {high:g})"
    assert plots.alpha_text(low) == f"α at bound (≤ {low:g})"
    assert plots.alpha_text(2.0) == "α = 2.00"


def test_the_state_and_distribution_figures_are_labelled_with_units(tmp_path, monkeypatch):
    kept = keep_figures(monkeypatch, plots)
    series = made_up_series()
    state = DimensionState(series).run().results
    written = [plots.plot_state(series, state, "L_net", tmp_path / "L_time.png"),
               plots.plot_distributions(np.linspace(0, 0.2, 21), {"a": np.ones(20) * 5}, tmp_path / "d.png",
                                        r"$L$ [$d^2/\tau$]")]
    for path in written:
        check_written([path, path.with_suffix(".svg")])
    assert [label_problems(figure) for figure, _ in kept] == [[], []]


@pytest.mark.parametrize("with_structure", [False, True])
def test_the_packing_profile_says_its_y_axis_counts_centres_per_cell(tmp_path, monkeypatch, with_structure):
    kept = keep_figures(monkeypatch, plots)
    frames = frames_of([np.concatenate([dilute_gas(0.1, 0.0, 20.0, seed=7), hexagonal_columns(15, 20.5)])] * 2)
    cells = PackingProfile(frames, A, n_bootstrap=0).run().results.cells
    structure = analyse_snapshots(frames, A) if with_structure else None
    path = plots.plot_packing_profile(cells, structure, tmp_path / "packing_profile.png")
    check_written([path, path.with_suffix(".svg")])
    ((figure, ax),) = kept
    assert label_problems(figure) == [] and ax.get_ylabel() == r"centres per $d\times d$ cell"
    assert "the paper's 'packing fraction'" in ax.get_legend().get_title().get_text()
    if structure is not None:
        path = plots.plot_solid_structure(structure, tmp_path / "solid_structure.png")
        check_written([path, path.with_suffix(".svg")])
        assert label_problems(kept[-1][0]) == []


def test_P_of_L_without_error_estimates_is_not_said_to_reach_zero():
    """Errors not estimated (NaN: too few samples for the bootstrap) leave the points without bars, and
    without the mark of a bar reaching 0."""
    _, ax = plots.subplots(figsize=(4, 3))
    plots.draw_density_with_error(ax, [0.1, 0.2, 0.3], [5.0, 2.0, 0.0], [np.nan] * 3, log=True, label="P(L)")
    assert [line.get_marker() for line in ax.get_lines()] == ["."]        # no "x": nothing reaches 0
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), [5.0, 2.0])


def test_the_same_figure_is_saved_as_the_same_bytes(tmp_path):
    """No date in the files, a fixed salt for the SVG's ids: a report drawn twice from the same data
    can be compared byte for byte."""
    from lmpgran.analysis import plots

    saved = []
    for name in ("first", "second"):
        fig, ax = plots.subplots(1, figsize=(3, 2))
        ax.plot([0.0, 1.0], [1.0, 2.0], marker="o")
        saved.append([p.read_bytes() for p in plots.save(fig, tmp_path / name)])
    assert saved[0] == saved[1] and b"<dc:date>" not in saved[0][1]
