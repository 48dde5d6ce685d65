"""The one progress bar of siad-sim (sweeps, campaigns, paper), on stderr.

Redrawn in place on a terminal; a line per 10 % otherwise, so logs stay short.
Call it as bar(done), bar(done, total) when the total changes, or
bar(done, total, computed) when some of the done items were resumed, not run now
(the rate then counts only the computed ones).
"""

from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, total: int, label: str, unit: str = "runs", stream=None, width: int = 30):
        self.total = max(0, int(total))
        self.label = label
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.started = time.perf_counter()
        self._last_decile = -1

    def __call__(self, done: int, total: int | None = None, computed: int | None = None) -> None:
        if total is not None:
            self.total = total
        total = self.total
        fraction = done / total if total else 1.0
        elapsed = time.perf_counter() - self.started
        ran = done if computed is None else computed
        rate = ran / elapsed if elapsed > 0 else 0.0
        eta = f"{(total - done) / rate:.0f} s" if rate > 0 else "?"
        filled = int(self.width * fraction)
        text = (
            f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} "
            f"{self.unit}, {rate:.2f} {self.unit}/s, eta {eta}"
        )
        if self.tty:
            self.stream.write("\r" + text + ("\n" if done >= total else ""))
        else:
            decile = int(10 * fraction)
            if decile == self._last_decile and done < total:
                return
            self._last_decile = decile
            self.stream.write(text + "\n")
        self.stream.flush()
