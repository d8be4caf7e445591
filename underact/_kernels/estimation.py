"""The state estimator's correction: a per-joint Kalman update of a
predicted state by a measurement, angle innovations wrapped."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from ._jit import kernel
from .angles import wrap_angle

__all__ = ["kalman_correction"]


@kernel
def _correct(q_pred, v_pred, q, v, gain, is_angle, q_out, v_out):
    for i in range(q_pred.size):
        dq = q[i] - q_pred[i]
        if is_angle[i]:
            dq = wrap_angle(dq)
        dv = v[i] - v_pred[i]
        q_out[i] = q_pred[i] + gain[i, 0, 0] * dq + gain[i, 0, 1] * dv
        v_out[i] = v_pred[i] + gain[i, 1, 0] * dq + gain[i, 1, 1] * dv


def kalman_correction(q_pred: np.ndarray, v_pred: np.ndarray, q, v, gain: np.ndarray,
                      is_angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corrected state ``x_pred + K_i (y - y_pred)`` of each joint i.

    Parameters
    ----------
    q_pred, v_pred
        The predicted state (n,) (rad, rad/s).
    q, v
        The measurement (n,) (rad, rad/s).
    gain
        The gains (n, 2, 2): row 0 corrects q, row 1 v, by the position and
        velocity innovations.
    is_angle
        Which coordinates are angles (n,) bool: their innovations are
        wrapped to [-pi, pi).

    Returns
    -------
    q, v : numpy.ndarray
        The corrected state (n,), new arrays.

    Raises
    ------
    InputError
        The measurement is not (n,) each.
    """
    n = q_pred.shape[0]
    q, v = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(v, dtype=float)
    if q.shape != (n,) or v.shape != (n,):
        raise InputError(f"the measured q and v must be ({n},) each, got {q.shape} and {v.shape}")
    q_out, v_out = np.empty(n), np.empty(n)
    _correct(q_pred, v_pred, q, v, gain, is_angle, q_out, v_out)
    return q_out, v_out
