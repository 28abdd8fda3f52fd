"""Figures of one run (PNG at :data:`DPI`, an SVG beside each), drawn on Figure objects of their own:
no pyplot, so no backend is chosen or switched."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from lmpgran.optional import require

Figure = require("matplotlib.figure", extra="plot").Figure
MaxNLocator = require("matplotlib.ticker", extra="plot").MaxNLocator

#: resolution of every PNG [dots per inch]
DPI = 200
#: P(L) with its unit: L is in d^2/tau, so its density is in tau/d^2
P_OF_L_LABEL = r"$P(L)$ [$\tau/d^2$]"
#: axis labels of the series' columns, each with its definition and unit
SERIES_LABELS = {"L_net": r"$L_{net}=|\sum_i x_i v_{y,i}|/N$ [$d^2/\tau$]",
                 "L": r"printed $L=\sum_i |x_i v_{y,i}|/N$ [$d^2/\tau$]",
                 "cm_y": r"$CM_y$ [$d$]", "ke": r"KE [$m d^2/\tau^2$]"}
#: the paper's 'packing fraction' is a count of disk centres per d x d cell, not an area fraction
CELL_COUNT_LABEL = r"centres per $d\times d$ cell"
CELL_COUNT_NOTE = ("the paper's 'packing fraction': disk centres per d×d cell\n"
                   "(a count, not an area fraction: it may exceed 0.907)")


def subplots(*grid: int, figsize: tuple[float, float], **kwargs):
    """A new Figure (not registered with pyplot: nothing to close) and its axes, as ``pyplot.subplots``."""
    figure = Figure(figsize=figsize)
    return figure, figure.subplots(*grid, **kwargs)


def save(fig, path: str | Path, tight_layout: bool = True) -> list[Path]:
    """Write ``fig`` as ``path`` with suffix .png (at :data:`DPI`) and .svg; returns [PNG, SVG].

    The saved area is the drawing's bounding box, so a legend outside the axes is not cut off;
    ``tight_layout=False`` for a layout the tight-layout engine cannot fit (a colour bar shared by
    several axes).  The files carry no date and the SVG's ids a fixed salt, so the same data give
    the same bytes."""
    import matplotlib

    png = Path(path).with_suffix(".png")
    paths = [png, png.with_suffix(".svg")]
    if tight_layout:
        fig.tight_layout()
    with matplotlib.rc_context({"svg.hashsalt": "lmpgran"}):
        for target in paths:
            fig.savefig(target, dpi=DPI, bbox_inches="tight",
                        metadata={"Date": None} if target.suffix == ".svg" else {"Software": "lmpgran"})
    return paths


def alpha_text(alpha: float) -> str:
    """The generalised-normal exponent as text: its value, or that the fit stopped at an end of
    :data:`~lmpgran.analysis.order_parameter.ALPHA_RANGE` (no estimate: P(L) is not of that form)."""
    from lmpgran.analysis.order_parameter import ALPHA_RANGE  # scipy: not for the series figure

    if alpha is None or not math.isfinite(alpha):
        return "α not fitted"
    low, high = ALPHA_RANGE
    if alpha >= high * (1 - 1e-3):
        return f"α at bound (≥ {high:g})"
    if alpha <= low * (1 + 1e-3):
        return f"α at bound (≤ {low:g})"
    return f"α = {alpha:.2f}"


def draw_density_with_error(ax, centres, density, error, log: bool, **style) -> None:
    """A histogram density [tau/d^2] as points with error bars that stay positive: on linear axes the
    lower bar is clipped at 0; on log axes a bar whose lower end is <= 0 is left out (the point stays)."""
    centres, density, error = (np.asarray(v, dtype=float) for v in (centres, density, error))
    if not log:
        ax.errorbar(centres, density, yerr=[np.minimum(error, density), error], fmt=".", ms=3, lw=0.6, **style)
        return
    shown = density > 0
    reaches_zero = shown & (density - error <= 0)         # False for an error not estimated (NaN): no bar either
    barred = shown & ~reaches_zero
    bars = ax.errorbar(centres[barred], density[barred], yerr=error[barred], fmt=".", ms=3, lw=0.6, **style)
    if reaches_zero.any():
        ax.plot(centres[reaches_zero], density[reaches_zero], "x", ms=3, lw=0, color=bars.lines[0].get_color(),
                label="P(L) whose error reaches 0 (no bar)")


def plot_series(series: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """L_net(t) [d^2/tau] (the L every analysis uses; the printed L faint beside it), CM_y(t) [d] and
    KE(t) [m d^2/tau^2] stacked over time [tau]; returns the PNG's path."""
    fig, axes = subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(series["time"], series["L_net"], lw=0.6, label=SERIES_LABELS["L_net"] + " (analysed)")
    axes[0].plot(series["time"], series["L"], lw=0.4, color="grey", alpha=0.4, label=SERIES_LABELS["L"])
    axes[0].set_ylabel(r"$L$ [$d^2/\tau$]")
    axes[0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False)   # off the data
    for ax, column in zip(axes[1:], ("cm_y", "ke")):
        ax.plot(series["time"], series[column], lw=0.6)
        ax.set_ylabel(SERIES_LABELS[column])
    axes[-1].set_xlabel(r"time [$\tau$]")
    if title:
        fig.suptitle(title)
    return save(fig, path)[0]


