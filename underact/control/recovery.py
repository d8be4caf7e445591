"""Give up a plan that the robot no longer follows, and swing up again."""

from __future__ import annotations

from .._checks import positive_number
from .base import Controller, SwitchingController
from .tvlqr import TVLQR

__all__ = ["Recovery"]


class Recovery(SwitchingController):
    """Track a plan by ``tracker`` while the robot follows it; once it does
    not, run ``fallback`` for the rest of the run.

    The plan is lost when the tracker's cost-to-go about it,
    :meth:`TVLQR.value` ``= (x - x_k)^T S_k (x - x_k)`` (angles wrapped),
    exceeds ``threshold``, along the plan or in the balance at its end. A
    plan tracked on a wrong model (a link 25 % light, a delay, a push)
    can leave the robot hanging and spinning with the time-varying gains
    saturated, and the balance LQR, far outside its basin, then keeps it
    spinning; a swing-up law that needs no plan (the PFL energy pumping of
    :func:`~underact.swing_up`, with its own switch to balance) starts again
    from wherever the robot is.

    ``mode`` is the running controller's; ``lost_at`` is the time the
    plan was given up (None while it is followed).

    Parameters
    ----------
    tracker
        The :class:`TVLQR` that tracks the plan and balances at its end.
    fallback
        The controller that takes over (any underact :class:`Controller` on
        the same System, e.g. ``swing_up(system, "collocated")``); it is
        reset when it takes over.
    threshold
        Positive cost-to-go above which the plan is lost (dimensionless,
        in the units of the tracker's weights; the balance's basin of
        :func:`~underact.swing_up` is a few units).

    Raises
    ------
    InputError
        ``tracker`` is not a TVLQR, ``fallback`` not a Controller, the two
        are on different Systems, or ``threshold`` is not positive.
    """

    def __init__(self, tracker: TVLQR, fallback: Controller, threshold: float) -> None:
        super().__init__(tracker=(tracker, TVLQR, "a TVLQR (its cost-to-go says when the plan is lost)"),
                         fallback=(fallback, Controller,
                                   "an underact Controller (e.g. swing_up(system, 'collocated'))"))
        self.tracker, self.fallback = tracker, fallback
        self.threshold = positive_number(threshold, "threshold")
        self.lost_at: float | None = None

    @property
    def mode(self) -> str:
        """The running controller's mode (``"swing-up"`` or ``"balance"``)."""
        return (self.tracker if self.lost_at is None else self.fallback).mode

    @property
    def parts(self) -> tuple[TVLQR, Controller]:
        """The tracker and the fallback."""
        return self.tracker, self.fallback

    def compute(self, t, q, v):
        if self.lost_at is None and self.tracker.value(t, q, v) > self.threshold:
            self.lost_at = float(t)
            self.fallback.reset()
        if self.lost_at is None:
            return self.tracker._control(t, q, v)
        return self.fallback._control(t, q, v)

    # each wrapped controller saturates with its own limit: the call is the law
    _control = compute

    def reset(self) -> None:
        super().reset()
        self.tracker.reset()
        self.fallback.reset()
        self.lost_at = None

    def __repr__(self) -> str:
        return f"Recovery(tracker={self.tracker!r}, fallback={self.fallback!r}, threshold={self.threshold:g})"
