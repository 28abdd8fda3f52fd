"""Progress of long work: a bar on a terminal, a line now and then in a log file or a notebook.

On a terminal (stderr a TTY) a tqdm bar; elsewhere a line on stderr at most every
:data:`LINE_SECONDS` (``$LMPGRAN_PROGRESS_SECONDS``), ``[HH:MM:SS] <what>: n/total <unit> (p %), ...``,
and a closing line when any was printed; nothing when disabled.  tqdm is imported only for a bar.
"""

from __future__ import annotations

import os
import sys
import time

#: least time between two progress lines outside a terminal [s]
LINE_SECONDS = 30.0
#: environment variable that sets another interval [s]
LINE_SECONDS_VARIABLE = "LMPGRAN_PROGRESS_SECONDS"


def line_seconds() -> float:
    """The interval of progress lines [s]: $LMPGRAN_PROGRESS_SECONDS if it is a number > 0, else LINE_SECONDS."""
    try:
        value = float(os.environ.get(LINE_SECONDS_VARIABLE, LINE_SECONDS))
    except ValueError:
        return LINE_SECONDS
    return value if value > 0 else LINE_SECONDS


class ProgressView:
    """Progress of ``total`` units of work, ``initial`` already done.

    ``enabled``: True a bar, False nothing, None (default) a bar on a terminal and lines elsewhere.
    """

    def __init__(self, total: int, initial: int = 0, unit: str = "step", desc: str = "", enabled: bool | None = None):
        self.total, self.n, self.unit, self.desc = total, initial, unit, desc
        self.postfix = ""
        self.bar, self.lines = None, False
        if enabled or (enabled is None and sys.stderr.isatty()):
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, unit=unit, desc=desc, dynamic_ncols=True)
        elif enabled is None:
            self.lines = True
            self.every = line_seconds()
            self.last_line = time.monotonic()
            self.printed_at = None            # the n of the last line printed

    def __enter__(self) -> "ProgressView":
        return self

    def update_to(self, n: int, postfix: str = "") -> None:
        """Done: ``n`` units, with ``postfix`` (rates, times) shown beside them."""
        step, self.n, self.postfix = n - self.n, n, postfix
        if self.bar is not None:
            if step > 0:
                self.bar.update(step)
            if postfix:
                self.bar.set_postfix_str(postfix)
        elif self.lines and time.monotonic() - self.last_line >= self.every:
            self._line()

    def update(self, step: int = 1) -> None:
        """``step`` more units done."""
        self.update_to(self.n + step, self.postfix)

    def _line(self) -> None:
        share = f" ({100.0 * self.n / self.total:.0f} %)" if self.total else ""
        print(f"[{time.strftime('%H:%M:%S')}] {self.desc}: {self.n}/{self.total} {self.unit}s{share}"
              + (f", {self.postfix}" if self.postfix else ""), file=sys.stderr, flush=True)
        self.last_line, self.printed_at = time.monotonic(), self.n

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.lines and self.printed_at not in (None, self.n):
            self._line()

    def __exit__(self, *exc) -> None:
        self.close()
