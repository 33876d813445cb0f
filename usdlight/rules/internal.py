"""INT000: the finding that stands in for a check that crashed. Never silent."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from usdlight.findings import Finding, Location
from usdlight.rules.base import RuleContext, rule


@dataclass(frozen=True, slots=True)
class RuleCrash:
    """A rule (or the extraction of a stage) that raised instead of returning findings."""

    rule_code: str
    """The code of the rule that raised, or `extract` when reading the stage failed."""
    error: str
    """`ExceptionType: message`, one line."""
    location: Location


@rule(code="INT000", name="internal-error", target=RuleCrash, severity="error")
def internal_error(crash: RuleCrash, ctx: RuleContext) -> Iterator[Finding]:
    """A usdlight check raised an exception instead of finishing.

    ## What it does
    Reports a rule (or the reading of the stage) that crashed, with the rule's code and
    the exception in `data`. The other rules still run.

    ## Why it matters
    A check that crashes has not checked anything. Reporting it as "no findings" would
    let a broken asset pass, so the crash itself is an error.

    ## Example
    A mesh whose data makes a rule raise `ValueError` gives
    `INT000 internal-error: rule GEO301 raised ValueError: ...` on that mesh.

    ## Fix
    This is a usdlight bug, not an asset problem: report it with the stage attached.
    Until fixed, `--ignore` the named rule to silence the crash (INT000 cannot be ignored).
    """
    target = "reading the stage" if crash.rule_code == "extract" else f"rule {crash.rule_code}"
    yield ctx.finding(
        crash.location,
        f"{target} raised {crash.error}",
        data={"rule": crash.rule_code, "error": crash.error},
        fix="This is a usdlight bug: report it with the stage attached.",
    )
