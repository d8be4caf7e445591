"""Strong inertial coupling, the paper's Definition 1, eq. (30).

The non-collocated linearization (31)-(35) needs rank M12(q) = l for every
q. M12 depends on q only, so the check samples the configuration space
densely (a scrambled Sobol sequence over every joint's range), then refines
the worst samples by local minimization of the smallest singular value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import CouplingError
from .coordinates import wrap_angles
from .system import System, check_system

__all__ = ["CouplingReport", "inertial_coupling", "coupling_singular_value", "require_coupling"]


@dataclass(frozen=True)
class CouplingReport:
    """Outcome of :func:`inertial_coupling`.

    Attributes
    ----------
    holds : bool
        True when strong inertial coupling (30) holds: l <= m and
        sigma_min(M12) stays above ``tolerance`` everywhere sampled.
    min_singular_value : float
        The smallest sigma_min(M12(q)) found, in kg m^2 (or kg, kg m).
    worst_configuration : numpy.ndarray
        The q where it occurs.
    tolerance : float
        Threshold below which M12 counts as rank deficient:
        ``rtol`` times the largest singular value of M seen.
    samples : int
        Configurations evaluated (sampling plus refinement starts).
    joint_names : tuple of str
        The system's joint names, in model order (the entries of
        ``worst_configuration``).
    reason : str
        Why coupling fails ("" when it holds).
    """

    holds: bool
    min_singular_value: float
    worst_configuration: np.ndarray
    tolerance: float
    samples: int
    joint_names: tuple[str, ...]
    reason: str = ""

    def configuration_text(self) -> str:
        """The worst configuration as ``name=value`` pairs.

        Returns
        -------
        str
            Comma-separated, each value to four decimals (rad, or m).
        """
        return ", ".join(
            f"{name}={value:+.4f}" for name, value in zip(self.joint_names, self.worst_configuration)
        )

    def __str__(self) -> str:
        verdict = "holds" if self.holds else f"FAILS ({self.reason})"
        return (
            f"strong inertial coupling {verdict}: min sigma(M12) = "
            f"{self.min_singular_value:.6g} at q = [{self.configuration_text()}] "
            f"(tolerance {self.tolerance:.3g}, {self.samples} configurations)"
        )


def coupling_singular_value(system: System, q: np.ndarray) -> float:
    """sigma_min(M12(q)), the smallest singular value of the coupling block.

    Parameters
    ----------
    system
        The system.
    q
        A configuration (n,) (rad, or m).

    Returns
    -------
    float
        sigma_min(M12(q)) (kg m^2 for revolute joints); 0 where M12 loses
        rank l, eq. (30).
    """
    M = pin.crba(system.model, system.data, system.to_pinocchio(np.asarray(q, dtype=float)))
    M12 = M[np.ix_(system.passive_index, system.active_index)]
    return float(np.linalg.svd(M12, compute_uv=False)[-1])


def inertial_coupling(
    system: System,
    samples: int = 1024,
    refine: int = 5,
    rtol: float = 1e-3,
    seed: int = 0,
) -> CouplingReport:
    """Check strong inertial coupling (30) over the configuration space.

    Parameters
    ----------
    system
        The system to check.
    samples
        Sobol samples over :meth:`System.sampling_bounds` (rounded up to a
        power of two).
    refine
        How many of the worst samples start a local minimization.
    rtol
        sigma_min(M12) below ``rtol * max sigma(M)`` counts as rank loss.
    seed
        Seed of the scrambled Sobol sequence.

    Returns
    -------
    CouplingReport
        Whether coupling holds, the smallest sigma_min(M12) found and where.
        With l > m it fails at once (rank M12 = l is impossible), with no
        sampling.

    Examples
    --------
    >>> import underact as ua
    >>> report = ua.inertial_coupling(ua.load(ua.models.path("acrobot")))
    >>> report.holds, round(report.min_singular_value, 3)
    (True, 0.75)
    """
    from scipy.optimize import minimize  # imported on use: scipy.stats costs 0.3 s to import
    from scipy.stats import qmc

    names = check_system(system).joint_names
    if system.n_passive > system.n_active:
        return CouplingReport(
            False, 0.0, np.zeros(system.n), 0.0, 0, names,
            reason=f"l = {system.n_passive} passive joints exceed m = {system.n_active} "
            "active ones, so rank M12 = l is impossible",
        )
    lower, upper = system.sampling_bounds()
    sampler = qmc.Sobol(d=system.n, scramble=True, seed=seed)
    points = qmc.scale(sampler.random_base2(int(np.ceil(np.log2(max(samples, 2))))), lower, upper)
    values = np.array([coupling_singular_value(system, q) for q in points])
    scale = max(
        np.linalg.norm(pin.crba(system.model, system.data, system.to_pinocchio(q)), 2)
        for q in points[:: max(1, len(points) // 32)]
    )
    free_angles = system.is_angle & np.array([bound == (None, None) for bound in system.search_bounds()])
    order = np.argsort(values)[:refine]
    best_q, best_value = points[order[0]], values[order[0]]
    for start in points[order]:
        res = minimize(
            lambda q: coupling_singular_value(system, q) ** 2,
            start,
            method="L-BFGS-B",
            bounds=system.search_bounds(),
            # sigma_min is flat (quadratic) at its minimum: the default
            # tolerances stop a few milliradians short of it
            options={"ftol": 1e-15, "gtol": 1e-12},
        )
        # an unbounded angle reported in [-pi, pi), and sigma_min taken there (near a rank loss the rounding
        # of cos and sin at a far-off angle shows in its leading digits)
        q = wrap_angles(res.x, free_angles)
        value = coupling_singular_value(system, q)
        if value < best_value:
            best_q, best_value = q, value
    tolerance = rtol * scale
    holds = bool(best_value > tolerance)
    reason = "" if holds else (
        f"M12 loses rank or comes within the tolerance of it: sigma_min = {best_value:.3g} <= rtol x scale "
        f"= {tolerance:.3g}"
    )
    return CouplingReport(holds, float(best_value), np.array(best_q), float(tolerance),
                          len(points) + len(order), names, reason)


def require_coupling(system: System, **kwargs) -> CouplingReport:
    """Run :func:`inertial_coupling` and raise :class:`CouplingError` on failure,
    naming the system and the configuration.

    Parameters
    ----------
    system
        The system to check.
    **kwargs
        ``samples``, ``refine``, ``rtol``, ``seed`` of :func:`inertial_coupling`.

    Returns
    -------
    CouplingReport
        The report, which holds.

    Raises
    ------
    CouplingError
        Strong inertial coupling (30) fails.
    """
    report = inertial_coupling(system, **kwargs)
    if not report.holds:
        raise CouplingError(
            f"{system.source}: the non-collocated linearization (31)-(35) needs strong "
            f"inertial coupling (30), which fails: {report.reason} at q = "
            f"[{report.configuration_text()}]"
        )
    return report
