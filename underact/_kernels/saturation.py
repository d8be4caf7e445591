"""Torque saturation with its bookkeeping, compiled."""

from __future__ import annotations

from ._jit import inlined, kernel

__all__ = ["saturate_in_place", "scale_into_box"]


@inlined
def saturate(tau, limit, peak):
    """Clip ``tau`` to ``[-limit, limit]`` in place, raise ``peak`` to the
    largest demand seen; returns whether any entry was clipped."""
    clipped = False
    for i in range(tau.size):
        magnitude = abs(tau[i])
        if magnitude > peak[i]:
            peak[i] = magnitude
        if magnitude > limit[i]:
            tau[i] = limit[i] if tau[i] > 0 else -limit[i]
            clipped = True
    return clipped


@kernel
def _saturate(tau, limit, peak):
    """:func:`saturate` as an entry from Python."""
    return saturate(tau, limit, peak)


def saturate_in_place(tau, limit, peak) -> bool:
    """Clip the float array ``tau`` (m,) to ``[-limit, limit]`` in place and
    raise ``peak`` (m,) to the largest demand seen; whether any entry was clipped."""
    return _saturate(tau, limit, peak)


@inlined
def scale(tau, limit, peak):
    """Scale ``tau`` along its own direction until every entry is within
    ``[-limit, limit]``, raising ``peak`` to the largest demand seen."""
    scale = 1.0
    for i in range(tau.size):
        magnitude = abs(tau[i])
        if magnitude > peak[i]:
            peak[i] = magnitude
        if magnitude * scale > limit[i]:
            scale = limit[i] / magnitude
    if scale < 1.0:
        for i in range(tau.size):
            tau[i] *= scale
        return True
    return False


def scale_into_box(tau, limit, peak) -> bool:
    """Scale the float array ``tau`` (m,) along its own direction into
    ``[-limit, limit]`` in place (for one joint, a clip) and raise ``peak``;
    whether it scaled. Unlike a clip per joint, the direction of the torque,
    hence the sign of the power delivered to each joint, is kept."""
    return scale(tau, limit, peak)

