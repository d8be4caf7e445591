"""Equilibria of the zero dynamics: root finding from a grid of starts,
linearization by central differences and classification from the
eigenvalues. When eigenvalues lie on the imaginary axis the linearization
cannot decide stability (the remark after Theorem 1), and the
classification says so."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import root

from .._checks import finite_number, nonnegative_number, positive_integer
from ..exceptions import InputError, UnderactWarning
from ..model.coordinates import wrap_angles
from .zero_dynamics import ZeroDynamics

__all__ = ["jacobian", "classify", "Equilibrium", "find_equilibria"]



def jacobian(zero_dynamics: ZeroDynamics, x, t: float = 0.0, step: float = 1e-6) -> np.ndarray:
    """d f / d x at ``x`` by central differences (step ``step`` times
    max(1, |x_i|); error ~1e-9 relative for the smooth fields here).

    Parameters
    ----------
    zero_dynamics
        The vector field f(t, x).
    x
        The state (dimension,) to linearize at.
    t
        Time (s) at which f is frozen.
    step
        Relative finite-difference step.

    Returns
    -------
    numpy.ndarray
        The Jacobian (dimension, dimension), column i the derivative in x_i.
    """
    x = np.asarray(x, dtype=float)
    d = x.size
    J = np.empty((d, d))
    for i in range(d):
        h = step * max(1.0, abs(x[i]))
        e = np.zeros(d)
        e[i] = h
        J[:, i] = (zero_dynamics(t, x + e) - zero_dynamics(t, x - e)) / (2 * h)
    return J


def classify(eigenvalues, tol: float = 1e-6) -> tuple[str, str, bool]:
    """Type of an equilibrium from the eigenvalues of its linearization.

    Eigenvalues with ``|Re| <= tol * max(1, max |lambda|)`` count as on the
    imaginary axis. Returns ``(kind, stability, hyperbolic)``:

    - hyperbolic: ``"stable node"``/``"stable focus"`` (asymptotically
      stable), ``"unstable node"``/``"unstable focus"`` or
      ``"saddle"``/``"saddle-focus"`` (unstable); "focus" when some
      eigenvalues are complex;
    - non-hyperbolic with an eigenvalue in the right half plane: still
      unstable (Lyapunov's indirect method), kind ``"non-hyperbolic saddle"``;
    - otherwise the linearization is inconclusive (the remark after
      Theorem 1): ``"center"`` when every eigenvalue is nonzero and purely
      imaginary, ``"non-hyperbolic"`` else; stability ``"inconclusive"``.

    Parameters
    ----------
    eigenvalues
        The eigenvalues of the Jacobian at the equilibrium (complex numbers,
        a non-empty sequence).
    tol
        Relative tolerance (>= 0) for an eigenvalue to count as on the
        imaginary axis (and for its imaginary part to count as nonzero).

    Returns
    -------
    kind : str
        ``"stable node"``, ``"saddle"``, ``"center"``, ... as above.
    stability : str
        ``"asymptotically stable"``, ``"unstable"`` or ``"inconclusive"``.
    hyperbolic : bool
        No eigenvalue on the imaginary axis.

    Raises
    ------
    InputError
        The eigenvalues are not a non-empty list of finite numbers, or a
        negative ``tol``.
    """
    try:
        lam = np.asarray(eigenvalues, dtype=complex).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"eigenvalues must be numbers, got {eigenvalues!r}") from None
    if lam.size == 0 or not np.all(np.isfinite(lam)):
        raise InputError(f"eigenvalues must be a non-empty list of finite numbers, got {eigenvalues!r}")
    tol = nonnegative_number(tol, "tol") * max(1.0, float(np.max(np.abs(lam))))
    positive = int(np.sum(lam.real > tol))
    negative = int(np.sum(lam.real < -tol))
    complex_pair = bool(np.any(np.abs(lam.imag) > tol))
    hyperbolic = positive + negative == lam.size
    if hyperbolic:
        shape = "focus" if complex_pair else "node"
        if positive == 0:
            return f"stable {shape}", "asymptotically stable", True
        if negative == 0:
            return f"unstable {shape}", "unstable", True
        return ("saddle-focus" if complex_pair else "saddle"), "unstable", True
    if positive:
        return "non-hyperbolic saddle", "unstable", False
    on_axis = np.abs(lam.real) <= tol
    if np.all(on_axis) and np.all(np.abs(lam.imag) > tol):
        return "center", "inconclusive", False
    return "non-hyperbolic", "inconclusive", False


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of the zero dynamics and its linearization.

    Attributes
    ----------
    state : numpy.ndarray
        The equilibrium, angles wrapped to (-pi, pi].
    jacobian : numpy.ndarray
        d f / d x there.
    eigenvalues : numpy.ndarray
        Eigenvalues of the Jacobian, sorted by real part.
    kind, stability : str
        From :func:`classify`; ``"non-isolated"`` and ``"inconclusive"``
        for a point of a continuum of equilibria.
    hyperbolic : bool
        No eigenvalue on the imaginary axis.
    isolated : bool
        Whether the equilibrium equations (the highest derivatives' rows of
        the field) have a full-rank Jacobian in the joint positions there.
        When not, the equilibrium is degenerate or, as a rule, the
        equilibria form a continuum through it; the Jacobian
        has eigenvalues at zero (computed as round-off, which no sign
        classifies) and the point found is one sample of the set.
    """

    state: np.ndarray
    jacobian: np.ndarray = field(repr=False)
    eigenvalues: np.ndarray
    kind: str
    stability: str
    hyperbolic: bool
    isolated: bool = True

    @property
    def inconclusive(self) -> bool:
        """True when the linearization cannot decide stability (Theorem 1's
        remark: eigenvalues on the imaginary axis, none to their right)."""
        return self.stability == "inconclusive"

    @property
    def label(self) -> str:
        """The kind, with "(linearization inconclusive)" when it is."""
        return self.kind + (" (linearization inconclusive)" if self.inconclusive else "")

    def as_dict(self) -> dict:
        """JSON-ready summary.

        Returns
        -------
        dict
            ``state``, ``kind``, ``stability``,
            ``linearization_inconclusive`` and ``eigenvalues`` as
            [real, imaginary] pairs.
        """
        return {
            "state": self.state.tolist(),
            "kind": self.kind,
            "stability": self.stability,
            "linearization_inconclusive": self.inconclusive,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
        }

    def __str__(self) -> str:
        lam = ", ".join(f"{z.real:+.4g}{z.imag:+.4g}j" for z in self.eigenvalues)
        return f"{np.round(self.state, 6).tolist()}: {self.label}, {self.stability}; eigenvalues {lam}"


def _wrap_half_open_above(x: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi], so the hanging or inverted equilibria read +pi, as in the paper."""
    out = np.array(x, dtype=float)
    out[angles] = np.pi - (np.pi - out[angles]) % (2 * np.pi)
    return out


def find_equilibria(
    zero_dynamics: ZeroDynamics,
    t: float = 0.0,
    starts: int = 12,
    tol: float = 1e-9,
) -> list[Equilibrium]:
    """Equilibria of the zero dynamics (frozen at time ``t``), linearized and classified.

    Root finding (MINPACK's hybrid method, :func:`scipy.optimize.root`) from
    a grid of ``starts`` values per internal joint position (angles over
    [-pi, pi), prismatic joints over their sampling range), with every
    derivative entry zero: at an equilibrium they are zero anyway, since the
    state holds positions and their derivatives. Roots are deduplicated
    modulo 2 pi in the angles and sorted.

    Parameters
    ----------
    zero_dynamics
        The vector field, eq. (27) or (50).
    t
        Time (s) at which the field is frozen (it is autonomous for a
        constant or feedback reference).
    starts
        Starting values per internal joint position (a positive integer):
        ``starts ** k`` root searches for k internal joints.
    tol
        A root is kept where ``|f| <= tol`` times the size of the field at
        its start (at least 1).

    Returns
    -------
    list of Equilibrium
        Each distinct equilibrium, angles wrapped to (-pi, pi], with its
        Jacobian, eigenvalues and classification (:func:`classify`).

    Raises
    ------
    InputError
        ``starts`` not a positive integer or ``t`` not finite.
    """
    zd = zero_dynamics
    starts = positive_integer(starts, "starts")
    t = finite_number(t, "t")
    k = len(zd.joints)
    lower, upper = zd.system.sampling_bounds()
    axes = []
    for joint in zd.internal_index:
        if zd.system.is_angle[joint]:
            axes.append(np.linspace(-np.pi, np.pi, starts, endpoint=False))
        else:
            axes.append(np.linspace(lower[joint], upper[joint], starts))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
    found: list[np.ndarray] = []
    for position in grid:
        x0 = np.r_[position, np.zeros(zd.dimension - k)]
        sol = root(lambda x: zd(t, x), x0, jac=lambda x: jacobian(zd, x, t), method="hybr",
                   options={"xtol": 1e-13})
        if not np.all(np.isfinite(sol.x)) or np.max(np.abs(zd(t, sol.x))) > tol * _field_scale(zd, t, x0):
            continue
        x = _wrap_half_open_above(sol.x, zd.angles)
        x[np.abs(x) < 1e-10] = 0.0
        if not any(np.max(np.abs(wrap_angles(x - y, zd.angles))) < 1e-6 for y in found):
            found.append(x)
    found.sort(key=lambda x: tuple(np.round(x, 9)))
    equilibria = [_equilibrium(zd, x, t) for x in found]
    continuum = [e for e in equilibria if not e.isolated]
    if continuum:
        warnings.warn(f"{zd!r}: the equilibria are not isolated, or degenerate (the equilibrium equations' "
                      f"Jacobian in the positions is singular at {np.round(continuum[0].state, 6).tolist()}): "
                      f"where they form a continuum, the {len(continuum)} points found are samples of it; they "
                      "are classified 'non-isolated'", UnderactWarning, stacklevel=2)
    return equilibria


def _field_scale(zd: ZeroDynamics, t: float, x0: np.ndarray) -> float:
    """Typical size of the field, so the root tolerance is relative."""
    return max(1.0, float(np.max(np.abs(zd(t, x0)))))


def _equilibrium(zd: ZeroDynamics, x: np.ndarray, t: float) -> Equilibrium:
    J = jacobian(zd, x, t)
    lam = np.linalg.eigvals(J)
    lam = lam[np.lexsort((lam.imag, lam.real))]
    k = len(zd.joints)
    singular = np.linalg.svd(J[-k:, :k], compute_uv=False)  # the top derivatives' rows, the positions' columns
    if singular[-1] <= _CONTINUUM * max(singular[0], 1.0):
        return Equilibrium(x, J, lam, "non-isolated", "inconclusive", False, isolated=False)
    kind, stability, hyperbolic = classify(lam)
    return Equilibrium(x, J, lam, kind, stability, hyperbolic)


#: Relative size of the smallest singular value of the equilibrium equations'
#: Jacobian below which it is singular: the finite-difference Jacobian is
#: good to about 1e-9, and the gymnast's continuum reads 1e-13 to 3e-11.
_CONTINUUM = 1e-7
