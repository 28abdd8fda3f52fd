"""Figures of one run (PNG, drawn off-screen with matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def plot_series(series: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """L(t) [d^2/tau], CM_y(t) [d] and KE(t) [m d^2/tau^2] stacked over time [tau]."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, column, label in zip(axes, ("L", "cm_y", "ke"),
                                 (r"$L=\sum|x v_y|/N$ [$d^2/\tau$]", r"$CM_y$ [$d$]", r"KE [$m d^2/\tau^2$]")):
        ax.plot(series["time"], series[column], lw=0.6)
        ax.set_ylabel(label)
    axes[-1].set_xlabel(r"time [$\tau$]")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_distributions(edges: np.ndarray, densities: dict[str, np.ndarray], path: str | Path, xlabel: str) -> Path:
    """Histogram densities sharing ``edges``, linear and semi-log side by side."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    centres = 0.5 * (edges[1:] + edges[:-1])
    for label, density in densities.items():
        for ax in axes:
            ax.step(centres, density, where="mid", label=label)
    axes[1].set_yscale("log")
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.set_ylabel("probability density")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
