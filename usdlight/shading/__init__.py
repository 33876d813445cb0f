"""Pure numpy shading: the MODEL.md §5 equation and the data every renderer draws."""
