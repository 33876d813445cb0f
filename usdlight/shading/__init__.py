"""Pure numpy shading: the docs/model.md §5 equation and the data every renderer draws."""
