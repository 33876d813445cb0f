"""Merging the findings of one stage linted at several time samples (`lint --time all`).

Pure: no pxr. The engine lints the stage at its first authored sample, then re-lints only
the records that vary at each later sample (`scene.extract.TimeSampler`), and hands every
time's findings here.

The merge rule: two findings are the same defect when they have the same code, the same
location (prim, property, layer) and the same message once every number in it is replaced
by `#` (so "12 normals point inward" at frame 3 and "40 normals point inward" at frame 9
are one defect). Each defect is reported once: the finding of the time with the largest
`data.count` (ties: the earliest such time) is kept, and a finding on a time-varying prim
gains `data.times` (the first `MAX_LISTED_TIMES` times it occurs at, ascending) and
`data.time_count` (at how many samples it occurs). Findings on prims that do not vary are
read once and keep their data as it is. The result does not depend on the order in which
times or findings are given.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Sequence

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

MergeKey = tuple[str, str, str, str, str]


def merge_key(finding: Finding) -> MergeKey:
    """The identity of a defect across time samples (see the module docstring)."""
    loc = finding.location
    return (
        finding.code,
        loc.prim or "",
        loc.property or "",
        loc.layer or "",
        _NUMBER.sub("#", finding.message),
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
            worst = dataclasses.replace(worst, data=data)
        out.append(worst)
    return out


def under_any(prim: str | None, roots: frozenset[str]) -> bool:
    """Whether the Sdf path `prim` is one of `roots` or below one (a material's shader)."""
    if prim is None or not roots:
        return False
    path = prim
    while path:
        if path in roots:
            return True
        path = path.rpartition("/")[0]
    return False
