"""Progress of a sweep on stderr."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A tqdm bar on a terminal; otherwise one line per 10 % (and at least every minute)."""

    def __init__(self, total: int, stream=None, tty: bool | None = None):
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream or sys.stderr
        self.began = time.perf_counter()
        self._bar = None
        self._next_percent = 10
        self._last_line = self.began
        if tty is None:
            tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        if tty and total:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="run", file=self.stream, dynamic_ncols=True)

    def update(self, rows: int, failed: int) -> None:
        self.done += rows
        self.failed += failed
        if self._bar is not None:
            self._bar.update(rows)
            self._bar.set_postfix(failed=self.failed, refresh=False)
            return
        percent = 100 * self.done / self.total if self.total else 100
        now = time.perf_counter()
        if percent >= self._next_percent or now - self._last_line > 60 or self.done == self.total:
            while self._next_percent <= percent:
                self._next_percent += 10
            self._last_line = now
            print(
                f"sweep: {self.done}/{self.total} runs ({percent:.0f} %), {self.failed} not solved, "
                f"{now - self.began:.1f} s",
                file=self.stream,
                flush=True,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
