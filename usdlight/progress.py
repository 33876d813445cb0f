"""Progress on a terminal for work that takes a while (reading meshes, checks, each render mode).

    from usdlight.progress import progress
    with progress("reading meshes", total=len(prims)) as tick:
        for prim in prims:
            ...
            tick()

A line such as ``reading meshes: 4,210/10,000 (42%) 3.1 s`` is drawn on standard error, and
erased when the work ends, only when all of these hold:

- standard error is a terminal (a pipeline's log, a CI job or a pipe gets nothing);
- the environment does not say ``USDLIGHT_PROGRESS=0``;
- the work has already run for `PROGRESS_DELAY_S` (short work never flickers a line).

The line is drawn by a daemon thread, so a single long call that cannot tick (one VTK render)
still shows its elapsed time. `tick` only adds to a counter: it is safe in a loop over prims.
When progress is off, `progress` yields a function that does nothing and starts no thread.
Nothing here changes what a command prints on standard output or returns.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

PROGRESS_DELAY_S = 2.0
"""Work shorter than this shows nothing (the issue: progress for anything over ~2 s)."""
REDRAW_S = 0.2
"""Seconds between redraws: fast enough to look alive, slow enough to cost nothing."""
ENV = "USDLIGHT_PROGRESS"
"""``USDLIGHT_PROGRESS=0`` turns progress off even on a terminal (``1`` forces it on)."""

Tick = Callable[..., None]


def _noop(count: int = 1) -> None:
    """The tick of progress that is off."""


def enabled(stream: TextIO | None = None) -> bool:
    """Whether progress is drawn on `stream` (standard error by default)."""
    setting = os.environ.get(ENV, "")
    if setting == "0":
        return False
    if setting == "1":
        return True
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a replaced or closed stream
        return False


def line(label: str, done: int, total: int | None, seconds: float) -> str:
    """The text of one progress line (no newline)."""
    if total:
        share = min(1.0, done / total)
        return f"{label}: {done:,}/{total:,} ({share:.0%}) {seconds:.1f} s"
    if done:
        return f"{label}: {done:,} {seconds:.1f} s"
    return f"{label}: {seconds:.1f} s"


_WRITE = threading.Lock()
"""One line at a time on the terminal, whichever progress draws it."""


class _Line:
    """One progress line: a counter the caller ticks and a thread that draws it."""

    def __init__(self, label: str, total: int | None, stream: TextIO) -> None:
        self.label = label
        self.total = total
        self.stream = stream
        self.done = 0
        self.start = time.monotonic()
        self.drawn = False
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="usdlight-progress", daemon=True)

    def tick(self, count: int = 1) -> None:
        self.done += count

    def _run(self) -> None:
        if self.stop.wait(PROGRESS_DELAY_S):
            return
        while not self.stop.is_set():
            text = line(self.label, self.done, self.total, time.monotonic() - self.start)
            with _WRITE:
                self.stream.write("\r\x1b[K" + text)
                self.stream.flush()
                self.drawn = True
            self.stop.wait(REDRAW_S)

    def close(self) -> None:
        self.stop.set()
        self.thread.join()
        if self.drawn:
            with _WRITE:
                self.stream.write("\r\x1b[K")
                self.stream.flush()


@contextmanager
def progress(label: str, total: int | None = None, stream: TextIO | None = None) -> Iterator[Tick]:
    """Show `label`'s progress while the block runs (see the module docstring for when)."""
    out = sys.stderr if stream is None else stream
    if not enabled(out):
        yield _noop
        return
    shown = _Line(label, total, out)
    shown.thread.start()
    try:
        yield shown.tick
    finally:
        shown.close()
