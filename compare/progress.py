"""The one progress display of long work (docs/interface.md): tqdm on stderr.

On a terminal, a live line redrawn at most ten times a second. When stderr is not a
terminal (a pipe, a log file, a test), nothing while the work runs and one final line when
it ends. Used as a context manager: if the work raises, the live line is cleared and no
final line is written, so an error message always starts on a line of its own.
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class Progress:
    """``with Progress("sweep", total=n, unit="run") as bar: bar.update(done, "2 failed")``.

    ``update(n, status)`` sets the count (not an increment) and a short status text;
    ``enabled=False`` shows nothing at all.
    """

    def __init__(self, label: str, *, total: int | None = None, initial: int = 0, unit: str = "it",
                 enabled: bool = True):
        self.label, self.total, self.unit, self.enabled = label, total, unit, enabled
        self.n, self.status = initial, ""
        self._started = time.perf_counter()
        live = enabled and sys.stderr.isatty()
        self._bar = tqdm(desc=label, total=total, initial=initial, unit=unit, file=sys.stderr, disable=not live,
                         mininterval=0.1, dynamic_ncols=True)

    def update(self, n: int, status: str = "") -> None:
        if not self._bar.disable:
            self._bar.set_postfix_str(status, refresh=False)
            self._bar.update(n - self.n)
        self.n, self.status = n, status

    def close(self, *, ok: bool = True) -> None:
        """End the display: keep the live line (``ok``) or clear it; off a terminal, write the
        final line (only if ``ok``)."""
        if not self._bar.disable:
            self._bar.leave = ok
            self._bar.close()
        elif self.enabled and ok:
            line = tqdm.format_meter(self.n, self.total, time.perf_counter() - self._started, prefix=self.label,
                                     unit=self.unit, postfix=self.status or None)
            print(line, file=sys.stderr, flush=True)

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(ok=exc_type is None)
