"""One priority level of the hierarchy: affine inequalities and equalities in y.

A level holds (Herzog et al. 2014, Eqs. 3, 4)::

    A y + a <= 0          (m rows, Eq. 3)
    B y + b  = 0          (k rows, Eq. 4)

with diagonal slack weights V = diag(inequality_weights) and W = diag(equality_weights)
(Eqs. 6, 7).  Either kind may be absent (``None``); zero-row levels are allowed.
``a`` (resp. ``b``) may be omitted when ``A`` (resp. ``B``) is given and then means a zero
vector; giving a vector without its matrix is an error.

Validation (shapes, finiteness, non-negative weights) happens in
:meth:`HierarchicalQpSolver.solve`, where the level's index and the number of variables are
known, so that the error message can name both the level and the field.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

__all__ = ["Level", "ValidatedLevel", "validate_level", "trusted_level"]


@dataclass
class Level:
    """Rows ``A y + a <= 0`` and ``B y + b = 0`` of one priority, with diagonal weights."""

    A: Optional[np.ndarray] = None
    a: Optional[np.ndarray] = None
    B: Optional[np.ndarray] = None
    b: Optional[np.ndarray] = None
    inequality_weights: Optional[np.ndarray] = None
    equality_weights: Optional[np.ndarray] = None
    name: Optional[str] = None

    @property
    def num_inequalities(self) -> int:
        return 0 if self.A is None else int(np.shape(self.A)[0])

    @property
    def num_equalities(self) -> int:
        return 0 if self.B is None else int(np.shape(self.B)[0])


@dataclass
class ValidatedLevel:
    """Internal, checked form of a :class:`Level`: weighted rows V A, V a, W B, W b."""

    name: str
    index: int
    VA: np.ndarray  # (m, n)
    Va: np.ndarray  # (m,)
    WB: np.ndarray  # (k, n)
    Wb: np.ndarray  # (k,)

    @property
    def m(self) -> int:
        return self.VA.shape[0]

    @property
    def k(self) -> int:
        return self.WB.shape[0]


def _as_float(value, label: str, where: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {label} is not a numeric array ({exc})") from None
    return arr


def _check_pair(mat, vec, weights, mat_name, vec_name, w_name, n, where):
    """Checks one (matrix, vector, weights) triple and returns weighted (M, v)."""
    if mat is None:
        if vec is not None and np.size(vec) > 0:
            raise ValueError(f"{where}: {vec_name} is given but {mat_name} is None")
        if weights is not None and np.size(weights) > 0:
            raise ValueError(f"{where}: {w_name} is given but {mat_name} is None")
        return np.zeros((0, n)), np.zeros(0)
    M = _as_float(mat, mat_name, where)
    if M.ndim == 1 and M.size == 0:
        M = M.reshape(0, n)
    if M.ndim != 2:
        raise ValueError(f"{where}: {mat_name} must be 2-D, got shape {M.shape}")
    rows = M.shape[0]
    if M.shape[1] != n:
        raise ValueError(
            f"{where}: {mat_name} has {M.shape[1]} columns, expected num_variables={n}")
    if vec is None:
        v = np.zeros(rows)
    else:
        v = _as_float(vec, vec_name, where)
        if v.ndim == 2 and v.shape[1] == 1:
            v = v[:, 0]
        if v.shape != (rows,):
            raise ValueError(
                f"{where}: {vec_name} has shape {v.shape}, expected ({rows},) to match "
                f"{mat_name}")
    if not np.isfinite(M).all():
        raise ValueError(f"{where}: {mat_name} contains NaN or inf")
    if not np.isfinite(v).all():
        raise ValueError(f"{where}: {vec_name} contains NaN or inf")
    if weights is None:
        return M, v
    w = _as_float(weights, w_name, where)
    if w.ndim == 0:
        w = np.full(rows, float(w))
    if w.shape != (rows,):
        raise ValueError(
            f"{where}: {w_name} has shape {w.shape}, expected ({rows},) to match {mat_name}")
    if not np.isfinite(w).all():
        raise ValueError(f"{where}: {w_name} contains NaN or inf")
    if (w < 0).any():
        raise ValueError(f"{where}: {w_name} has negative entries (min {w.min():g})")
    return w[:, None] * M, w * v


def validate_level(level: Level, index: int, n: int) -> ValidatedLevel:
    """Checks ``level`` (the ``index``-th, 0-based) for n variables; raises ValueError."""
    name = getattr(level, "name", None)
    name = f"level {index}" if name is None else str(name)
    where = f"level {index} ({name!r})"
    if not isinstance(level, Level):
        raise ValueError(f"{where}: expected a hid_drake.hqp.Level, got {type(level).__name__}")
    VA, Va = _check_pair(level.A, level.a, level.inequality_weights,
                         "A", "a", "inequality_weights", n, where)
    WB, Wb = _check_pair(level.B, level.b, level.equality_weights,
                         "B", "b", "equality_weights", n, where)
    return ValidatedLevel(name=name, index=index, VA=VA, Va=Va, WB=WB, Wb=Wb)


_EMPTY: dict = {}


def _empty(n: int):
    pair = _EMPTY.get(n)
    if pair is None:
        M, v = np.zeros((0, n)), np.zeros(0)
        M.setflags(write=False), v.setflags(write=False)
        pair = _EMPTY[n] = (M, v)
    return pair


def _weighted(mat, vec, weights, n):
    if mat is None:
        return _empty(n)
    if vec is None:
        vec = np.zeros(mat.shape[0])
    if weights is None:
        return mat, vec
    return weights[:, None] * mat, weights * vec


_sum = np.add.reduce  # ndarray.sum without its Python wrapper


def trusted_level(level: Level, index: int, n: int) -> ValidatedLevel:
    """The cheap check of a level from a trusted builder (``solve(..., validate=False)``).

    The level must be well formed (float arrays of the right shapes, vectors given
    with their matrices, weights (m,) arrays >= 0, as `hid_drake.hierarchy.build_levels`
    writes them); that is NOT checked.  Finiteness IS checked, on the weighted rows
    (a NaN or inf anywhere makes them non-finite): bad values fall back to
    :func:`validate_level`, so they raise the same ValueError naming the level and the
    field.  (A finite level whose weighted rows overflow also gets the full check.)
    """
    VA, Va = _weighted(level.A, level.a, level.inequality_weights, n)
    WB, Wb = _weighted(level.B, level.b, level.equality_weights, n)
    total = _sum(VA, None) + _sum(Va) + _sum(WB, None) + _sum(Wb)
    if not math.isfinite(total):
        checked = validate_level(level, index, n)  # raises on NaN/inf with the field
        if not all(np.isfinite(a).all() for a in (checked.VA, checked.Va, checked.WB, checked.Wb)):
            raise ValueError(f"level {index} ({checked.name!r}): weighted rows overflow")
        return checked
    name = level.name
    return ValidatedLevel(name=f"level {index}" if name is None else str(name), index=index,
                          VA=VA, Va=Va, WB=WB, Wb=Wb)
