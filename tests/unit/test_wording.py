"""usdlight.wording: counted words, and the one exception-to-one-line function."""

from __future__ import annotations

from pathlib import Path

import pytest

from usdlight.wording import count, count_of, exception_line, one_line


def test_count_and_count_of_agree_with_the_number() -> None:
    assert count(1, "face") == "1 face"
    assert count(2, "vertex") == "2 vertices"
    assert count_of(1, 4, "face") == "1 of 4 faces"


@pytest.mark.parametrize(
    ("text", "expected"),
    [("a\n  b\tc ", "a b c"), ("", ""), ("  \n ", ""), ("one", "one")],
)
def test_one_line_folds_every_run_of_white_space(text: str, expected: str) -> None:
    assert one_line(text) == expected


def test_exception_line_is_type_and_folded_message() -> None:
    assert exception_line(ValueError("boom\nsecond  line")) == "ValueError: boom second line"
    assert exception_line(KeyError()) == "KeyError"
    assert exception_line(RuntimeError("  ")) == "RuntimeError"


class _Unprintable(Exception):
    def __str__(self) -> str:
        raise TypeError("no text for you")


def test_exception_line_never_raises() -> None:
    assert exception_line(_Unprintable()) == "_Unprintable"


def test_exception_line_reads_a_tf_error_that_str_cannot(tmp_path: Path) -> None:
    """pxr's own str() of a parse error quoting invalid UTF-8 raises; the one line does
    not, and it gives the error's commentary (not the C++ function and source line)."""
    from pxr import Tf, Usd

    bad = tmp_path / "bad.usda"
    bad.write_bytes(b'#usda 1.0\ndef Xform "A" {\n  string s = "ab\xff\xfecd"\n}\n')
    with pytest.raises(Tf.ErrorException) as raised:
        Usd.Stage.Open(str(bad))
    with pytest.raises(UnicodeDecodeError):
        str(raised.value)
    line = exception_line(raised.value)
    assert line.startswith("ErrorException: ")
    assert "\n" not in line
    assert "\ufffd\ufffdcd" in line
    assert "Error in '" not in line
