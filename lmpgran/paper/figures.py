"""The paper's Figs. 1-7 from a reproduction's stored results (PNG and SVG, drawn without pyplot).

Every figure reads the results table of :func:`lmpgran.paper.reproduce.collect_results` and the
files each run's analysis left in its ``analysis_dir`` (``p_of_L.parquet``,
``packing_profile.parquet``) or its dump; nothing is simulated or analysed here.  A panel
whose data is missing says so instead of being left out, so every file is always written.

Units: lengths [d], L = |sum x v_y|/N [d^2/tau] (the analyses' default form, README
"Which L"), P(L) [tau/d^2], the paper's packing fraction [centres per d x d cell].  Primed
quantities (a', b', h', sigma', e'b') are dimensionless, as in the paper.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from lmpgran.analysis.flat_region import PACKED_FRACTION
from lmpgran.analysis.plots import CELL_COUNT_LABEL, CELL_COUNT_NOTE, P_OF_L_LABEL, alpha_text, save, subplots
from lmpgran.io import dumps
from lmpgran.optional import require
from lmpgran.paper import estimators
from lmpgran.paper.constants import (
    PAPER_PLATEAU_CRITICAL,
    PAPER_PLATEAU_EXPONENT,
    paper_cluster_length,
    plateau_law,
)

colormaps = require("matplotlib", extra="plot").colormaps
ticker = require("matplotlib.ticker", extra="plot")
EllipseCollection = require("matplotlib.collections", extra="plot").EllipseCollection
Line2D = require("matplotlib.lines", extra="plot").Line2D
Patch = require("matplotlib.patches", extra="plot").Patch
offset_copy = require("matplotlib.transforms", extra="plot").offset_copy

#: the files of every figure, as :func:`lmpgran.analysis.plots.save` writes them
FORMATS = ("png", "svg")
#: colour of each state in the phase diagrams
STATE_COLOURS = {"1D": "tab:blue", "2D": "tab:red", "bistable": "tab:green", "undecided": "tab:grey"}
#: marker and colour of the i-th bed height b' in the phase diagrams (colours apart from the states')
BED_MARKERS = ("o", "s", "^", "D", "v", "P")
BED_COLOURS = ("black", "tab:purple", "tab:brown", "tab:olive", "tab:cyan", "tab:pink")
#: horizontal shift between the bed heights' markers in a phase diagram [points]: apart, not moved in e'b'
BED_SHIFT = 4.0
PAPER_CRITICAL_LABEL = f"paper's (e'b')* = {PAPER_PLATEAU_CRITICAL:g}"
L_LABEL = r"$L=|\sum_i x_i v_{y,i}|/N$ [$d^2/\tau$]"
#: Fig. 1's colours of |psi_6|; masked disks (too few contacts for a bond order) are grey
PSI6_COLOURS = colormaps["viridis"].with_extremes(bad="lightgrey")


def _save(fig, directory: Path, name: str, tight_layout: bool = True) -> list[Path]:
    return save(fig, directory / f"{name}.png", tight_layout)


def _bed_shift(ax, i: int, n: int):
    """Data coordinates shifted sideways for the i-th of n bed heights, so that their markers do not hide
    each other (a shift on the page, not in e'b')."""
    return offset_copy(ax.transData, fig=ax.figure, x=BED_SHIFT * (i - (n - 1) / 2), y=0.0, units="points")


def _missing(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=9, wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def _analysis_table(row, name: str) -> pd.DataFrame | None:
    directory = row.get("analysis_dir")
    if not isinstance(directory, str):                      # the run was not analysed
        return None
    path = Path(row["run_path"]) / directory / f"{name}.parquet"
    return pd.read_parquet(path) if path.exists() else None


def _point(results: pd.DataFrame, bed_height: float, eta: float, width: float):
    rows = results[(results["bed_height"] == bed_height) & (results["eta"] == eta) & (results["width"] == width)]
    return rows.iloc[0] if len(rows) else None


def _widths(results: pd.DataFrame, bed_height: float, eta: float) -> list[float]:
    """The widths run at (b, eta) [d], ascending: a search runs its own widths for each eta."""
    rows = results[(results["bed_height"] == bed_height) & (results["eta"] == eta)]
    return sorted(rows["width"].unique())


def _eta_label(row) -> str:
    return rf"$\eta$ = {row['eta']:g} ($e'b'$ = {estimators.eb_of(row):.3f})"


# ----- Fig. 1 ------------------------------------------------------------------------------

def last_frame(run_path: str | Path) -> dumps.Frame | None:
    """The last complete frame of a run's dump, or None without a dump."""
    path = Path(run_path) / "dump.lammpstrj"
    return dumps.last_frame(path) if path.exists() else None