def plot_distributions(edges: np.ndarray, densities: dict[str, np.ndarray], path: str | Path, xlabel: str,
                       ylabel: str = P_OF_L_LABEL) -> Path:
    """Histogram densities sharing ``edges``, linear and semi-log side by side; returns the PNG's path."""
    fig, axes = subplots(1, 2, figsize=(10, 4))
    centres = 0.5 * (edges[1:] + edges[:-1])
    for label, density in densities.items():
        for ax in axes:
            ax.step(centres, density, where="mid", label=label)
    axes[1].set_yscale("log")
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    axes[0].legend()
    return save(fig, path)[0]


def plot_order_parameter(results, path: str | Path, definition: str) -> Path:
    """P(L) [tau/d^2] with its smoothed density and the half-normal and exponential fits, linear and
    semi-log; returns the PNG's path."""
    hist = results.histogram
    fig, axes = subplots(1, 2, figsize=(10, 4))
    L = np.linspace(0.0, hist.edges[-1], 200)
    gamma0, gamma1 = results.half_normal.gamma0, results.exponential.gamma1
    curves = {r"$2\sqrt{\gamma_0/\pi}\,e^{-\gamma_0 L^2}$": 2 * np.sqrt(gamma0 / np.pi) * np.exp(-gamma0 * L ** 2),
              r"$\gamma_1 e^{-\gamma_1 L}$": gamma1 * np.exp(-gamma1 * L)}
    for ax, log in zip(axes, (False, True)):
        draw_density_with_error(ax, hist.centres, hist.density, hist.error, log, label="P(L) ± error")
        ax.plot(results.density.grid, results.density.value, lw=1, label="smoothed")
        for label, curve in curves.items():
            ax.plot(L, curve, lw=0.8, ls="--", label=label)
        for peak in results.peaks:
            ax.axvline(peak, color="grey", lw=0.5)
        ax.set_xlabel(r"$L$ [$d^2/\tau$] (" + (r"$|\sum x v_y|/N$" if definition == "net" else r"$\sum|x v_y|/N$") + ")")
        ax.set_ylabel(P_OF_L_LABEL)
    axes[1].set_yscale("log")
    positive = hist.density[hist.density > 0]
    if len(positive):
        axes[1].set_ylim(positive.min() / 3, positive.max() * 3)
    axes[0].set_ylim(bottom=0)
    axes[0].legend(fontsize=8)
    if len(axes[1].get_legend_handles_labels()[1]) > len(axes[0].get_legend_handles_labels()[1]):
        axes[1].legend(fontsize=8, loc="lower left")        # it has the points without a bar; below a peak at 0
    axes[0].set_title(alpha_text(results.gennorm.alpha) + " (generalised-normal fit)", fontsize=10)
    return save(fig, path)[0]


def shade_states(ax, model) -> None:
    """Shade on ``ax`` the blocks the two-state model (a :func:`lmpgran.analysis.two_state.fit_two_states`
    result) puts in the low (1D) state."""
    states, start = model.states, model.block_start
    if len(states) == 0:
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[1], states, [1]])))   # runs of state 0: [edges[0], edges[1]), ...
    end = np.append(start, start[-1] + model.block_time)
    for i, (lo, hi) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(end[lo], end[hi], color="tab:blue", alpha=0.12, lw=0, label="low (1D) state" if i == 0 else None)


