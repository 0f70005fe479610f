"""Small input checks shared by every layer: shape, finiteness, dtype and option types, with
typed errors that print the value as the user wrote it (``0.5``, not ``np.float64(0.5)``)."""

from __future__ import annotations

import numbers

import numpy as np

from stc.errors import ConfigError, ConfigTypeError, InputTypeError, NonFiniteError, ShapeError

#: dtype kinds that convert to float without losing anything: bool, integers, floats
_REAL_KINDS = "biuf"


def plain(value) -> str:
    """``repr`` of ``value`` with numpy scalars shown as the Python numbers they hold."""
    return repr(value.item() if isinstance(value, np.generic) else value)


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
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise ShapeError(field, "a numeric array", ()) from exc
    if raw.dtype.kind not in _REAL_KINDS:
        _reject_kind(field, raw)
    arr = np.asarray(raw, dtype=float)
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


def _reject_kind(field: str, raw: np.ndarray) -> None:
    """Refuse what ``asarray(dtype=float)`` would convert silently or wrongly: complex values
    (their imaginary part dropped) and strings ("1" read as 1.0); object arrays of real numbers
    pass (then converted as before)."""
    if raw.dtype.kind == "c":
        raise InputTypeError(f"{field}: complex values are not accepted, got dtype {raw.dtype}")
    if raw.dtype.kind == "O":
        for index, v in np.ndenumerate(raw):
            if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
                raise InputTypeError(
                    f"{field}: expected real numbers, got {type(v).__name__} {plain(v)} "
                    f"at index {tuple(int(i) for i in index)}"
                )
        return
    first = raw.flat[0] if raw.size else ""
    raise InputTypeError(
        f"{field}: expected real numbers, got dtype {raw.dtype} (first entry {plain(first)})"
    )


def real_option(key: str, value, lo: float, hi: float = np.inf, *, lo_open=False, hi_open=False):
    """``float(value)`` for a finite real number in the range; bools and strings are refused
    (``True`` is 1.0 to numpy, ``"0.1"`` is not a number)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ConfigTypeError(key, f"must be a number, got {type(value).__name__} {plain(value)}")
    v = float(value)
    if not (
        np.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    ):
        bounds = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ConfigError(key, f"must be in {bounds}, got {plain(value)}")
    return v


def bool_option(key: str, value) -> bool:
    """``value`` when it is a real boolean: ``"no"`` and ``1`` are refused, not read as truthy."""
    if not isinstance(value, bool | np.bool_):
        raise ConfigTypeError(
            key, f"must be True or False, got {type(value).__name__} {plain(value)}"
        )
    return bool(value)


def int_option(key: str, value, lo: int) -> int:
    """``int(value)`` for an integer ``>= lo``; floats (``2.5``) and bools are refused."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise ConfigTypeError(key, f"must be an integer, got {type(value).__name__} {plain(value)}")
    if value < lo:
        raise ConfigError(key, f"must be >= {lo}, got {plain(value)}")
    return int(value)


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
    for key in keys:
        v = getattr(obj, key)
        if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
            raise ConfigTypeError(
                f"{prefix}.{key}", f"must be a number, got {type(v).__name__} {plain(v)}"
            )
        # typeshed's numbers.Real declares no comparison with int and is no numpy array-like
        # (python/mypy#3186): v is narrowed to Real above, and the numbers do compare
        if not (np.isfinite(v) and (v > 0 if strict else v >= 0)):  # type: ignore[call-overload, operator]
            raise ConfigError(
                f"{prefix}.{key}", f"must be {'>' if strict else '>='} 0, got {plain(v)}"
            )
