"""Minimal coordinates and Pinocchio's configurations.

underact's ``q`` holds one real per degree of freedom, in the model's joint
order: an angle for a revolute or continuous joint, a displacement for a
prismatic one. Pinocchio stores a continuous joint as a (cos, sin) pair
(nq = 2, nv = 1); :class:`Coordinates` converts between the two.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._checks import check_vector
from .._kernels.angles import CosSinConfiguration

__all__ = ["Coordinates", "wrap_angles"]

FLOAT = np.dtype(float)


def wrap_angles(x, angles: np.ndarray, lower: float = -np.pi) -> np.ndarray:
    """Copy of ``x`` (one state or rows of states) with the columns flagged
    in ``angles`` wrapped to ``[lower, lower + 2 pi)``."""
    out = np.array(x, dtype=float)
    out[..., angles] = (out[..., angles] - lower) % (2 * np.pi) + lower
    return out


class Coordinates:
    """The map between minimal coordinates (n,) and Pinocchio's (nq,).

    Parameters
    ----------
    model
        The Pinocchio model.
    continuous
        One flag per joint of the model (in joint order): continuous or not.
    """

    def __init__(self, model: pin.Model, continuous: list[bool]) -> None:
        self.n, self.nq = model.nv, model.nq
        plain_v, plain_q, cont_v, cos_q = [], [], [], []
        for j in range(1, model.njoints):
            iv, iq = model.idx_vs[j], model.idx_qs[j]
            if continuous[j - 1]:
                cont_v.append(iv)
                cos_q.append(iq)
            else:
                plain_v.append(iv)
                plain_q.append(iq)
        self._plain_v = np.array(plain_v, dtype=np.intp)
        self._plain_q = np.array(plain_q, dtype=np.intp)
        self._cont_v = np.array(cont_v, dtype=np.intp)
        self._cos_q = np.array(cos_q, dtype=np.intp)
        self._sin_q = self._cos_q + 1
        self.has_continuous = bool(cont_v)
        # every joint continuous (the Acrobot, the gymnast): one kernel, no index arrays
        self._cos_sin = CosSinConfiguration(self.n) if len(cont_v) == self.n else None
        self._buffer = np.zeros(self.nq)

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of a float array ``q`` (n,), unchecked.

        Without continuous joints ``q`` itself is returned; otherwise a
        buffer valid until the next call (copy it to keep it).
        """
        if self._cos_sin is not None:
            return self._cos_sin.of(q)
        if not self.has_continuous:
            return q
        return self._mixed(q, self._buffer)

    def to_pinocchio_rows(self, Q: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (N, nq) of the rows of ``Q`` (N, n)."""
        if self._cos_sin is not None:
            return self._cos_sin.rows(Q)
        if not self.has_continuous:
            return np.ascontiguousarray(Q)
        return self._mixed(Q, np.empty((Q.shape[0], self.nq)))

    def _mixed(self, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out`` (..., nq) = the configuration of ``q`` (..., n) for a mix
        of continuous and other joints."""
        out[..., self._plain_q] = q[..., self._plain_v]
        angles = q[..., self._cont_v]
        out[..., self._cos_q] = np.cos(angles)
        out[..., self._sin_q] = np.sin(angles)
        return out

    def from_pinocchio(self, q_pin) -> np.ndarray:
        """Minimal coordinates (n,) of a Pinocchio configuration (nq,), checked."""
        q_pin = check_vector(q_pin, self.nq, "q_pin", " (Pinocchio's configuration, cos/sin pairs)")
        q = np.empty(self.n)
        q[self._plain_v] = q_pin[self._plain_q]
        q[self._cont_v] = np.arctan2(q_pin[self._sin_q], q_pin[self._cos_q])
        return q