def plot_state(series: pd.DataFrame, results, column: str, path: str | Path, solid=None, title: str = "") -> Path:
    """L(t) [d^2/tau] of the series' ``column`` with the two-state model's low state shaded, and beside it
    the histograms of the complete dwells of each state; when ``solid`` = (times [tau], solid fractions)
    is given, the solid fraction under it and its histogram in each state; ``title`` (e.g. the run's
    parameters) above it all.  Returns the PNG's path."""
    from lmpgran.analysis.two_state import state_of_samples

    model = results.two_state
    rows = 1 if solid is None else 2
    fig, axes = subplots(rows, 2, figsize=(11, 3.8 * rows), squeeze=False, gridspec_kw={"width_ratios": (3.2, 1)})
    ax = axes[0, 0]
    ax.plot(series["time"], series[column], lw=0.4, color="black")
    shade_states(ax, model)
    levels = [level for level in model.level if np.isfinite(level)]
    for i, level in enumerate(levels):
        ax.axhline(level, color="tab:red", lw=0.6, ls=":", label="the states' mean levels" if i == 0 else None)
    ax.set_ylabel(SERIES_LABELS[column])
    verdict = "switches between two states" if model.switching else model.reason
    ax.set_title(textwrap.fill(f"state: {results.state} ({verdict})", 110), fontsize=9)   # within its own panel
    if levels or len(model.states):
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel(r"time [$\tau$]")
    hist = axes[0, 1]
    dwells = [(model.dwell_low, "low (1D)", "tab:blue"), (model.dwell_high, "high (2D)", "tab:red")]
    longest = max((float(d.max()) for d, _, _ in dwells if len(d)), default=1.0)
    for values, name, colour in dwells:
        if len(values):
            hist.hist(values, bins=np.linspace(0.0, longest, 16), histtype="step", color=colour,
                      label=f"{name}: {len(values)}, mean {values.mean():.3g}")
    hist.set_xlabel(r"complete dwell [$\tau$]")
    hist.set_ylabel("dwells [-]")
    hist.yaxis.set_major_locator(MaxNLocator(integer=True))       # a count of dwells
    hist.set_title(f"{model.switching_rate * 1000:.3g} switches per 1000 τ", fontsize=9)
    if any(len(d) for d, _, _ in dwells):
        hist.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    if solid is not None:
        below = axes[1, 0]
        below.sharex(ax)
        below.plot(solid[0], solid[1], lw=0.8, color="tab:green")
        shade_states(below, model)
        below.set_ylabel("solid fraction [-]")
        which = state_of_samples(model.block_start, model.states, solid[0])
        share = axes[1, 1]
        fractions = np.asarray(solid[1], dtype=float)
        top = min(1.0, max(0.05, 1.05 * float(np.nanmax(fractions)) if len(fractions) else 1.0))  # the data's range
        for state, name, colour in ((0, "low (1D)", "tab:blue"), (1, "high (2D)", "tab:red")):
            if np.any(which == state):
                share.hist(fractions[which == state], bins=np.linspace(0.0, top, 21), histtype="step",
                           color=colour, density=True, label=name)
        share.set_xlabel("solid fraction [-]")
        share.set_ylabel("density [-]")
        share.legend(fontsize=7)
    return save(fig, path)[0]


def flat_spans(structure) -> list[tuple[float, float]]:
    """The runs of offsets [d] where the solid row fraction phi exceeds 1/2: where h accrues."""
    inside = np.nan_to_num(structure.solid_row_fraction) > 0.5
    edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])))
    half = 0.5 * (structure.offset[1] - structure.offset[0]) if len(structure.offset) > 1 else 0.0
    return [(float(structure.offset[i] - half), float(structure.offset[j - 1] + half))
            for i, j in zip(edges[::2], edges[1::2])]


