"""Merging the findings of one stage linted at several time samples (`lint --time all`).

Pure: no pxr. The engine lints the stage at its first authored sample, then re-lints only
the records that vary at each later sample (`scene.extract.TimeSampler`), and hands every
time's findings here.

The merge rule: two findings are the same defect when they have the same code, the same
location (prim, property, layer) and the same message once every number in it is replaced
by `#` and singular and plural forms are made one (`message_shape`: "1 face has ..." at
frame 3 and "40 faces have ..." at frame 9 are one defect). Each defect is reported once:
the finding of the time with the largest `data.count` (ties: the earliest such time) is
kept, and a finding on a time-varying prim
gains `data.times` (the first `MAX_LISTED_TIMES` times it occurs at, ascending) and
`data.time_count` (at how many samples it occurs), and its message ends with those times
(`times_suffix`) so that the text report shows them. Findings on prims that do not vary are
read once and keep their data as it is. The result does not depend on the order in which
times or findings are given.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from usdlight.findings import Finding

ALL_TIMES = "all"
"""`--time all` / `time = "all"`: lint at every authored time sample."""

TimeSpec = float | str | None
"""A time code, `ALL_TIMES`, or None (the config's choice; by default USD's EarliestTime)."""

MAX_LISTED_TIMES = 8
"""How many times `data.times` lists: enough to see a pattern (every frame, one frame, a
range) in a text report line; `data.time_count` says how many there are in all."""

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
"""A number in a message: counts and values differ between samples of one defect."""

_WORD = re.compile(r"[A-Za-z]+")

_SINGULAR = {"have": "has", "are": "is", "their": "its", "were": "was", "do": "does",
             "they": "it", "vertices": "vertex", "indices": "index"}  # fmt: skip
"""Plural words whose singular is not the word less a final `s` (checked before that rule)."""

MergeKey = tuple[str, str, str, str, str]


def _singular(match: re.Match[str]) -> str:
    word = match.group(0)
    lower = word.lower()
    if lower in _SINGULAR:
        return _SINGULAR[lower]
    if lower in _SINGULAR.values():
        return lower
    return lower[:-1] if lower.endswith("s") and len(lower) > 3 else lower


def message_shape(message: str) -> str:
    """`message` with every number replaced by `#` and every word in one grammatical
    number: "1 face has" and "3 faces have" are the same defect counted differently."""
    return _WORD.sub(_singular, _NUMBER.sub("#", message))


def merge_key(finding: Finding) -> MergeKey:
    """The identity of a defect across time samples (see the module docstring)."""
    loc = finding.location
    return (
        finding.code,
        loc.prim or "",
        loc.property or "",
        loc.layer or "",
        message_shape(finding.message),
    )


def _count(finding: Finding) -> float:
    value = finding.data.get("count")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return 0.0
    return float(value) if value == value else 0.0  # NaN counts as nothing


def merge_over_times(
    per_time: Iterable[tuple[float, Sequence[Finding]]],
    varies: Callable[[Finding], bool],
) -> list[Finding]:
    """One finding per defect over every time sample (the module docstring's rule).

    `per_time` is (time, that time's findings); `varies(f)` says whether `f` is on a record
    that is time-varying (only those gain `data.times`)."""
    seen: dict[MergeKey, list[tuple[float, Finding]]] = {}
    for time, findings in per_time:
        for f in findings:
            seen.setdefault(merge_key(f), []).append((float(time), f))
    out: list[Finding] = []
    for key in sorted(seen):
        occurrences = seen[key]
        times = sorted({t for t, _ in occurrences})
        # the worst time's finding; among equal counts the earliest, then the message
        _, _, worst = min(
            ((-_count(f), t, f) for t, f in occurrences), key=lambda x: (x[0], x[1], x[2].message)
        )
        if varies(worst):
            data = dict(worst.data)
            data["times"] = times[:MAX_LISTED_TIMES]
            data["time_count"] = len(times)
            message = worst.message + times_suffix(times)
            worst = dataclasses.replace(worst, message=message, data=data)
        out.append(worst)
    return out


def times_suffix(times: Sequence[float]) -> str:
    """What a merged finding's message gains: " (at time 10)", " (at times 2, 4, 5)", or
    " (at 40 times: 1, 2, 3, 4, 5, 6, 7, 8, ...)" (the first `MAX_LISTED_TIMES`)."""
    listed = ", ".join(f"{t:g}" for t in times[:MAX_LISTED_TIMES])
    if len(times) == 1:
        return f" (at time {listed})"
    if len(times) <= MAX_LISTED_TIMES:
        return f" (at times {listed})"
    return f" (at {len(times)} times: {listed}, ...)"


def owner(prim: str | None, roots: Iterable[str]) -> str | None:
    """The one of `roots` that the Sdf path `prim` is or is below (a material's shader
    belongs to the material), or None."""
    if prim is None:
        return None
    path = prim
    while path:
        if path in roots:
            return path
        path = path.rpartition("/")[0]
    return None


def record_times(
    own: Mapping[str, Sequence[float]], meshes: Iterable[Any], varying_materials: Iterable[str]
) -> dict[str, tuple[float, ...]]:
    """Varying prim -> the times its checks run at: its own samples, and for a mesh bound to
    a varying material (`mesh.material`) the material's samples too."""
    out = {path: tuple(sorted(set(times))) for path, times in own.items()}
    materials = frozenset(varying_materials)
    for mesh in meshes:
        if mesh.material in materials:
            union = set(out.get(mesh.path, ())) | set(own[mesh.material])
            out[mesh.path] = tuple(sorted(union))
    return dict(sorted(out.items()))


def due_records(times: Mapping[str, Sequence[float]]) -> list[tuple[float, frozenset[str]]]:
    """(time, the prims to re-read then) for every sample after each prim's first (the
    first is the whole stage's read), ascending."""
    due: dict[float, set[str]] = {}
    for path, ts in times.items():
        for t in ts[1:]:
            due.setdefault(t, set()).add(path)
    return [(t, frozenset(due[t])) for t in sorted(due)]
