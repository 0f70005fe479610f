"""Small input checks shared by every layer: shape and finiteness with typed errors."""

from __future__ import annotations

import numpy as np

from stc.errors import NonFiniteError, ShapeError


def is_finite_float_array(value, ndim: int) -> bool:
    """True for a float64 ndarray of rank ``ndim`` whose entries are all finite (cheap check).

    A float array whose sum is finite has only finite entries (NaN and Inf propagate); a sum that
    overflows to Inf gives False, and the caller's full check (:func:`as_finite`) decides.
    """
    if type(value) is not np.ndarray or value.dtype != np.float64 or value.ndim != ndim:
        return False
    total = value.sum()
    return bool(total - total == 0.0)


def as_finite(field: str, value, ndim: int | None = None, shape: tuple | None = None) -> np.ndarray:
    """Return ``value`` as a float array after checking its rank, shape and finiteness.

    Args:
        field: name used in the error message (for example ``"task 'force'.A"``).
        value: anything ``np.asarray`` accepts.
        ndim: required number of dimensions, if any.
        shape: required shape; ``None`` entries accept any length.

    Raises:
        ShapeError: wrong rank or shape.
        NonFiniteError: a NaN or Inf entry, with its index.
    """
    if type(value) is np.ndarray and (shape is None or _shape_ok(shape, value.shape)):
        # the per-tick path: no conversion, no isfinite pass (see is_finite_float_array)
        if is_finite_float_array(value, value.ndim if ndim is None else ndim):
            return value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(field, "a numeric array", ()) from exc
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(field, f"{ndim}-D", arr.shape)
    if shape is not None:
        if not _shape_ok(shape, arr.shape):
            expected = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
            raise ShapeError(field, expected, arr.shape)
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(np.argwhere(bad)[0])
        raise NonFiniteError(field, index, float(arr[index]))
    return arr


def _shape_ok(shape: tuple, actual: tuple) -> bool:
    if len(shape) != len(actual):
        return False
    for s, a in zip(shape, actual, strict=True):
        if s is not None and s != a:
            return False
    return True


def require(obj, prefix: str, keys, *, strict: bool) -> None:
    """Check that every field ``keys`` of ``obj`` is finite and > 0 (``strict``) or >= 0.

    Raises ``ConfigError("<prefix>.<key>", ...)``: the shared check of the config dataclasses.
    """
    from stc.errors import ConfigError  # local: errors must not depend on validation helpers

    for key in keys:
        v = getattr(obj, key)
        if not (np.isfinite(v) and (v > 0 if strict else v >= 0)):
            raise ConfigError(f"{prefix}.{key}", f"must be {'>' if strict else '>='} 0, got {v!r}")
