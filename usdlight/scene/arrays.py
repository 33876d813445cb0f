"""The numpy array types shared by the records and the pure functions over them."""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.floating[Any]]
"""Any float dtype: points keep their authored float32 or float64; results are float64."""
IntArray: TypeAlias = npt.NDArray[np.signedinteger[Any]]
"""Topology and indices: int32 as USD stores them (no copy at extraction), int64 where a
pure function computes them."""
BoolArray: TypeAlias = npt.NDArray[np.bool_]
