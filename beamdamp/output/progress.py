"""Progress of a long loop on stderr: a tqdm bar on a terminal, else one plain line per ~10 % (a
log file or a pipe gets no carriage returns).

Example::

    with Progress(5000, "transient", "step") as bar:
        for _ in range(50):
            bar.update(100)
"""

from __future__ import annotations

import sys
import time


class Progress:
    """``update(n)`` advances by ``n`` of ``total``; ``enabled = False`` shows nothing;
    ``stream`` (default sys.stderr) decides between the bar (a terminal) and the lines."""

    def __init__(self, total: int, desc: str, unit: str, initial: int = 0, enabled: bool = True, stream=None):
        self.total, self.desc, self.unit, self.done = int(total), desc, unit, int(initial)
        self.stream = stream if stream is not None else sys.stderr
        self.bar = None
        self.lines = False
        if enabled and self.total > 0:
            isatty = getattr(self.stream, "isatty", None)
            if isatty is not None and isatty():
                from tqdm import tqdm

                self.bar = tqdm(total=self.total, initial=self.done, unit=unit, desc=desc, leave=False,
                                mininterval=0.5, file=self.stream)
            else:
                self.lines = True
                self.t0 = time.perf_counter()
                self.next_tenth = self.done * 10 // self.total + 1

    def update(self, n: int) -> None:
        self.done += int(n)
        if self.bar is not None:
            self.bar.update(n)
        elif self.lines:
            tenth = min(self.done * 10 // self.total, 10)
            if tenth >= self.next_tenth:
                self.next_tenth = tenth + 1
                print(f"{self.desc}: {self.done}/{self.total} {self.unit}s ({10 * tenth} %), "
                      f"{time.perf_counter() - self.t0:.1f} s", file=self.stream, flush=True)

    def note(self, line: str) -> None:
        """One line on the stream, above the bar (if one is drawn)."""
        if self.bar is not None:
            self.bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        self.lines = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
