"""The pxr-free scene model: records extracted from a stage, and the pure functions over them."""
