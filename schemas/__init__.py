"""usdlight's JSON Schemas, installed as the package `usdlight._schemas`.

Read them through `usdlight.schemas` (`usdlight.schemas.validator("report")`), which
resolves every `$ref` between them offline.
"""
