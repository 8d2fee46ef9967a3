"""Checks of user-given numbers shared by the systems."""

import numpy as np

__all__ = ["scalar_or_n"]


def scalar_or_n(value, n: int, what: str, *, positive: bool = False,
                nonnegative: bool = False) -> np.ndarray:
    """``value`` as n floats: one value (a scalar or a one-element list) repeated n times,
    or exactly n values; all finite, and > 0 (``positive``) or >= 0 (``nonnegative``) if
    asked.  ValueError naming ``what`` otherwise."""
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(n, arr[0])
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be one value or {n} values, all finite, got {value!r}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{what} must be > 0, got {value!r}")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{what} must be >= 0, got {value!r}")
    return arr
