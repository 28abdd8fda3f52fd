"""Figures of one run (PNG, drawn off-screen with matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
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
