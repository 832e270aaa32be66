"""Joint references given as expressions in ``t`` and the two references of the thesis."""

from __future__ import annotations

from typing import Any

import numpy as np

from armlab.expr import Expression
from armlab.trajectory.reference import Reference, expression_in_t, stack

__all__ = ["THESIS_FAST", "THESIS_SLOW", "ExpressionReference"]


class ExpressionReference(Reference):
    """Joint angles given as expressions in the time ``t`` (s), in rad.

    The rates and accelerations are the exact symbolic first and second derivatives
    (:meth:`armlab.expr.Expression.derivative`), evaluated with NumPy.

    Parameters
    ----------
    q1, q2 : str or Expression
        Angle of joint 1 and joint 2 in rad as expressions in ``t`` (s), e.g.
        ``"0.2 + 0.3*cos(t)"``; see :mod:`armlab.expr` for the language.

    Raises
    ------
    ExpressionError
        If an expression is invalid; the message starts with the argument name.

    Examples
    --------
    >>> ref = ExpressionReference("0.2 + 0.3*cos(t)", "0.2 - 0.4*sin(t)")
    >>> q, qd, qdd = ref.evaluate([0.0, 1.0])
    >>> q.shape, qd.round(3).tolist()[0], qdd.round(3).tolist()[0]
    ((2, 2), [-0.0, -0.4], [-0.3, 0.0])
    """

    kind = "expression"

    def __init__(self, q1: str | float | Expression, q2: str | float | Expression) -> None:
        e1, e2 = expression_in_t("q1", q1), expression_in_t("q2", q2)
        d1, d2 = e1.derivative(), e2.derivative()
        self._set(
            q1=e1,
            q2=e2,
            qd1=d1,
            qd2=d2,
            qdd1=d1.derivative(),
            qdd2=d2.derivative(),
        )

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = stack(self.q1.evaluate(t), self.q2.evaluate(t))
        qd = stack(self.qd1.evaluate(t), self.qd2.evaluate(t))
        qdd = stack(self.qdd1.evaluate(t), self.qdd2.evaluate(t))
        return q, qd, qdd

    def _key(self) -> Any:
        return (self.q1, self.q2)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "expression", "q1": <text>, "q2": <text>}`` with the source texts."""
        return {
            "kind": self.kind,
            "q1": self.q1.text or str(self.q1),
            "q2": self.q2.text or str(self.q2),
        }


#: Slow reference of the thesis, eqs. 6.1-6.2 (11.45 + 17.19 cos t deg, 11.45 - 22.91 sin t
#: deg, written in rad as in docs/model.md section 3).
THESIS_SLOW = ExpressionReference("0.2 + 0.3*cos(t)", "0.2 - 0.4*sin(t)")

#: Fast reference of the thesis, eqs. 6.3-6.4 (components at twice the frequency), in rad.
THESIS_FAST = ExpressionReference("0.2 + 0.3*(cos(t) + cos(2*t))", "0.2 - 0.4*(sin(t) + sin(2*t))")
