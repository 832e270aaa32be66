"""Minimum-jerk (quintic) point-to-point moves."""

from __future__ import annotations

from typing import Any

import numpy as np

from armlab.errors import check_finite_positive
from armlab.trajectory.reference import Reference, finite, joint_pair

__all__ = ["QuinticMove"]


class QuinticMove(Reference):
    """Minimum-jerk move from ``q_start`` to ``q_end``, each joint on the same schedule.

    With ``tau = (t - t_start) / duration`` clipped to ``[0, 1]`` and
    ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``,

        q   = q_start + (q_end - q_start) s(tau)
        qd  = (q_end - q_start) s'(tau) / duration,   s'  = 30 tau^2 (1 - tau)^2
        qdd = (q_end - q_start) s''(tau) / duration^2, s'' = 60 tau (1 - tau) (1 - 2 tau)

    so velocity and acceleration are zero at both ends; the reference holds ``q_start``
    before ``t_start`` and ``q_end`` after ``t_start + duration``.

    Parameters
    ----------
    q_start, q_end : pair of float
        Start and end angles (joint 1, joint 2) in rad.
    t_start : float
        Start of the move in s.
    duration : float
        Length of the move in s, > 0.
    """

    kind = "quintic"

    def __init__(
        self,
        q_start: tuple[float, float],
        q_end: tuple[float, float],
        t_start: float = 0.0,
        duration: float = 2.0,
    ) -> None:
        self._set(
            q_start=joint_pair("q_start", q_start),
            q_end=joint_pair("q_end", q_end),
            t_start=finite("t_start", t_start, "s"),
            duration=check_finite_positive("duration", duration),
        )

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.duration
        t_end = self.t_start + T
        tau = np.where(t >= t_end, 1.0, np.where(t <= self.t_start, 0.0, (t - self.t_start) / T))
        tau = np.clip(tau, 0.0, 1.0)
        s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        q0 = np.asarray(self.q_start)
        dq = np.asarray(self.q_end) - q0
        q = q0 + dq * s[:, None]
        # exact end values: q_start + (q_end - q_start) may differ from q_end by rounding
        q = np.where((tau >= 1.0)[:, None], np.asarray(self.q_end), q)
        qd = dq * (ds / T)[:, None]
        qdd = dq * (dds / T**2)[:, None]
        return q, qd, qdd

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "quintic", "q_start", "q_end", "t_start", "duration"}``."""
        return {
            "kind": self.kind,
            "q_start": list(self.q_start),
            "q_end": list(self.q_end),
            "t_start": self.t_start,
            "duration": self.duration,
        }
