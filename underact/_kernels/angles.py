"""Angles: wrapping, and the (cos, sin) pairs of Pinocchio's continuous joints."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from ._jit import inlined, kernel

__all__ = ["wrap_angle", "CosSinConfiguration"]

TWO_PI = 2.0 * np.pi
FLOAT = np.dtype(float)


@inlined
def wrap_angle(x: float) -> float:
    """x wrapped to [-pi, pi) (floored modulo, as numpy's ``remainder``)."""
    return (x + np.pi) % TWO_PI - np.pi


@kernel
def _interleave_cos_sin(q, out):
    """out = (cos q0, sin q0, cos q1, sin q1, ...) for q (k,) and out (2k,),
    rows of a raveled stack alike."""
    for i in range(q.size):
        out[2 * i] = np.cos(q[i])
        out[2 * i + 1] = np.sin(q[i])


class CosSinConfiguration:
    """Pinocchio's configuration of a model whose joints are all continuous:
    ``(cos q0, sin q0, cos q1, ...)``, written by one compiled loop instead
    of two ufuncs and index arrays (the Acrobot, the gymnast).

    Parameters
    ----------
    n
        Degrees of freedom: one angle each.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self._buffer = np.zeros(2 * n)

    def of(self, q: np.ndarray) -> np.ndarray:
        """The configuration of ``q`` (n,), in a buffer the next call overwrites.

        Raises
        ------
        InputError
            ``q`` is not a float array of n entries.
        """
        if not (isinstance(q, np.ndarray) and q.dtype is FLOAT and q.shape == (self.n,)):
            raise InputError(f"q must be a float array of {self.n} angles, got {q!r}")
        _interleave_cos_sin(q, self._buffer)
        return self._buffer

    def rows(self, Q: np.ndarray) -> np.ndarray:
        """The configurations (N, 2n) of the rows of ``Q`` (N, n), a new array."""
        Q = np.ascontiguousarray(Q, dtype=float)
        out = np.empty((Q.shape[0], 2 * self.n))
        _interleave_cos_sin(Q.reshape(-1), out.reshape(-1))
        return out
