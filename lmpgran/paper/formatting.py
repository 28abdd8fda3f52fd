"""How the claims and the report write numbers: significant digits, "n/a" and "∞" for missing and infinite values."""

from __future__ import annotations

import math


def number(value, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits; "n/a" for None or NaN, "∞" / "-∞" for infinities."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a" if value is None or math.isnan(value) else ("∞" if value > 0 else "-∞")
    return f"{value:.{digits}g}"


def plus_minus(value, error, digits: int = 3) -> str:
    """``value ± error`` (the error to 2 significant digits), or the value alone when the error is not finite."""
    return number(value, digits) + (f" ± {number(error, 2)}" if error is not None and math.isfinite(error) else "")


def duration(value) -> str:
    """A time [tau] in whole tau from 100 tau on, else as :func:`number`."""
    return f"{value:.0f}" if isinstance(value, (int, float)) and math.isfinite(value) and abs(value) >= 100 else number(value)
