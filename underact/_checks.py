"""Argument checks shared across layers, each raising :class:`InputError`
that names the argument."""

from __future__ import annotations

import os

import numpy as np

from .exceptions import InputError

__all__ = ["positive_number", "finite_number", "nonnegative_number", "positive_integer", "finite_array",
           "finite_vector", "check_vector", "is_real_number", "float_array", "real_array"]


def is_real_number(value) -> bool:
    """Whether ``value`` is a real number as given (an int or float, numpy's
    included, or a 0-d array of one): not a bool, a string or a complex."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


#: What numpy converts to floats but is no quantity: bools, complex values
#: (their real part kept), strings ("5"), raw bytes, dates and durations.
_NOT_NUMBERS = (str, bytes, bool, np.bool_, complex, np.complexfloating, np.datetime64, np.timedelta64)


def _floats(value, copy: bool = False) -> np.ndarray:
    """``value`` as a float array, or TypeError for what numpy would convert
    although it is no quantity (:data:`_NOT_NUMBERS`); a list is looked at
    entry by entry, since numpy turns [1.0, True] into [1.0, 1.0]."""
    if isinstance(value, np.ndarray):
        refused = value.dtype.kind in "bcUSVMm"
        entries = value.flat if value.dtype.kind == "O" else ()
    else:  # a list or a scalar, looked at before numpy unifies its entries
        refused, entries = False, np.asarray(value, dtype=object).flat
    if refused or any(isinstance(x, _NOT_NUMBERS) for x in entries):
        raise TypeError(f"not real numbers: {value!r:.60}")
    # asarray: an unpickled array's float64 dtype is equal to numpy's own but
    # another object, which the compiled kernels' identity checks refuse;
    # asarray swaps it (astype(copy=False) and array(dtype=float) keep it)
    floats = np.asarray(value, dtype=float)
    return floats.copy() if copy else floats


def float_array(value, label: str, kind: str = "numbers") -> np.ndarray:
    """``value`` as a float array of any shape (NaN and inf pass), or
    :class:`InputError` saying ``label`` must be ``kind``: what is not a
    real number, strings and bools among them."""
    try:
        return _floats(value)
    except (TypeError, ValueError):
        raise InputError(f"{label} must be {kind}, got {value!r:.80}") from None


def real_array(value, label: str) -> np.ndarray:
    """``value`` as a float array of any shape (NaN and inf pass), or
    :class:`InputError` naming ``label``: complex values (numpy would keep
    their real part, with a warning only) or entries that are not numbers."""
    if np.iscomplexobj(value):
        raise InputError(f"{label} must be real numbers, got complex values")
    try:
        return _floats(value)
    except (TypeError, ValueError) as err:
        raise InputError(f"{label} must be arrays of numbers: {err}") from None


def finite_number(value, label: str, kind: str = "a number") -> float:
    """``value`` as a finite float (a bool or a string is refused: neither is a quantity)."""
    try:
        if isinstance(value, (bool, np.bool_, str, bytes)):
            raise TypeError
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{label} must be {kind}, got {value!r}") from None
    if not np.isfinite(number):
        raise InputError(f"{label} must be finite, got {value!r}")
    return number


def positive_number(value, label: str) -> float:
    """``value`` as a finite float > 0."""
    number = finite_number(value, label, "a positive number")
    if not number > 0:
        raise InputError(f"{label} must be positive, got {value!r}")
    return number


def nonnegative_number(value, label: str) -> float:
    """``value`` as a finite float >= 0."""
    number = finite_number(value, label)
    if number < 0:
        raise InputError(f"{label} must be non-negative, got {value!r}")
    return number


def positive_integer(value, label: str) -> int:
    """``value`` as an int >= 1 (an integral float is accepted, a bool is not)."""
    if not is_real_number(value) or not float(value).is_integer() or value < 1:
        raise InputError(f"{label} must be a positive integer, got {value!r}")
    return int(value)


def thread_count(threads) -> int:
    """``threads`` checked as a positive integer, or every core for None."""
    return (os.cpu_count() or 1) if threads is None else positive_integer(threads, "threads")


def finite_array(value, shape: tuple[int, ...], label: str) -> np.ndarray:
    """``value`` as a new float array of exactly ``shape``, every entry finite."""
    try:
        if value is None:
            raise TypeError
        arr = _floats(value, copy=True)
    except (TypeError, ValueError):
        raise InputError(f"{label} must be numbers of shape {shape}, got {value!r}") from None
    if arr.shape != tuple(shape):
        raise InputError(f"{label} has shape {arr.shape}, expected {tuple(shape)}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{label} must be finite, got {arr.tolist()}")
    return arr


def finite_vector(value, size: int | None, label: str) -> np.ndarray:
    """``value`` as a new float vector of ``size`` finite entries (any
    non-zero size when None); a scalar counts as one entry."""
    try:
        dims = None if value is None else np.ndim(value)
    except ValueError:  # ragged nesting
        raise InputError(f"{label} must be a vector of numbers, got {value!r}") from None
    if dims == 0:
        value = [value]
    if size is None:
        size = max(1, len(value)) if dims in (0, 1) else 1
    return finite_array(value, (size,), label)


def check_vector(x, size: int, label: str, hint: str = "") -> np.ndarray:
    """``x`` as a float array (size,) of finite real numbers (a scalar for
    size 1), else :class:`InputError` naming ``label`` (and ``hint``)."""
    if x is None or np.iscomplexobj(x):
        raise InputError(f"{label} must be a vector of {size} real numbers, got {x!r}")
    try:
        arr = _floats(x)
    except (TypeError, ValueError):
        raise InputError(f"{label} must be a vector of {size} numbers, got {x!r}") from None
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise InputError(f"{label} has shape {arr.shape}, expected ({size},){hint}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{label} = {arr} is not finite")
    return arr
