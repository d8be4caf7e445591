"""The outer loops of the PFL laws: commanded accelerations of the linearized output."""

from __future__ import annotations

from ._jit import inlined
from .angles import wrap_angle

__all__ = ["outer_loop_command"]


@inlined
def outer_loop_command(q, v, ref_q, ref_v, ref_a, kp, kd, output, wrap, tracking, out):
    """Commanded acceleration of the output joints ``output`` into ``out``.

    ``tracking``: ``qdd_d + kd (qd_d - qd) + kp (q_d - q)``, eqs. (15)/(38);
    otherwise the realizable ``kp (q_d - q) - kd qd``, eqs. (55)/(56). The
    entries flagged in ``wrap`` are angles, whose errors are wrapped to
    [-pi, pi).
    """
    for i in range(output.size):
        j = output[i]
        error = ref_q[i] - q[j]
        if wrap[i]:
            error = wrap_angle(error)
        command = kp[i] * error - kd[i] * v[j]
        if tracking:
            command += ref_a[i] + kd[i] * ref_v[i]
        out[i] = command
