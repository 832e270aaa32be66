"""Tip paths in Cartesian space, mapped to joint references by inverse kinematics."""

from __future__ import annotations

from typing import Any

import numpy as np

from armlab.errors import ParameterError, WorkspaceError, check_finite_positive
from armlab.expr import Expression
from armlab.trajectory.reference import Reference, expression_in_t

__all__ = ["SINGULAR_DET", "CartesianPath"]

#: Smallest accepted ``|det J| = l1 l2 |sin q2|`` (m^2) along a Cartesian path.
SINGULAR_DET = 1e-9

_DEFAULT_L1, _DEFAULT_L2 = 1.0, 0.8  # docs/model.md section 1, table 6.1 (m)


# ---- two-link kinematics (private; docs/model.md section 1, thesis eqs. 3.1-3.7) -----


def _fk(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Tip position (m), shape (n, 2), of joint angles ``q`` (rad), thesis eqs. 3.1-3.2."""
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    return np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)], -1)


def _ik(
    x: np.ndarray, y: np.ndarray, l1: float, l2: float, elbow_sign: float
) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (rad), shape (n, 2), reaching ``(x, y)`` (m), and ``c2 = cos q2``.

    Thesis eqs. 3.4-3.7:

    ``c2 = (x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2)``,
    ``q2 = atan2(elbow_sign sqrt(1 - c2^2), c2)`` (erratum 6: the square inside the root),
    ``q1 = atan2(y, x) - atan2(k2, k1)`` with ``k1 = l1 + l2 cos q2``, ``k2 = l2 sin q2``.
    Points with ``|c2| > 1`` give ``nan``; the caller checks reachability.
    """
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    with np.errstate(invalid="ignore"):
        s2 = elbow_sign * np.sqrt(1.0 - c2 * c2)
    q2 = np.arctan2(s2, c2)
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2], axis=-1), c2


