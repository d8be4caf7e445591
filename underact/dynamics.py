"""The partitioned terms of the paper's eqs. (1)-(3), for one state or, on
Pinocchio's ModelPool, for N states at once."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numba import njit

from .exceptions import InputError
from .validation import positive_integer

if TYPE_CHECKING:
    from .system import System

__all__ = ["PartitionedDynamics", "BatchDynamics", "BlockIndex", "selector", "interleave_cos_sin"]


@njit(cache=True, error_model="numpy")
def interleave_cos_sin(q, out):
    """out = (cos q0, sin q0, cos q1, sin q1, ...): the Pinocchio
    configuration of continuous joints, in one call instead of two ufuncs."""
    if out.size != 2 * q.size:  # no bounds checks below: refuse rather than write past out
        raise InputError("to_pinocchio: q must hold one angle per joint (the system's n entries)")
    for i in range(q.size):
        out[2 * i] = np.cos(q[i])
        out[2 * i + 1] = np.sin(q[i])


def selector(indices: np.ndarray) -> slice | np.ndarray:
    """A slice when ``indices`` are consecutive (indexing then gives a view,
    with no copy), else the index array itself."""
    indices = np.asarray(indices, dtype=np.intp)
    if indices.size and np.all(np.diff(indices) == 1):
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices


def _block(rows: np.ndarray, cols: np.ndarray) -> tuple:
    rs, cs = selector(rows), selector(cols)
    if isinstance(rs, slice) and isinstance(cs, slice):
        return (Ellipsis, rs, cs)
    return (Ellipsis, *np.ix_(rows, cols))


@dataclass(frozen=True)
class BlockIndex:
    """Indexers of the passive (1) and active (2) parts, built once.

    ``x[index.p]`` is q1-like, ``M[index.pa]`` is M12, and so on, for one
    state (``x`` of shape (n,), ``M`` (n, n)) or a stack of them ((N, n),
    (N, n, n)): every indexer starts with ``...``. Contiguous index sets
    become slices, so the blocks of the hot paths are views rather than
    fancy-indexed copies.
    """

    p: tuple
    a: tuple
    pp: tuple
    pa: tuple
    ap: tuple
    aa: tuple

    @classmethod
    def from_indices(cls, passive: np.ndarray, active: np.ndarray) -> "BlockIndex":
        return cls((Ellipsis, selector(passive)), (Ellipsis, selector(active)),
                   _block(passive, passive), _block(passive, active),
                   _block(active, passive), _block(active, active))


@dataclass(frozen=True)
class PartitionedDynamics:
    """M, h and phi at one state, with the blocks of eqs. (1)-(3).

    ``M11 q1dd + M12 q2dd + h1 + phi1 = 0`` (passive, eq. 1) and
    ``M21 q1dd + M22 q2dd + h2 + phi2 = tau`` (active, eq. 2), where index 1
    is the passive part and 2 the active part, for any joint numbering.
    Blocks are copies: changing them leaves ``M`` alone.
    """

    M: np.ndarray
    h: np.ndarray
    phi: np.ndarray
    index: BlockIndex = field(repr=False)

    @property
    def M11(self) -> np.ndarray:
        return self.M[self.index.pp].copy()

    @property
    def M12(self) -> np.ndarray:
        return self.M[self.index.pa].copy()

    @property
    def M21(self) -> np.ndarray:
        return self.M[self.index.ap].copy()

    @property
    def M22(self) -> np.ndarray:
        return self.M[self.index.aa].copy()

    @property
    def h1(self) -> np.ndarray:
        return self.h[self.index.p].copy()

    @property
    def h2(self) -> np.ndarray:
        return self.h[self.index.a].copy()

    @property
    def phi1(self) -> np.ndarray:
        return self.phi[self.index.p].copy()

    @property
    def phi2(self) -> np.ndarray:
        return self.phi[self.index.a].copy()

    @property
    def M22bar(self) -> np.ndarray:
        """M22 - M21 M11^-1 M12, eq. (8): symmetric positive definite (eq. 9)."""
        return self.M22 - self.M21 @ np.linalg.solve(self.M11, self.M12)

    @property
    def h2bar(self) -> np.ndarray:
        """h2 - M21 M11^-1 h1, eq. (8)."""
        return self.h2 - self.M21 @ np.linalg.solve(self.M11, self.h1)

    @property
    def phi2bar(self) -> np.ndarray:
        """phi2 - M21 M11^-1 phi1, eq. (8)."""
        return self.phi2 - self.M21 @ np.linalg.solve(self.M11, self.phi1)

    @property
    def M12_pinv(self) -> np.ndarray:
        """M12^+ = M12^T (M12 M12^T)^-1, eq. (31)."""
        M12 = self.M12
        return M12.T @ np.linalg.inv(M12 @ M12.T)

    @property
    def M21tilde(self) -> np.ndarray:
        """M21 - M22 M12^+ M11, eq. (35)."""
        return self.M21 - self.M22 @ self.M12_pinv @ self.M11

    @property
    def h2tilde(self) -> np.ndarray:
        """h2 - M22 M12^+ h1, eq. (35)."""
        return self.h2 - self.M22 @ self.M12_pinv @ self.h1

    @property
    def phi2tilde(self) -> np.ndarray:
        """phi2 - M22 M12^+ phi1, eq. (35)."""
        return self.phi2 - self.M22 @ self.M12_pinv @ self.phi1


class BatchDynamics:
    """Batched dynamics of one :class:`System` over stacks of states.

    Parameters
    ----------
    system
        The system.
    threads
        C++ threads for the batched calls (default: every core).
    """

    def __init__(self, system: System, threads: int | None = None) -> None:
        from .system import check_system  # system.py imports this module

        self.system = check_system(system)
        self.threads = (os.cpu_count() or 1) if threads is None else positive_integer(threads, "threads")
        self.pool = pin.ModelPool(system.model, self.threads)

    def __repr__(self) -> str:
        return f"BatchDynamics({self.system!r}, threads={self.threads})"

    def check_states(self, Q, V) -> tuple[np.ndarray, np.ndarray]:
        """Q, V as float arrays (N, n); raises :class:`InputError` naming the shape."""
        n = self.system.n
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        V = np.atleast_2d(np.asarray(V, dtype=float))
        if Q.ndim != 2 or Q.shape[1] != n or V.shape != Q.shape:
            raise InputError(f"batched states must be (N, {n}) arrays of the same shape, "
                             f"got Q {Q.shape} and V {V.shape}")
        if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(V))):
            raise InputError("batched states contain non-finite entries")
        return Q, V

    def configurations(self, Q: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (N, nq) of minimal coordinates Q (N, n)."""
        system = self.system
        if not system._has_continuous:
            return np.ascontiguousarray(Q)
        Qp = np.empty((Q.shape[0], system.model.nq))
        if system._all_continuous:  # row k of Qp is to_pinocchio(Q[k]): one kernel over the raveled stack
            interleave_cos_sin(np.ascontiguousarray(Q).reshape(-1), Qp.reshape(-1))
            return Qp
        return system._mixed_configuration(Q, Qp)

    def _rnea(self, Qp: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
        out = np.empty_like(A)
        # (N, k) C-ordered rows are (k, N) Fortran-ordered columns: no copies.
        pin.rneaInParallel(self.threads, self.pool, Qp.T, V.T, A.T, out.T)
        return out

    def accelerations(self, Q: np.ndarray, V: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics (N, n) under active torques ``tau`` (N, m), damping included."""
        system = self.system
        full = -system.damping * V
        full[system.blocks.a] += tau
        out = np.empty_like(V)
        pin.abaInParallel(self.threads, self.pool, self.configurations(Q).T, V.T, full.T, out.T)
        return out

    def gravity(self, Q: np.ndarray, Qp: np.ndarray | None = None) -> np.ndarray:
        """phi(q) for every state (N, n)."""
        Qp = self.configurations(Q) if Qp is None else Qp
        zeros = np.zeros_like(Q)
        return self._rnea(Qp, zeros, zeros)

    def bias(self, Q: np.ndarray, V: np.ndarray, Qp: np.ndarray | None = None) -> np.ndarray:
        """h + phi for every state (N, n), viscous damping included."""
        Qp = self.configurations(Q) if Qp is None else Qp
        return self._damped_bias(self._rnea(Qp, V, np.zeros_like(V)), V)

    def _damped_bias(self, b: np.ndarray, V: np.ndarray) -> np.ndarray:
        if self.system._damped:
            b += self.system.damping * V
        return b

    def _mass_and_base(self, Qp: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M column by column, ``M e_j = rnea(q, v, e_j) - rnea(q, v, 0)``
        (RNEA is affine in the acceleration), and that ``rnea(q, v, 0)``:
        n + 1 batched calls for both."""
        N, n = V.shape
        base = self._rnea(Qp, V, np.zeros_like(V))
        M = np.empty((N, n, n))
        unit = np.zeros((N, n))
        for j in range(n):
            unit[:, j] = 1.0
            M[:, :, j] = self._rnea(Qp, V, unit) - base
            unit[:, j] = 0.0
        return M, base

    def mass_matrices(self, Q: np.ndarray, Qp: np.ndarray | None = None) -> np.ndarray:
        """M(q) for every state (N, n, n), column by column from RNEA."""
        return self.mass_matrices_and_gravity(Q, Qp)[0]

    def mass_matrices_and_gravity(self, Q: np.ndarray, Qp: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """M(q) (N, n, n) and phi(q) (N, n) for every state, sharing the RNEA call at rest."""
        Qp = self.configurations(Q) if Qp is None else Qp
        return self._mass_and_base(Qp, np.zeros_like(Q))

    def terms(self, Q: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, h + phi) for every state: what :class:`ModelBasedController` laws take."""
        M, b = self._mass_and_base(self.configurations(Q), V)
        return M, self._damped_bias(b, V)