def figure1(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """Snapshots (last dump frame) of the narrowest and the widest pipe at the highest and lowest sweep
    eta (above and below the measured eta*), disks coloured by their bond order |psi_6|
    (:mod:`lmpgran.analysis.structure`)."""
    from lmpgran.analysis.structure import (
        frame_structure,  # freud: only where a snapshot is drawn
    )

    b = preset.figure3_bed_height
    low, high = min(preset.etas_for(b)), max(preset.etas_for(b))
    widths = {eta: _widths(results, b, eta) or [None] for eta in (low, high)}     # None: no run there yet
    cases = [("a", widths[high][0], high), ("b", widths[high][-1], high),
             ("c", widths[low][0], low), ("d", widths[low][-1], low)]
    frames = [None if a is None else last_frame(_point(results, b, eta, a)["run_path"]) for _, a, eta in cases]
    # every disk is drawn: the highest one (its centre and radius, and a margin) sets the height
    top = max([float(f.positions[:, 1].max()) + 1.0 for f in frames if f is not None] or [2 * b])
    ratios = [max(a or 0.0, 0.15 * top) for _, a, _ in cases]
    fig, axes = subplots(1, 4, figsize=(12, 6.5), gridspec_kw={"width_ratios": ratios})
    disks = None
    for ax, (label, a, eta), frame in zip(axes, cases, frames):
        side = ">" if eta == high else "<"
        eta_text = rf"$\eta$ = {eta:g} ({side} $\eta^*$)"
        if a is None:
            _missing(ax, "no run at this eta yet")
            ax.set_title(f"({label})\n{eta_text}", fontsize=8)
            continue
        row = _point(results, b, eta, a)
        state = row["state"] if isinstance(row["state"], str) else "not analysed"
        title = f"({label}) a = {a:g} d\n{eta_text}\n{state}"
        if frame is None:
            _missing(ax, "no dump")
            ax.set_title(title, fontsize=8)
            continue
        structure = frame_structure(frame.positions, a, area_fraction=False)
        edges = np.where(structure.solid, "k", "none")
        # |psi_6| of a disk with one or two bonds is 1 or high by construction: grey them out
        order = np.ma.masked_where(structure.coordination < 3, structure.psi6)
        disks = EllipseCollection(np.ones(frame.n_atoms), np.ones(frame.n_atoms), np.zeros(frame.n_atoms),
                                  units="xy", offsets=frame.positions, offset_transform=ax.transData,
                                  array=order, cmap=PSI6_COLOURS, clim=(0.0, 1.0), edgecolors=edges,
                                  linewidths=0.6)
        ax.add_collection(disks)
        for x in (-a / 2, a / 2):
            ax.axvline(x, color="k", lw=1)
        ax.axhline(0.0, color="k", lw=2)
        ax.set_xlim(-a / 2 - 0.5, a / 2 + 0.5)
        ax.set_xticks([0] if a < 10 else [-a / 2, a / 2])
        ax.tick_params(axis="x", labelsize=7)
        ax.set_ylim(-0.5, top)
        ax.set_aspect("equal")
        ax.set_title(title + f", t = {frame.step * estimators.run_params(row).time_step:.0f} " + r"$\tau$"
                     + f"\nsolid {structure.solid_fraction:.2f}", fontsize=8)
        ax.set_xlabel(r"$x$ [$d$]")
        ax.set_ylabel(r"$y$ [$d$]", labelpad=0)
    if disks is not None:
        fig.colorbar(disks, ax=list(axes), shrink=0.6, pad=0.02,
                     label=r"$|\psi_6|$ (grey: < 3 contacts; black rim: solid disk)")
    fig.suptitle(f"Fig. 1: last dump frame, b = {b:g} d", fontsize=10, y=1.04)   # above the 4-line titles
    return _save(fig, directory, "fig1_snapshots", tight_layout=False)   # it cannot fit a bar shared by 4 axes


# ----- Figs. 2, 5, 6: P(L) -----------------------------------------------------------------

def _plot_p_of_L(ax, row, label: str, log: bool = False, **style) -> bool:
    table = None if row is None else _analysis_table(row, "p_of_L")
    if table is None:
        return False
    density = table["density"].where(table["density"] > 0) if log else table["density"]
    ax.plot(table["centre"], density, drawstyle="steps-mid", label=label, **style)
    return True


def _finish_p_of_L_axes(ax, drawn: list) -> None:
    """Legend and labels of a P(L) panel, or a note when none of its curves could be drawn."""
    if not any(drawn):
        _missing(ax, "no analysed run")
        return
    ax.legend(fontsize=7)
    ax.set_xlabel(L_LABEL)
    ax.set_ylabel(P_OF_L_LABEL)


def figure2(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """P(L) in (a) each eta's narrowest pipe (a << b) and (b) its widest (a >> b in a grid to 5 b; a
    search stops near a*), every eta."""
    b = preset.figure3_bed_height
    etas = [eta for eta in preset.etas_for(b) if _widths(results, b, eta)]
    fig, axes = subplots(1, 2, figsize=(10, 4))
    for ax, end, tag in zip(axes, (0, -1), ("(a) narrowest", "(b) widest")):
        widths = {eta: _widths(results, b, eta)[end] for eta in etas}
        common = len(set(widths.values())) == 1
        drawn = [_plot_p_of_L(ax, row, f"{_eta_label(row)}" + ("" if common else f", a = {a:g} d")
                              + f": {row['state']}")
                 for eta, a in widths.items() if (row := _point(results, b, eta, a)) is not None]
        _finish_p_of_L_axes(ax, drawn)
        if common and widths:
            a = next(iter(widths.values()))
            where = f"a = {a:g} d = {a / b:.2g} b"
        else:
            where = "each eta's widest width" if end else "each eta's narrowest width"
        ax.set_title(f"{tag}: {where}, b = {b:g} d", fontsize=10)
    return _save(fig, directory, "fig2_p_of_L")


def _around_sigma(results: pd.DataFrame, b: float, eta: float) -> tuple[list[float], float]:
    """Widths within [sigma/2, 2 sigma] of this (b, eta) (all widths if sigma is unknown), and sigma [d]."""
    sigma = estimators.cluster_length(results, b, eta)
    widths = _widths(results, b, eta)
    if not math.isfinite(sigma):
        return widths, sigma
    near = [a for a in widths if 0.5 * sigma <= a <= 2.0 * sigma]
    return near or widths, sigma


def figure5(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """P(L) for several widths around sigma, (a) the lowest and (b) the highest eta."""
    b = preset.figure5_bed_height
    fig, axes = subplots(1, 2, figsize=(11, 4.2))
    etas = preset.etas_for(b)
    for ax, eta, tag in zip(axes, (min(etas), max(etas)), ("(a)", "(b)")):
        widths, sigma = _around_sigma(results, b, eta)
        colours = colormaps["viridis"](np.linspace(0, 0.9, len(widths)))
        drawn = []
        for a, colour in zip(widths, colours):
            row = _point(results, b, eta, a)
            ratio = f", a/σ = {a / sigma:.2f}" if math.isfinite(sigma) else ""
            drawn.append(_plot_p_of_L(ax, row, f"a = {a:g} d{ratio}: {row['state']}", color=colour))
        _finish_p_of_L_axes(ax, drawn)
        flat = estimators.flat_at(results, b, eta)
        ax.set_title(f"{tag} " + rf"$\eta$ = {eta:g}, b = {b:g} d, σ = {sigma:.1f} d "
                     f"({'flat region' if flat else 'no flat region'} at a = {preset.narrow_width:g} d)", fontsize=9)
    return _save(fig, directory, "fig5_p_of_L_widths")


def figure6(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """Semi-log P(L) at the highest eta for a < sigma, a ~ sigma and a > sigma, with the two ML fits."""
    b = preset.figure5_bed_height
    eta = max(preset.etas_for(b))
    sigma = estimators.cluster_length(results, b, eta)
    widths = _widths(results, b, eta)
    fig, ax = subplots(figsize=(7, 4.5))
    if not math.isfinite(sigma):
        _missing(ax, f"no cluster length sigma at a = {preset.narrow_width:g} d: widths cannot be placed")
        return _save(fig, directory, "fig6_semilog")
    chosen = sorted({min(widths, key=lambda a: abs(a - f * sigma)) for f in (0.5, 1.0, 1.5)})
    drawn, lowest = False, math.inf
    for a, colour in zip(chosen, ("tab:blue", "tab:orange", "tab:green")):
        row = _point(results, b, eta, a)
        label = f"a = {a:g} d (a/σ = {a / sigma:.2f}), {alpha_text(row['alpha'])}: {row['state']}"
        if not _plot_p_of_L(ax, row, label, log=True, color=colour):
            continue
        drawn = True
        table = _analysis_table(row, "p_of_L")
        lowest = min(lowest, float(table["density"][table["density"] > 0].min()))
        if row["state"] == "2D":          # the two fits describe a peak at L = 0 only
            continue
        L = np.linspace(0.0, float(table["centre"].max()), 200)
        g0, g1 = row["gamma0"], row["gamma1"]
        ax.plot(L, 2 * np.sqrt(g0 / np.pi) * np.exp(-g0 * L * L), color=colour, ls="--", lw=0.8)
        ax.plot(L, g1 * np.exp(-g1 * L), color=colour, ls=":", lw=0.8)
    if not drawn:
        _missing(ax, "no analysed run")
    else:
        ax.set_yscale("log")
        ax.set_ylim(bottom=lowest / 3)             # the data, not a fit's tail, set the range
        ax.legend(fontsize=7, title=r"dashed: $e^{-\gamma_0 L^2}$, dotted: $e^{-\gamma_1 L}$ (ML fits; not for 2D)",
                  title_fontsize=7)
        ax.set_xlabel(L_LABEL)
        ax.set_ylabel(P_OF_L_LABEL)
    ax.set_title(rf"Fig. 6: $\eta$ = {eta:g} ($e'$ = {estimators.inelasticity_of(results, b, eta):.4f}), "
                 f"b = {b:g} d, σ = {sigma:.1f} d", fontsize=9)
    return _save(fig, directory, "fig6_semilog")


# ----- Figs. 3, 4: packing profiles and their lengths --------------------------------------

def _search_bed_height(preset, measured) -> float | None:
    """b of Figs. 3-4's search: Fig. 3's b if it was searched, else the first searched b (None without any)."""
    searched = sorted(measured.searches)
    if not searched:
        return None
    return preset.figure3_bed_height if preset.figure3_bed_height in searched else searched[0]


def figure3(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """Profiles of centres per d x d cell (the paper's packing fraction) against y - y_CM of the transition
    search's runs at the narrow width, across eta* (solid: flat region; dashed: none)."""
    a, b = preset.narrow_width, _search_bed_height(preset, measured)
    fig, ax = subplots(figsize=(11, 5))
    points = measured.points[measured.points["bed_height"] == b].sort_values("eta") if b is not None else None
    drawn = False
    if points is not None and len(points):
        colours = colormaps["viridis"](np.linspace(0, 0.9, len(points)))
        for (_, row), colour in zip(points.iterrows(), colours):
            table = _analysis_table(row, "packing_profile")
            if table is None:
                continue
            drawn = True
            flat = bool(row["search_flat"])
            ax.plot(table["offset"], table["value"], color=colour, lw=0.5, alpha=0.5)
            ax.plot(table["offset"], table["smoothed"], color=colour, lw=1.4, ls="-" if flat else "--",
                    label=rf"$\eta$ = {row['eta']:.3g} ($e'b'$ = {row['search_eb']:.3f}): h = {row['search_h']:.1f} d"
                          + (", flat" if flat else ""))
    if drawn:
        level = float(points["close_packed_level"].dropna().iloc[0])    # the summaries' level of this pipe
        ax.axhline(level, color="grey", lw=0.8, ls=":", label=f"close-packed pipe ({level:.3g} per cell)")
        ax.axhline(PACKED_FRACTION * level, color="grey", lw=0.8, ls="-.",
                   label=f"random close packing ({PACKED_FRACTION:.3f} of it): least plateau of an "
                         "'almost completely packed' solid")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), title=CELL_COUNT_NOTE, title_fontsize=7)
        ax.set_xlim(-2.5 * b, 2.5 * b)                 # the bed and its dilute tails, not the whole gas
        ax.set_ylim(0.0, max(ax.get_ylim()[1], 1.05 * level))      # the close-packed line inside the axes
        ax.set_xlabel(r"$y - y_{CM}$ [$d$]")
        ax.set_ylabel(CELL_COUNT_LABEL + " (the paper's packing fraction)")
        search = measured.searches[b]
        title = (f"Fig. 3: a = {a:g} d, b = {b:g} d, the runs of the search for eta* "
                 f"(eta* in ({search['eta_bracket'][0]:.3g}, {search['eta_bracket'][1]:.3g}])\n"
                 "thin: d-cell profile, thick: 2 d Gaussian smoothing; solid: flat region, dashed: none")
    else:
        _missing(ax, "no analysed run of a transition search")
        title = f"Fig. 3: a = {a:g} d"
    ax.set_title(title, fontsize=9)
    return _save(fig, directory, "fig3_packing")


def _exponent_fit_text(fit: estimators.ExponentFit) -> str:
    """β with its interval and (e'b')*, saying where either is only a bound of the fit."""
    beta = f"β = {fit.exponent:.2f} [{fit.interval[0]:.2f}, {fit.interval[1]:.2f}]"
    if not fit.bounded:
        beta += " (the data do not bound it)"
    critical = (f"(e'b')* at bound (≤ first point {fit.critical:.3f})" if fit.critical_at_bound
                else f"(e'b')* = {fit.critical:.3f}")
    return f"{beta}, {critical}"


def _figure4a(ax, results: pd.DataFrame, preset, measured) -> None:
    """h'/b'^2 against e'b': every search point and narrow sweep run, the fit of Eq. (3) per b with its
    exponent, the (e'b')* bracket of each b shaded, and the paper's law (its h0 fitted to our flat points).
    Colour tells b', marker the kind of point; the legend sits below the axes."""
    flat = estimators.flat_points(results, measured.points, preset)
    narrow = estimators.narrow_rows(results, preset) if "flat_region" in results else pd.DataFrame()
    shown = [measured.points["search_eb"]] + ([narrow["eb_used"]] if len(narrow) else [])
    values = pd.concat(shown).dropna() if shown else pd.Series(dtype=float)
    if values.empty:
        _missing(ax, "no transition search and no analysed narrow run")
        return
    x_max = 1.15 * float(values.max())
    fits = estimators.exponent_fits(flat, measured.searches)
    bed_heights = sorted(set(measured.points["bed_height"]) | set(narrow.get("bed_height", [])))
    min_flat = preset.transition.min_flat_length
    kinds = {("o", "full"): "search, flat region", ("o", "none"): f"search, h < {min_flat:g} d",
             ("s", "full"): f"sweep ({preset.run_time:g} τ), flat region", ("s", "none"): "sweep, not flat"}
    used, handles, notes = set(), [], []
    for b, colour in zip(bed_heights, colormaps["tab10"].colors):
        at_b = measured.points[measured.points["bed_height"] == b]
        sweep = narrow[narrow["bed_height"] == b] if len(narrow) else narrow
        for marker, table, eb, h in (("o", at_b, "search_eb", "search_h_over_b2"),
                                     ("s", sweep, "eb_used", "h_over_b2")):
            if not len(table):
                continue
            is_flat = table["search_flat" if marker == "o" else "flat"].astype(bool)
            for mask, fill in ((is_flat, "full"), (~is_flat, "none")):
                if mask.any():
                    ax.plot(table[eb][mask], table[h][mask], marker, fillstyle=fill, color=colour, ls="none",
                            ms=6 if marker == "o" else 7)
                    used.add((marker, fill))
        text = f"b' = {b:g}"
        if b in measured.searches:
            low, high = measured.searches[b]["eb_bracket"]
            if low > 0 and math.isfinite(high):
                ax.axvspan(low, high, color=colour, alpha=0.15)
                text += f": (e'b')* in ({low:.3g}, {high:.3g}]"
        fit = fits.get(b)
        if isinstance(fit, estimators.ExponentFit):         # over the points it was fitted to, from its (e'b')*
            grid = np.linspace(fit.critical, float(flat[flat["bed_height"] == b]["eb"].max()), 300)
            ax.plot(grid, plateau_law(grid, fit.amplitude, fit.critical, fit.exponent), "-", color=colour, lw=1.2)
            text += f"\n  fit: {_exponent_fit_text(fit)}"
        elif fit is not None:
            notes.append(f"b' = {b:g}: {fit} flat point(s), no fit (>= 4 needed)")
        handles.append(Line2D([], [], color=colour, lw=1.2 if isinstance(fit, estimators.ExponentFit) else 6,
                              alpha=1.0 if isinstance(fit, estimators.ExponentFit) else 0.4, label=text))
    handles += [Line2D([], [], marker=marker, fillstyle=fill, color="dimgrey", ls="none", label=label)
                for (marker, fill), label in kinds.items() if (marker, fill) in used]
    if measured.searches:
        handles.append(Patch(color="dimgrey", alpha=0.15, label="shaded: the search's (e'b')* bracket"))
    above = flat[flat["eb"] > PAPER_PLATEAU_CRITICAL]
    if len(above):
        f = np.abs(above["eb"].to_numpy() - PAPER_PLATEAU_CRITICAL) ** PAPER_PLATEAU_EXPONENT
        amplitude = float(np.sum(f * above["h_over_b2"].to_numpy()) / np.sum(f * f))
        grid = np.linspace(PAPER_PLATEAU_CRITICAL, x_max, 300)
        handles += ax.plot(grid, plateau_law(grid, amplitude), "k--", lw=1,
                           label=f"paper: h0 |e'b' − 0.282|^0.3 (h0 = {amplitude:.3g} fitted to our flat points)")
    handles += [ax.axvline(PAPER_PLATEAU_CRITICAL, color="grey", lw=0.6, ls=":", label=PAPER_CRITICAL_LABEL)]
    ax.set_xlim(0, x_max)
    heights = pd.concat([measured.points["search_h_over_b2"]] + ([narrow["h_over_b2"]] if len(narrow) else [])).dropna()
    ax.set_ylim(-0.002, 1.1 * max(float(heights.max()) if len(heights) else 0.0, 0.01))
    ax.set_xlabel(r"$e'b'$ ($e'$ measured in LAMMPS)")
    ax.set_ylabel(r"$h'/b'^2$")
    ax.set_title(f"(a) flat-region length, a = {preset.narrow_width:g} d" + "".join(f"\n({n})" for n in notes),
                 fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.13), ncol=2, frameon=False)


def figure4(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """(a) h'/b'^2 (transition searches and narrow sweep runs) and (b) sigma'/b' (narrow sweep runs)
    against e'b', with the paper's and our fits."""
    narrow = estimators.narrow_rows(results, preset) if "flat_region" in results else pd.DataFrame()
    fig, axes = subplots(1, 2, figsize=(13, 5))
    _figure4a(axes[0], results, preset, measured)
    if narrow.empty:
        _missing(axes[1], "no analysed narrow run")
        return _save(fig, directory, "fig4_scaling")
    x_max = 1.2 * float(narrow["eb_used"].max())
    ax = axes[1]
    for b in sorted(narrow["bed_height"].unique()):
        sel = narrow["bed_height"] == b
        ax.errorbar(narrow["eb_used"][sel], narrow["sigma_over_b"][sel], yerr=narrow["sigma_over_b_error"][sel],
                    fmt="o", label=f"b' = {b:g}")
    grid = np.linspace(0.05, max(x_max, 0.3), 300)
    ax.plot(grid, paper_cluster_length(grid), "k--", lw=1, label="paper: 0.0255/x² - 0.105/x + 0.98")
    cluster = estimators.cluster_fit(narrow)
    if cluster.coefficients is not None:           # over the e'b' of the points fitted, not beyond them
        c2, c1, c0 = cluster.coefficients
        fitted = narrow["eb_used"][narrow["sigma_over_b"].notna()]
        x = np.linspace(float(fitted.min()), float(fitted.max()), 300)
        ax.plot(x, c2 / x ** 2 + c1 / x + c0, "r-", lw=1,
                label=f"ours: {c2:.3g}/x² {c1:+.3g}/x {c0:+.3g}, x = e'b' (over our points)")
    finite = narrow["sigma_over_b"].dropna()
    top = 2.0 * float(finite.max()) if len(finite) else 3.0
    ax.set_ylim(0, max(top, 1.5))
    ax.set_xlim(0, x_max)
    ax.set_xlabel(r"$e'b'$")
    ax.set_ylabel(r"$\sigma'/b'$")
    ax.set_title("(b) cluster length" + ("" if cluster.coefficients is not None else f"\n({cluster.note})"), fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, directory, "fig4_scaling")


# ----- Fig. 7 ------------------------------------------------------------------------------

def _bed_legend(ax, bed_heights: list[float], extra: list, title: str) -> None:
    """The legend of a phase diagram, under the axes in two columns: ``extra`` handles, then one marker per b'."""
    handles = extra + [Line2D([], [], marker=BED_MARKERS[i % len(BED_MARKERS)], color=BED_COLOURS[i % len(BED_COLOURS)],
                              mfc="white", ls="none", label=f"b' = {b:g}") for i, b in enumerate(bed_heights)]
    ax.legend(handles=handles, fontsize=7, title=title, title_fontsize=7, loc="upper center",
              bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)


def _critical_bands(ax, bed_heights: list[float], critical: dict | None) -> list:
    """Our (e'b')* bracket at each of ``bed_heights`` (``critical``: b -> (low, high)) shaded in that b's
    colour; returns the legend handle, or none where no bracket is finite."""
    drawn = False
    for i, b in enumerate(bed_heights):
        low, high = (critical or {}).get(b, (math.nan, math.nan))
        if low > 0 and math.isfinite(high):
            ax.axvspan(low, high, color=BED_COLOURS[i % len(BED_COLOURS)], alpha=0.25, lw=0, zorder=0)
            drawn = True
    return [Patch(color="dimgrey", alpha=0.25, label="our (e'b')* bracket, in the colour of its b'")] if drawn else []


def figure7(results: pd.DataFrame, preset, directory: Path, measured) -> list[Path]:
    """Phase diagram in (e'b', a'/b'): the state of every point (the search's verdict where a search
    judged it: :func:`~lmpgran.paper.estimators.verdict`) as its colour, its b' as its marker, the
    boundary a = sigma, the paper's and ours (one line per b', in its marker and colour), and our
    (e'b')* bracket of each b' (the transition stage's, ``measured``) shaded."""
    fig, ax = subplots(figsize=(8, 7))
    states = results.apply(estimators.verdict, axis=1) if len(results) else pd.Series(dtype=object)
    x = results.apply(estimators.eb_of, axis=1) if len(results) else pd.Series(dtype=float)
    y = results["width"] / results["bed_height"] if len(results) else pd.Series(dtype=float)
    bed_heights = sorted(results["bed_height"].unique()) if len(results) else []
    narrow = estimators.narrow_rows(results, preset)
    if len(results):               # the shifted markers are not counted by autoscaling: their data are
        ax.update_datalim(np.column_stack([x, y]))
    seen = set()
    for i, b in enumerate(bed_heights):
        marker, colour = BED_MARKERS[i % len(BED_MARKERS)], BED_COLOURS[i % len(BED_COLOURS)]
        shifted = _bed_shift(ax, i, len(bed_heights))
        at_b = (results["bed_height"] == b).to_numpy()
        for state, fill in STATE_COLOURS.items():
            sel = at_b & (states == state).to_numpy()
            if sel.any():
                ax.scatter(x[sel], y[sel], marker=marker, color=fill, edgecolors="white", linewidths=0.4, s=40,
                           alpha=0.8, zorder=3, transform=shifted)
                seen.add(state)
        lost = at_b & ~states.isin(list(STATE_COLOURS)).to_numpy()
        if lost.any():
            ax.scatter(x[lost], y[lost], marker="x", color="grey", zorder=3, transform=shifted)
            seen.add("lost")
        line = narrow[narrow["bed_height"] == b].sort_values("eb_used")
        if len(line):
            ax.plot(line["eb_used"], line["sigma_over_b"], marker=marker, color=colour, ms=5, lw=0.8, mfc="white",
                    zorder=4, transform=shifted)
    extra = [Patch(color=colour, label=state + (" at the cap" if state == "undecided" else ""))
             for state, colour in STATE_COLOURS.items() if state in seen]
    if "lost" in seen:
        extra.append(Line2D([], [], marker="x", color="grey", ls="none", label="not analysed / failed"))
    x_max = 1.2 * float(x.max()) if len(x) else 1.0
    grid = np.linspace(0.08, x_max, 200)
    extra += ax.plot(grid, paper_cluster_length(grid), "k--", lw=1, label="a = σ, σ from the paper's Eq. (4)")
    if len(narrow):
        extra.append(Line2D([], [], color="dimgrey", marker="o", mfc="white", lw=0.8,
                            label=f"a = σ, our σ at a = {preset.narrow_width:g} d"))
    extra += [ax.axvline(PAPER_PLATEAU_CRITICAL, color="grey", lw=0.6, ls=":", label=PAPER_CRITICAL_LABEL)]
    extra += _critical_bands(ax, bed_heights, measured.eb_brackets)
    ax.set_yscale("log")
    for axis_formatter in (ax.yaxis.set_major_formatter, ax.yaxis.set_minor_formatter):
        axis_formatter(ticker.FormatStrFormatter("%g"))
    ax.set_xlim(0, x_max)
    ax.set_xlabel(r"$e'b'$")
    ax.set_ylabel(r"$a'/b'$")
    ax.set_title("Fig. 7: effective dimension (state of P(L), L = |Σ x v_y|/N)", fontsize=9)
    _bed_legend(ax, bed_heights, extra, "colour: state; marker: b'\n(b' markers shifted apart sideways)")
    return _save(fig, directory, "fig7_phase_diagram")


def boundary_phase_diagram(record: dict, path: str | Path, critical: dict | None = None) -> list[Path]:
    """Fig. 7 of an adaptive study (boundary.json): each line's a* bracket [widest 1D, narrowest 2D) in
    a'/b' against its e'b', with the paper's a = sigma (Eq. 4).  A bracket is a bar from a filled marker
    (its 1D end, in the bracket) to a hollow one (its 2D or bistable end, outside it), one marker and
    colour per b'; a bracket open on one side is an arrow from its known end; an undecided or unfinished
    line's bar is dashed.  A replicate (another seed at an end of the bracket) against it
    (``replicates_against``) is a black cross at its width, and the bracket over every seed
    (``a_star_any_seed``), where it differs, a pale bar behind.  Where seeds disagree, a*_0.5 of the
    binomial GLM (``a_star_p``) is a grey diamond with its 95 % interval beside the bracket; where they
    agree (verdicts separated: no estimate) the interval alone, a grey bar with caps (none drawn where
    it is open).  ``critical`` (b -> our (e'b')* bracket), where given, is shaded in each b's colour."""
    fig, ax = subplots(figsize=(8, 7))
    bed_heights = sorted({line["bed_height"] for line in record["lines"]})
    seen = set()
    for line in record["lines"]:
        b, x = line["bed_height"], line["eb"]
        i = bed_heights.index(b)
        marker, colour = BED_MARKERS[i % len(BED_MARKERS)], BED_COLOURS[i % len(BED_COLOURS)]
        shifted = _bed_shift(ax, i, len(bed_heights))
        low, high = (v / b for v in line["a_star"])
        resolved = line["done"] and line["note"].startswith("resolved")
        seen.add("resolved" if resolved else "open")
        style = {"color": colour, "lw": 1.6, "ls": "-" if resolved else "--", "transform": shifted, "zorder": 3}
        if math.isfinite(high) and low > 0:
            ax.plot([x, x], [low, high], **style)
        else:                        # open on one side: an arrow from the end that was measured
            end, towards = (high, 0.8 * high) if math.isfinite(high) else (low, 1.25 * low)
            ax.annotate("", (x, towards), (x, end), xycoords=shifted,
                        arrowprops={"arrowstyle": "->", "color": colour, "ls": style["ls"]})
        if low > 0:
            ax.plot([x], [low], marker, color=colour, ms=6, transform=shifted, zorder=4)
        if math.isfinite(high):
            ax.plot([x], [high], marker, color=colour, mfc="white", ms=6, transform=shifted, zorder=4)
        any_low, any_high = (v / b for v in line.get("a_star_any_seed", line["a_star"]))
        if (any_low, any_high) != (low, high) and any_low > 0 and math.isfinite(any_high):
            ax.plot([x, x], [any_low, any_high], color=colour, alpha=0.3, lw=7, solid_capstyle="butt", zorder=1,
                    transform=shifted)
            seen.add("any seed")
        median = next((c for c in line.get("a_star_p", []) if c["level"] == 0.5), None)
        beside = _bed_shift(ax, i + 0.3, len(bed_heights))
        if median is not None and median["estimate"] is not None:
            low_end, high_end = (v if v is not None else median["estimate"] for v in median["interval"])
            ax.errorbar([x], [median["estimate"] / b], yerr=[[(median["estimate"] - low_end) / b],
                                                              [(high_end - median["estimate"]) / b]],
                        fmt="D", color="dimgrey", ms=4, capsize=3, lw=0.8, zorder=5, transform=beside)
            seen.add("glm")
        elif median is not None and median["separated"] and None not in median["interval"]:
            low_end, high_end = (v / b for v in median["interval"])
            ax.errorbar([x], [(low_end + high_end) / 2], yerr=[[(high_end - low_end) / 2]], fmt="none",
                        color="dimgrey", capsize=3, lw=0.8, zorder=5, transform=beside)
            seen.add("separated")
        against = set(line.get("replicates_against", []))
        for replicate in line.get("replicates", []):
            if replicate["run_id"] in against:
                ax.plot([x], [replicate["width"] / b], "x", color="black", ms=8, zorder=5, transform=shifted)
                seen.add("replicate")
    extra = [Line2D([], [], color="dimgrey", marker="o", mfc="white", lw=1.6,
                    label="a* bracket [1D, 2D): filled end 1D, hollow end 2D/bistable")]
    if "open" in seen:
        extra.append(Line2D([], [], color="dimgrey", lw=1.6, ls="--",
                            label="line not resolved (undecided or unfinished)"))
    if "any seed" in seen:
        extra.append(Line2D([], [], color="dimgrey", alpha=0.3, lw=7,
                            label="bracket over both seeds, where it differs"))
    if "glm" in seen:
        extra.append(Line2D([], [], marker="D", color="dimgrey", ms=4, ls="none",
                            label="a*_0.5 from a binomial GLM over the seeds, 95 % interval (open ends: none drawn)"))
    if "separated" in seen:
        extra.append(Line2D([], [], color="dimgrey", lw=0.8, marker="_", ms=6,
                            label="95 % interval of a*_0.5 where the seeds agree (no estimate: verdicts separated)"))
    if "replicate" in seen:
        extra.append(Line2D([], [], marker="x", color="black", ms=8, ls="none",
                            label="another seed against the bracket"))
    eb = [line["eb"] for line in record["lines"]]
    grid = np.linspace(0.08, 1.2 * max(eb), 200)
    extra += ax.plot(grid, paper_cluster_length(grid), "k--", lw=1, label="a = σ, σ from the paper's Eq. (4)")
    extra += [ax.axvline(PAPER_PLATEAU_CRITICAL, color="grey", lw=0.6, ls=":", label=PAPER_CRITICAL_LABEL)]
    extra += _critical_bands(ax, bed_heights, critical)
    ends = [v / line["bed_height"] for line in record["lines"] for v in line["a_star"] if 0 < v < math.inf]
    if ends:              # the brackets, not Eq. (4)'s rise towards e'b' = 0, set the height
        ax.set_ylim(0.8 * min(ends), 1.25 * max(ends))
    ax.set_xlim(0, 1.2 * max(eb))
    ax.set_xlabel(r"$e'b'$")
    ax.set_ylabel(r"$a'/b'$ at the boundary ($a^*$ bracket)")
    ax.set_title("Fig. 7: phase diagram from the a* search", fontsize=9)
    _bed_legend(ax, bed_heights, extra, "marker and colour: b'\n(b' shifted apart sideways)")
    path = Path(path)
    return _save(fig, path.parent, path.stem)


FIGURES = {"fig1_snapshots": (figure1, "Fig. 1: snapshots in the narrowest and the widest pipe, eta above and "
                                       "below eta*"),
           "fig2_p_of_L": (figure2, "Fig. 2: P(L) in the narrowest and the widest pipe"),
           "fig3_packing": (figure3, "Fig. 3: disk centres per d x d cell (the paper's packing fraction) at the "
                                     "narrow width across eta*"),
           "fig4_scaling": (figure4, "Fig. 4: h'/b'^2 and sigma'/b' against e'b'"),
           "fig5_p_of_L_widths": (figure5, "Fig. 5: P(L) for widths around sigma, eta below and above eta*"),
           "fig6_semilog": (figure6, "Fig. 6: semi-log P(L) for a < sigma, a ~ sigma, a > sigma"),
           "fig7_phase_diagram": (figure7, "Fig. 7: phase diagram in (e'b', a'/b')")}


class DrawnFigure(NamedTuple):
    """One figure as drawn: its caption and its files (PNG, then SVG)."""

    caption: str
    paths: tuple[Path, ...]


def draw_all(results: pd.DataFrame, preset, directory: str | Path, measured) -> dict[str, DrawnFigure]:
    """Draw every figure of :data:`FIGURES` into ``directory``; returns name -> its caption and files.

    ``measured`` is the transition stage's :class:`~lmpgran.paper.solid_transition.TransitionResults`.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return {name: DrawnFigure(caption, tuple(draw(results, preset, directory, measured)))
            for name, (draw, caption) in FIGURES.items()}


def long_run_figures(long: pd.DataFrame, directory: str | Path) -> dict[str, DrawnFigure]:
    """Claim II's long runs as their analyses drew them (L(t) with the two-state model's 1D state
    shaded, the solid fraction under it, the dwell histograms beside), copied into ``directory`` as
    claim2_b<b>_eta<eta>_a<a>; runs without an analysis are left out (the report lists them)."""
    import shutil

    drawn = {}
    directory = Path(directory)
    for row in long.to_dict("records") if len(long) else []:
        if isinstance(row["analysis_error"], str) or not isinstance(row.get("analysis_dir"), str):
            continue
        source = Path(row["run_path"]) / row["analysis_dir"] / "L_time.png"
        name = f"claim2_b{row['bed_height']:g}_eta{row['eta']:g}_a{row['width']:g}"
        paths = tuple(directory / f"{name}{suffix}" for suffix in (".png", ".svg"))
        for path, suffix in zip(paths, (".png", ".svg")):
            shutil.copyfile(source.with_suffix(suffix), path)
        drawn[name] = DrawnFigure(
            f"Claim II, a long run {row['side']} eta* (b' = {row['bed_height']:g}, eta = {row['eta']:g}, "
            f"a = {row['width']:g} d, {row['run_time']:g} τ, run {row['run_id']}): L(t) with the two-state "
            "model's low (1D) state shaded, the solid fraction under it, the complete dwells of each state beside",
            paths)
    return drawn