def _jacobian(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Tip Jacobian ``d(x, y)/dq`` (m/rad), shape (n, 2, 2)."""
    s1, c1 = np.sin(q[:, 0]), np.cos(q[:, 0])
    s12, c12 = np.sin(q[:, 0] + q[:, 1]), np.cos(q[:, 0] + q[:, 1])
    J = np.empty((q.shape[0], 2, 2))
    J[:, 0, 0] = -l1 * s1 - l2 * s12
    J[:, 0, 1] = -l2 * s12
    J[:, 1, 0] = l1 * c1 + l2 * c12
    J[:, 1, 1] = l2 * c12
    return J


def _jdot_qd(q: np.ndarray, qd: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """``Jdot(q, qd) qd`` (m/s^2), shape (n, 2): the velocity-product tip acceleration."""
    w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    return np.stack(
        [
            -l1 * np.cos(q1) * w1**2 - l2 * np.cos(q12) * w12**2,
            -l1 * np.sin(q1) * w1**2 - l2 * np.sin(q12) * w12**2,
        ],
        axis=-1,
    )


def _solve2(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``J x = b`` for a batch of 2x2 systems by the explicit inverse."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    x0 = (J[:, 1, 1] * b[:, 0] - J[:, 0, 1] * b[:, 1]) / det
    x1 = (-J[:, 1, 0] * b[:, 0] + J[:, 0, 0] * b[:, 1]) / det
    return np.stack([x0, x1], axis=-1)


class CartesianPath(Reference):
    """A tip path ``(x(t), y(t))`` in m, followed through inverse kinematics.

    For each time the joint reference is (docs/model.md section 1, thesis eqs. 3.1-3.7)

        q   = IK(x, y)
        qd  = J(q)^-1 xd
        qdd = J(q)^-1 (xdd - Jdot(q, qd) qd)

    with ``xd``, ``xdd`` the exact derivatives of the path expressions and ``J`` the tip
    Jacobian, ``det J = l1 l2 sin q2``.

    Parameters
    ----------
    x, y : str or Expression
        Tip coordinates in m as expressions in ``t`` (s), in the frame of the shoulder
        (``+x`` horizontal, ``+y`` up).
    arm : object with attributes ``l1``, ``l2``, optional
        The arm (e.g. ``armlab.model.TwoLinkArm``) whose link lengths (m) are used; by
        default the thesis arm, ``l1 = 1.0``, ``l2 = 0.8`` (table 6.1).
    elbow : {"down", "up"}
        Branch of the inverse kinematics: ``"down"`` gives ``q2 >= 0``, ``"up"``
        ``q2 <= 0``.
    l1, l2 : float, optional, keyword-only
        Link lengths in m when no ``arm`` is given (used by scenario files); with an
        ``arm`` they must agree with it.

    Raises
    ------
    ExpressionError
        If ``x`` or ``y`` is not a valid expression.
    ParameterError
        If ``elbow`` or a link length is invalid.

    Notes
    -----
    :meth:`evaluate` raises :class:`~armlab.errors.WorkspaceError` naming the first time
    and point at which the path leaves the workspace (``|c2| > 1``) or comes within
    ``|det J| < 1e-9`` of a singular (stretched or folded) configuration.  ``q1`` is
    ``atan2(y, x) - atan2(k2, k1)`` as in thesis eq. 3.5, continuous along a path except
    where the path crosses the negative ``x`` axis, where it jumps by ``2 pi``; ``q2`` lies
    in ``[0, pi]`` (``"down"``) or ``[-pi, 0]`` (``"up"``).
    """

    kind = "cartesian"
    _not_in_dict = ("arm",)

    def __init__(
        self,
        x: str | float | Expression,
        y: str | float | Expression,
        arm: Any = None,
        elbow: str = "down",
        *,
        l1: float | None = None,
        l2: float | None = None,
    ) -> None:
        ex, ey = expression_in_t("x", x), expression_in_t("y", y)
        if elbow not in ("down", "up"):
            raise ParameterError(f"`elbow` must be 'down' or 'up', got {elbow!r}")
        if arm is not None:
            try:
                arm_l1, arm_l2 = arm.l1, arm.l2
            except AttributeError:
                raise ParameterError(
                    f"`arm` must have link lengths `l1` and `l2` (m), got {arm!r}"
                ) from None
            arm_l1 = check_finite_positive("arm.l1", arm_l1)
            arm_l2 = check_finite_positive("arm.l2", arm_l2)
            for name, given, actual in (("l1", l1, arm_l1), ("l2", l2, arm_l2)):
                if given is not None and check_finite_positive(name, given) != actual:
                    raise ParameterError(
                        f"`{name}` = {given!r} m disagrees with the arm's {name} = {actual!r} m"
                    )
            L1, L2 = arm_l1, arm_l2
        else:
            L1 = _DEFAULT_L1 if l1 is None else check_finite_positive("l1", l1)
            L2 = _DEFAULT_L2 if l2 is None else check_finite_positive("l2", l2)
        xd, yd = ex.derivative(), ey.derivative()
        self._set(
            x=ex,
            y=ey,
            arm=arm,
            elbow=elbow,
            l1=L1,
            l2=L2,
            _xd=xd,
            _yd=yd,
            _xdd=xd.derivative(),
            _ydd=yd.derivative(),
        )

    def tip(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip position (m), velocity (m/s) and acceleration (m/s^2), each shape (n, 2)."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        p = np.stack([self.x.evaluate(tt), self.y.evaluate(tt)], axis=-1)
        v = np.stack([self._xd.evaluate(tt), self._yd.evaluate(tt)], axis=-1)
        a = np.stack([self._xdd.evaluate(tt), self._ydd.evaluate(tt)], axis=-1)
        return p, v, a

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        l1, l2 = self.l1, self.l2
        p, v, a = self.tip(t)
        sign = 1.0 if self.elbow == "down" else -1.0
        q, c2 = _ik(p[:, 0], p[:, 1], l1, l2, sign)
        bad = ~np.isfinite(c2) | (np.abs(c2) > 1.0)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise WorkspaceError(
                f"the tip path leaves the workspace at t = {t[i]:.6g} s: point "
                f"(x, y) = ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m is at distance "
                f"{np.hypot(p[i, 0], p[i, 1]):.6g} m from the shoulder, the arm reaches "
                f"{abs(l1 - l2):.6g} to {l1 + l2:.6g} m (l1 = {l1:g} m, l2 = {l2:g} m)"
            )
        det = l1 * l2 * np.sin(q[:, 1])
        singular = np.abs(det) < SINGULAR_DET
        if np.any(singular):
            i = int(np.argmax(singular))
            raise WorkspaceError(
                f"the tip path passes through a singular configuration at t = {t[i]:.6g} s: "
                f"point (x, y) = ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m needs the arm "
                f"{'stretched' if c2[i] > 0 else 'folded'} (|det J| = {abs(det[i]):.3g} "
                f"< {SINGULAR_DET:g} m^2), where joint rates are unbounded"
            )
        J = _jacobian(q, l1, l2)
        qd = _solve2(J, v)
        qdd = _solve2(J, a - _jdot_qd(q, qd, l1, l2))
        return q, qd, qdd

    def _key(self) -> Any:
        return (self.x, self.y, self.elbow, self.l1, self.l2)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "cartesian", "x", "y", "elbow", "l1", "l2"}`` (lengths in m)."""
        return {
            "kind": self.kind,
            "x": self.x.text or str(self.x),
            "y": self.y.text or str(self.y),
            "elbow": self.elbow,
            "l1": self.l1,
            "l2": self.l2,
        }
