"""Constant set-points and steps between two set-points (regulation tasks)."""

from __future__ import annotations

from typing import Any

import numpy as np

from armlab.errors import check_finite_positive
from armlab.trajectory.reference import Reference, finite, joint_pair

__all__ = ["Setpoint", "Step"]


class Setpoint(Reference):
    """A constant joint target (regulation, docs/model.md section 6 "holding a fixed angle").

    Parameters
    ----------
    q1, q2 : float
        Target angles of joint 1 and joint 2 in rad.

    Notes
    -----
    ``qd`` and ``qdd`` are identically zero.
    """

    kind = "setpoint"

    def __init__(self, q1: float, q2: float) -> None:
        self._set(q1=finite("q1", q1, "rad"), q2=finite("q2", q2, "rad"))

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.empty((t.size, 2))
        q[:, 0] = self.q1
        q[:, 1] = self.q2
        return q, np.zeros_like(q), np.zeros_like(q)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "setpoint", "q1": float, "q2": float}`` (rad)."""
        return {"kind": self.kind, "q1": self.q1, "q2": self.q2}


class Step(Reference):
    """A set-point that jumps from ``q_initial`` to ``q_final`` at ``t_step``.

    Parameters
    ----------
    q_initial : pair of float
        Target angles (joint 1, joint 2) in rad before ``t_step``.
    q_final : pair of float
        Target angles in rad from ``t_step`` on (the step is right-continuous:
        ``q(t_step) = q_final``).
    t_step : float
        Time of the step in s, >= 0.

    Notes
    -----
    ``qd`` and ``qdd`` are taken as zero everywhere (the impulse at ``t_step`` is left
    out), as for a set-point changed by an operator.  Use :class:`QuinticMove` for a smooth
    transition with true derivatives.
    """

    kind = "step"

    def __init__(
        self,
        q_initial: tuple[float, float],
        q_final: tuple[float, float],
        t_step: float,
    ) -> None:
        self._set(
            q_initial=joint_pair("q_initial", q_initial),
            q_final=joint_pair("q_final", q_final),
            t_step=check_finite_positive("t_step", t_step, allow_zero=True),
        )

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        after = (t >= self.t_step)[:, None]
        q = np.where(after, np.asarray(self.q_final), np.asarray(self.q_initial))
        return q, np.zeros_like(q), np.zeros_like(q)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "step", "q_initial": [..], "q_final": [..], "t_step": float}``."""
        return {
            "kind": self.kind,
            "q_initial": list(self.q_initial),
            "q_final": list(self.q_final),
            "t_step": self.t_step,
        }
