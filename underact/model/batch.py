"""The dynamics of one system for N states at once, on Pinocchio's ModelPool.

Pinocchio's ``abaInParallel``/``rneaInParallel`` do the per-state work in
C++ threads. States are stacked as rows: ``Q`` and ``V`` are (N, n),
torques (N, m). Pinocchio has no batched CRBA, so column j of M comes from
``rnea(q, v, e_j) - rnea(q, v, 0)``: n + 1 batched RNEA calls per mass matrix.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._checks import thread_count
from ..exceptions import InputError
from .system import System, check_system

__all__ = ["BatchDynamics", "check_batch_states"]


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
        self.system = check_system(system)
        self.threads = thread_count(threads)
        self.pool = pin.ModelPool(system.model, self.threads)

    def __repr__(self) -> str:
        return f"BatchDynamics({self.system!r}, threads={self.threads})"

    def check_states(self, Q, V) -> tuple[np.ndarray, np.ndarray]:
        """Q, V as float arrays (N, n); raises :class:`InputError` naming the shape.

        Parameters
        ----------
        Q
            Positions (N, n), or one state (n,) (rad, or m).
        V
            Velocities of the same shape (rad/s, or m/s).

        Returns
        -------
        Q, V : numpy.ndarray
            Float arrays (N, n) (a single state becomes one row).

        Raises
        ------
        InputError
            Not (N, n) arrays of one shape, or a non-finite entry.
        """
        return check_batch_states(self.system, Q, V)

    def configurations(self, Q: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (N, nq) of minimal coordinates Q (N, n).

        Parameters
        ----------
        Q
            Positions (N, n) in minimal coordinates (rad, or m).

        Returns
        -------
        numpy.ndarray
            Configurations (N, ``model.nq``): continuous joints as
            (cos, sin) pairs.
        """
        return self.system.coordinates.to_pinocchio_rows(Q)

    def _rnea(self, Qp: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
        out = np.empty_like(A)
        # (N, k) C-ordered rows are (k, N) Fortran-ordered columns: no copies.
        pin.rneaInParallel(self.threads, self.pool, Qp.T, V.T, A.T, out.T)
        return out

    def accelerations(self, Q: np.ndarray, V: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics (N, n) under active torques ``tau`` (N, m), damping included.

        Parameters
        ----------
        Q, V
            Checked states (N, n) (rad, rad/s).
        tau
            Active torques (N, m) (N m), ordered as ``system.active_joints``.

        Returns
        -------
        numpy.ndarray
            Accelerations qdd (N, n) (rad/s^2), by Pinocchio's ABA with the
            viscous damping subtracted from the generalized force.
        """
        system = self.system
        full = -system.damping * V
        full[system.blocks.q2] += tau
        out = np.empty_like(V)
        pin.abaInParallel(self.threads, self.pool, self.configurations(Q).T, V.T, full.T, out.T)
        return out

    def gravity(self, Q: np.ndarray, Qp: np.ndarray | None = None) -> np.ndarray:
        """phi(q) for every state (N, n); ``Qp`` their configurations when known.

        Parameters
        ----------
        Q
            Positions (N, n) (rad, or m).
        Qp
            Their Pinocchio configurations (N, nq) from :meth:`configurations`,
            when already computed (default: computed here).

        Returns
        -------
        numpy.ndarray
            Gravity terms phi (N, n) (N m).
        """
        Qp = self.configurations(Q) if Qp is None else Qp
        zeros = np.zeros_like(Q)
        return self._rnea(Qp, zeros, zeros)

    def bias(self, Q: np.ndarray, V: np.ndarray, Qp: np.ndarray | None = None) -> np.ndarray:
        """h + phi for every state (N, n), viscous damping included.

        Parameters
        ----------
        Q, V
            Checked states (N, n) (rad, rad/s).
        Qp
            The Pinocchio configurations of ``Q`` (N, nq), when already
            computed (default: computed here).

        Returns
        -------
        numpy.ndarray
            ``h + phi`` (N, n) (N m): Coriolis, centrifugal, viscous damping
            and gravity terms of eqs. (1)-(2).
        """
        Qp = self.configurations(Q) if Qp is None else Qp
        return self._damped(self._rnea(Qp, V, np.zeros_like(V)), V)

    def _damped(self, bias: np.ndarray, V: np.ndarray) -> np.ndarray:
        if self.system.damped:
            bias += self.system.damping * V
        return bias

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
        """M(q) for every state (N, n, n), column by column from RNEA.

        Parameters
        ----------
        Q
            Positions (N, n) (rad, or m).
        Qp
            Their Pinocchio configurations (N, nq), when already computed
            (default: computed here).

        Returns
        -------
        numpy.ndarray
            Mass matrices (N, n, n), eq. (3) (kg m^2 for revolute joints).
        """
        return self.mass_matrices_and_gravity(Q, Qp)[0]

    def mass_matrices_and_gravity(self, Q: np.ndarray, Qp: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """M(q) (N, n, n) and phi(q) (N, n) for every state, sharing the RNEA call at rest.

        Parameters
        ----------
        Q
            Positions (N, n) (rad, or m).
        Qp
            Their Pinocchio configurations (N, nq), when already computed
            (default: computed here).

        Returns
        -------
        M : numpy.ndarray
            Mass matrices (N, n, n).
        phi : numpy.ndarray
            Gravity terms (N, n) (N m).
        """
        Qp = self.configurations(Q) if Qp is None else Qp
        return self._mass_and_base(Qp, np.zeros_like(Q))

    def terms(self, Q: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, h + phi) for every state: what model-based control laws take.

        Parameters
        ----------
        Q, V
            Checked states (N, n) (rad, rad/s).

        Returns
        -------
        M : numpy.ndarray
            Mass matrices (N, n, n).
        bias : numpy.ndarray
            ``h + phi`` (N, n), viscous damping included (N m).
        """
        M, bias = self._mass_and_base(self.configurations(Q), V)
        return M, self._damped(bias, V)


def check_batch_states(system: System, Q, V) -> tuple[np.ndarray, np.ndarray]:
    """Q, V as float arrays (N, n) for ``system``, or :class:`InputError`
    naming the shape or the non-finite entry (see :meth:`BatchDynamics.check_states`).

    Parameters
    ----------
    system
        The system.
    Q, V
        Positions and velocities (N, n), or one state (n,).

    Returns
    -------
    Q, V : numpy.ndarray
        Float arrays (N, n).
    """
    n = system.n
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    V = np.atleast_2d(np.asarray(V, dtype=float))
    if Q.ndim != 2 or Q.shape[1] != n or V.shape != Q.shape:
        raise InputError(f"batched states must be (N, {n}) arrays of the same shape, "
                         f"got Q {Q.shape} and V {V.shape}")
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(V))):
        raise InputError("batched states contain non-finite entries")
    return Q, V
