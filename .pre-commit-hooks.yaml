# pre-commit hook: lint the USD files a commit touches.
# In a repository's .pre-commit-config.yaml:
#   - repo: https://example.invalid/usdlight   # this repository
#     rev: v0.1.0
#     hooks: [{id: usdlight}]
- id: usdlight
  name: usdlight (USD lights, materials and normals)
  description: Lint USD stages against the local-illumination model (usdlight lint).
  entry: usdlight lint
  language: python
  files: '\.(usd|usda|usdc|usdz)$'
  types: [file]
  require_serial: false
