"""The one progress display of long work (docs/interface.md "Logging and progress"): tqdm on stderr.

On a terminal, a live line redrawn at most ten times a second. When stderr is not a
terminal (a pipe, a log file, a test), nothing, unless asked (``configure("on")``, the
CLI's ``--progress``): then a line every ``LINE_INTERVAL_S`` seconds and one final line.
``configure("off")`` (the CLI's ``-q``) shows nothing anywhere. Used as a context manager:
if the work raises, the live line is cleared and no final line is written, so an error
message always starts on a line of its own.
"""

from __future__ import annotations

import sys
import time

MODES = ("auto", "on", "off")
#: Off a terminal with ``--progress``: seconds between two progress lines.
LINE_INTERVAL_S = 10.0

_mode = "auto"


def configure(mode: str) -> None:
    """``auto``: live on a terminal, nothing elsewhere; ``on``: also lines off a terminal;
    ``off``: nothing. Only the CLI calls this."""
    global _mode
    if mode not in MODES:
        raise ValueError(f"progress mode must be one of {MODES}, got {mode!r}")
    _mode = mode


class Progress:
    """``with Progress("sweep", total=n, unit="run") as bar: bar.update(done, "2 failed")``.

    ``update(n, status)`` sets the count (not an increment) and a short status text;
    ``enabled=False`` shows nothing at all.
    """

    def __init__(self, label: str, *, total: int | None = None, initial: int = 0, unit: str = "it",
                 enabled: bool = True):
        self.label, self.total, self.unit = label, total, unit
        self.n, self.status = initial, ""
        self._started = self._last_line = time.perf_counter()
        shown = enabled and _mode != "off"
        live = shown and sys.stderr.isatty()
        self.lines = shown and not live and _mode == "on"
        from tqdm import tqdm

        self._bar = tqdm(desc=label, total=total, initial=initial, unit=unit, file=sys.stderr, disable=not live,
                         mininterval=0.1, dynamic_ncols=True)

    def update(self, n: int, status: str = "") -> None:
        if not self._bar.disable:
            self._bar.set_postfix_str(status, refresh=False)
            self._bar.update(n - self.n)
        self.n, self.status = n, status
        if self.lines and time.perf_counter() - self._last_line >= LINE_INTERVAL_S:
            self._write_line()

    def close(self, *, ok: bool = True) -> None:
        """End the display: keep the live line (``ok``) or clear it; off a terminal with
        lines on, write the final line (only if ``ok``)."""
        if not self._bar.disable:
            self._bar.leave = ok
            self._bar.close()
        elif self.lines and ok:
            self._write_line()

    def _write_line(self) -> None:
        from tqdm import tqdm

        self._last_line = time.perf_counter()
        line = tqdm.format_meter(self.n, self.total, self._last_line - self._started, prefix=self.label,
                                 unit=self.unit, postfix=self.status or None)
        print(line, file=sys.stderr, flush=True)

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(ok=exc_type is None)
