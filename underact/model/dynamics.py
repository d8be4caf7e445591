"""The partitioned terms of the paper's eqs. (1)-(3) at one state."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import CouplingError

#: Smallest singular value of M12, relative to the inertia's size, below which
#: it has numerically lost rank (round-off, not weak coupling: that is
#: :func:`~underact.model.coupling.inertial_coupling`'s to judge).
_RANK_RTOL = 1e-12

__all__ = ["PartitionedDynamics", "Blocks", "selector"]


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
class Blocks:
    """Indexers of the paper's passive (1) and active (2) parts, built once.

    ``x[blocks.q1]`` is the passive part of a state-like vector, ``x[blocks.q2]``
    the active part, ``M[blocks.M12]`` the coupling block of eq. (3), and so on,
    for one state (``x`` of shape (n,), ``M`` (n, n)) or a stack of them
    ((N, n), (N, n, n)): every indexer starts with ``...``. Contiguous index
    sets become slices, so the blocks of the hot paths are views rather than
    fancy-indexed copies. Build one with :meth:`from_indices`.

    Attributes
    ----------
    q1, q2 : tuple
        Indexers of the passive (l entries) and active (m entries) parts of a
        vector (..., n).
    M11, M12, M21, M22 : tuple
        Indexers of the blocks (l, l), (l, m), (m, l), (m, m) of a matrix
        (..., n, n), eq. (3).
    """

    q1: tuple
    q2: tuple
    M11: tuple
    M12: tuple
    M21: tuple
    M22: tuple

    @classmethod
    def from_indices(cls, passive: np.ndarray, active: np.ndarray) -> Blocks:
        """The indexers of a partition: ``passive`` and ``active`` joint indices.

        Parameters
        ----------
        passive
            Indices (l,) of the passive joints q1 into ``q``/``v``, in model
            order.
        active
            Indices (m,) of the active joints q2.

        Returns
        -------
        Blocks
            The indexers; consecutive index sets become slices.
        """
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

    Attributes
    ----------
    M : numpy.ndarray
        The mass matrix (n, n), eq. (3).
    h : numpy.ndarray
        Coriolis, centrifugal and viscous damping terms (n,).
    phi : numpy.ndarray
        Gravity terms (n,).
    blocks : Blocks
        The partition's indexers.
    """

    M: np.ndarray
    h: np.ndarray
    phi: np.ndarray
    blocks: Blocks = field(repr=False)

    @property
    def M11(self) -> np.ndarray:
        """M11 (l, l): the passive joints' inertia, eq. (3)."""
        return self.M[self.blocks.M11].copy()

    @property
    def M12(self) -> np.ndarray:
        """M12 (l, m): the passive rows, active columns of M, eq. (3)."""
        return self.M[self.blocks.M12].copy()

    @property
    def M21(self) -> np.ndarray:
        """M21 (m, l) = M12^T, eq. (3)."""
        return self.M[self.blocks.M21].copy()

    @property
    def M22(self) -> np.ndarray:
        """M22 (m, m): the active joints' inertia, eq. (3)."""
        return self.M[self.blocks.M22].copy()

    @property
    def h1(self) -> np.ndarray:
        """h1 (l,): Coriolis, centrifugal and damping terms of the passive joints, eq. (1)."""
        return self.h[self.blocks.q1].copy()

    @property
    def h2(self) -> np.ndarray:
        """h2 (m,): Coriolis, centrifugal and damping terms of the active joints, eq. (2)."""
        return self.h[self.blocks.q2].copy()

    @property
    def phi1(self) -> np.ndarray:
        """phi1 (l,): gravity on the passive joints, eq. (1)."""
        return self.phi[self.blocks.q1].copy()

    @property
    def phi2(self) -> np.ndarray:
        """phi2 (m,): gravity on the active joints, eq. (2)."""
        return self.phi[self.blocks.q2].copy()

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
        """M12^+ = M12^T (M12 M12^T)^-1, eq. (31): a right inverse, which
        exists only where M12 (l x m) has rank l (strong inertial coupling:
        l <= m, Definition 1).

        Raises
        ------
        CouplingError
            l > m, or M12 M12^T numerically singular at this configuration.
        """
        M12 = self.M12
        l, m = M12.shape
        if l > m:
            raise CouplingError(f"M12 is {l} x {m}: with more passive joints than active ones it has no right "
                                "inverse, eq. (31) (strong inertial coupling needs l <= m)")
        gram = M12 @ M12.T
        singular = np.linalg.svd(M12, compute_uv=False)
        if singular[-1] <= _RANK_RTOL * max(singular[0], np.abs(self.M11).max()):
            raise CouplingError(f"M12 loses rank at this configuration (smallest singular value "
                                f"{singular[-1]:.3g}): no right inverse, eq. (31)")
        return M12.T @ np.linalg.inv(gram)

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