def draw_packing_profile(ax, cells, structure=None) -> None:
    """The d x d profile against y - y_CM with its inflection points on ``ax``; the flat region
    shaded only when the solid structure (a StructureSummary) has one."""
    ax.fill_between(cells.offset, np.maximum(cells.value - cells.error, 0.0), cells.value + cells.error, alpha=0.3,
                    lw=0)
    ax.plot(cells.offset, cells.value, lw=0.8, label="d×d cells ± error")
    ax.plot(cells.offset, cells.smoothed, lw=1.2, label=f"smoothed ({cells.smoothing:g} d)")
    if structure is not None and structure.flat_region:
        for i, span in enumerate(flat_spans(structure)):
            ax.axvspan(*span, color="tab:green", alpha=0.15,
                       label=rf"flat region (solid row fraction > 1/2): h = {structure.h:.2f} d" if i == 0 else None)
    if structure is not None:
        ax.axhline(structure.close_packed_level, color="grey", lw=0.6, ls=":",
                   label=f"close-packed level {structure.close_packed_level:.3f} per cell")
    for x in cells.inflections:
        ax.axvline(x, color="tab:red", lw=0.8, ls="--")
    ax.plot([], [], color="tab:red", ls="--", label=rf"inflections: $\sigma$ = {cells.sigma:.2f} d")
    occupied = cells.offset[cells.value > 1e-3 * cells.value.max()]
    if len(occupied):
        ax.set_xlim(occupied[0] - 5.0, occupied[-1] + 5.0)
    ax.set_xlabel(r"$y - y_{CM}$ [$d$]")
    ax.set_ylabel(CELL_COUNT_LABEL)
    if structure is None:
        ax.set_title("no solid structure measured (no dump frames): flat region unknown", fontsize=9)
    elif not structure.flat_region:
        from lmpgran.analysis.flat_region import MIN_FLAT_LENGTH  # freud: there is a structure, so it is installed

        ax.set_title(f"no flat region: h = {structure.h:.2f} d < {MIN_FLAT_LENGTH:g} d "
                     f"(solid fraction {structure.solid_fraction_mean:.3f})", fontsize=9)
    ax.legend(fontsize=8, title=CELL_COUNT_NOTE, title_fontsize=7)


def plot_packing_profile(cells, structure, path: str | Path) -> Path:
    """:func:`draw_packing_profile` as a PNG and an SVG; ``structure`` a StructureSummary or None; returns
    the PNG's path."""
    fig, ax = subplots(figsize=(8, 4.5))
    draw_packing_profile(ax, cells, structure)
    return save(fig, path)[0]


def plot_solid_structure(structure, path: str | Path) -> Path:
    """Time-averaged solid row fraction phi(u) [-] and solid density [1/d^2] against u = y - y_CM [d] (a
    StructureSummary); returns the PNG's path."""
    fig, axes = subplots(2, 1, figsize=(8, 6), sharex=True)
    u = structure.offset
    ax = axes[0]
    ax.plot(u, structure.solid_row_fraction, lw=1.0, label=r"$\phi(u)$: solid share of the disks crossing $u$")
    ax.axhline(0.5, color="grey", lw=0.6, ls=":", label=r"$\phi$ = 1/2 (h counts $2\phi - 1$ above it)")
    for i, span in enumerate(flat_spans(structure) if structure.flat_region else []):
        ax.axvspan(*span, color="tab:green", alpha=0.15, label=f"flat region: h = {structure.h:.2f} d" if i == 0 else None)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("solid row fraction")
    ax.set_title(f"solid fraction {structure.solid_fraction_mean:.3f}, h = {structure.h:.2f} d "
                 f"({'flat region' if structure.flat_region else 'no flat region'}), "
                 f"{len(structure.solid_fraction)} frames", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(u, structure.solid_density, lw=1.0, label=f"solid centres ({u[1] - u[0]:.2g} d bins: the rows of a lattice show)")
    ax.axhline(structure.close_packed_level / structure.diameter ** 2, color="grey", lw=0.6, ls=":",
               label="close-packed density (mean over rows)")
    ax.set_ylabel(r"solid density [$1/d^2$]")
    ax.set_xlabel(r"$y - y_{CM}$ [$d$]")
    occupied = u[structure.cell_profile > 1e-3 * structure.cell_profile.max()]
    if len(occupied):
        ax.set_xlim(occupied[0] - 5.0, occupied[-1] + 5.0)
    ax.legend(fontsize=8)
    return save(fig, path)[0]
