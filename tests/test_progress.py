"""usdlight.progress: drawn only on a terminal, only after its delay, and erased at the end."""

from __future__ import annotations

import io
import time

import pytest

from usdlight import progress as progress_module
from usdlight.progress import enabled, line, progress


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_line_text() -> None:
    assert line("reading meshes", 4210, 10000, 3.14) == "reading meshes: 4,210/10,000 (42%) 3.1 s"
    assert line("checks", 12, None, 0.0) == "checks: 12 0.0 s"
    assert line("phong", 0, None, 2.25) == "phong: 2.2 s"
    assert line("over", 11, 10, 1.0) == "over: 11/10 (100%) 1.0 s"


def test_off_when_not_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(progress_module.ENV, raising=False)
    monkeypatch.setattr(progress_module, "PROGRESS_DELAY_S", 0.0)
    out = io.StringIO()
    assert not enabled(out)
    with progress("reading", total=3, stream=out) as tick:
        tick()
        time.sleep(0.05)
    assert out.getvalue() == ""


def test_off_when_the_environment_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(progress_module.ENV, "0")
    monkeypatch.setattr(progress_module, "PROGRESS_DELAY_S", 0.0)
    out = FakeTerminal()
    with progress("reading", total=3, stream=out) as tick:
        tick()
        time.sleep(0.05)
    assert out.getvalue() == ""


def test_drawn_on_a_terminal_and_erased(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(progress_module.ENV, raising=False)
    monkeypatch.setattr(progress_module, "PROGRESS_DELAY_S", 0.0)
    monkeypatch.setattr(progress_module, "REDRAW_S", 0.01)
    out = FakeTerminal()
    with progress("reading meshes", total=10, stream=out) as tick:
        tick(3)
        time.sleep(0.1)
    text = out.getvalue()
    assert "reading meshes: 3/10 (30%)" in text
    assert text.endswith("\r\x1b[K")  # the line is erased: the command's own output follows


def test_short_work_shows_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(progress_module.ENV, "1")  # forced on: only the delay keeps it quiet
    out = io.StringIO()
    with progress("quick", stream=out) as tick:
        tick()
    assert out.getvalue() == ""
