"""Output formats: a Report (or a normalized scene) as JSON or terminal text."""
