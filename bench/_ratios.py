"""Summary of A/B timings taken in alternation within one run (shared, noisy machine)."""

from __future__ import annotations

import statistics


def report(label: str, times_a: list[float], times_b: list[float], target: float) -> None:
    """Print the median and min/max of the pairwise ratios a_i/b_i, and the ratio of the fastest
    runs min(a)/min(b) (interference only ever slows a run down)."""
    ratios = [a / b for a, b in zip(times_a, times_b, strict=True)]
    median = statistics.median(ratios)
    verdict = "met" if median <= target else "NOT met"
    print(f"{label}: median ratio {median:.4f}, pairwise min {min(ratios):.4f} max {max(ratios):.4f} "
          f"({len(ratios)} pairs), fastest-run ratio {min(times_a) / min(times_b):.4f}; "
          f"target <= {target:g}: {verdict}")
