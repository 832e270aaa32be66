"""The two-link planar arm in a vertical plane: parameters, dynamics, kinematics, regressor.

The plant of the thesis (ch. 3, table 6.1) generalised to links with a centre of mass
anywhere along the link, a rotary inertia about it, a point payload at the tip and joint
friction. Gravity ``g`` acts along ``-y``; ``q1`` is the angle of link 1 from the ``+x``
axis and ``q2`` the angle of link 2 relative to link 1.

The manipulator equation (thesis eq. 3.20, corrected per docs/model.md errata 1 and 9)::

    M(q) qdd + C(q, qd) qd + G(q) + F(qd) = tau + d

with the lumped parameters (``mp`` = payload)::

    a1 = m1 lc1^2 + I1 + (m2 + mp) l1^2      p4 = m1 lc1 + (m2 + mp) l1
    a2 = m2 lc2^2 + I2 + mp l2^2             p5 = m2 lc2 + mp l2
    a3 = (m2 lc2 + mp l2) l1

    M = [[a1 + a2 + 2 a3 cos q2, a2 + a3 cos q2],
         [a2 + a3 cos q2,        a2            ]]
    C = [[-h qd2, -h (qd1 + qd2)],
         [ h qd1,  0            ]],    h = a3 sin q2
    G = g [p4 cos q1 + p5 cos(q1 + q2), p5 cos(q1 + q2)]
    F = [b1 qd1 + fc1 sign(qd1), b2 qd2 + fc2 sign(qd2)]

``C`` is built from the Christoffel symbols of ``M``, so ``Mdot - 2 C`` is skew-symmetric.
For the thesis model (``lc_i = l_i``, ``I_i = 0``, no payload) these are exactly the
matrices of docs/model.md section 1.

Array conventions: every method accepts arrays with any leading batch dimensions; joint
vectors have the joint axis last, of length 2 (``q[..., 0]`` is q1 in rad). Inputs
broadcast against each other. Matrices come back with shape ``(..., 2, 2)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armlab.errors import ParameterError, WorkspaceError, check_finite_positive

__all__ = ["TwoLinkArm"]

FloatArray = NDArray[np.float64]

#: Tolerance on ``|cos q2|`` above 1 still accepted (and clipped) by inverse kinematics.
IK_TOLERANCE = 1e-12

#: Smallest factor a mass may be scaled by in :meth:`TwoLinkArm.perturbed`.
MIN_MASS_FACTOR = 1e-3


def _number(name: str, value: Any, *, allow_zero: bool) -> float:
    """Validate a scalar field; booleans are refused as numbers."""
    if isinstance(value, bool | np.bool_):
        raise ParameterError(f"`{name}` must be a number, got {value!r}")
    return check_finite_positive(name, value, allow_zero=allow_zero)


def _joint(name: str, value: ArrayLike) -> FloatArray:
    """Return ``value`` as a float array whose last axis has length 2."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be an array of numbers, got {value!r}") from None
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ParameterError(
            f"`{name}` must have a last (joint) axis of length 2, got shape {arr.shape}"
        )
    return arr


def _vec(v1: ArrayLike, v2: ArrayLike) -> FloatArray:
    """Stack two broadcastable components into a ``(..., 2)`` array."""
    v1, v2 = np.broadcast_arrays(v1, v2)
    return np.stack([v1, v2], axis=-1)


def _mat(m11: ArrayLike, m12: ArrayLike, m21: ArrayLike, m22: ArrayLike) -> FloatArray:
    """Stack four broadcastable entries into a ``(..., 2, 2)`` array."""
    m11, m12, m21, m22 = np.broadcast_arrays(m11, m12, m21, m22)
    return np.stack([np.stack([m11, m12], axis=-1), np.stack([m21, m22], axis=-1)], axis=-2)


def lumped_parameters(
    m1: Any, m2: Any, l1: Any, l2: Any, lc1: Any, lc2: Any, I1: Any, I2: Any, payload: Any
) -> tuple[Any, Any, Any, Any, Any]:
    """``(a1, a2, a3, p4, p5)`` of arms given by their fields (floats or equal-shape arrays).

    ``a1 = m1 lc1^2 + I1 + (m2 + mp) l1^2``, ``a2 = m2 lc2^2 + I2 + mp l2^2``,
    ``a3 = p5 l1`` (kg m^2), ``p4 = m1 lc1 + (m2 + mp) l1``, ``p5 = m2 lc2 + mp l2`` (kg m);
    thesis eq. 3.20 generalised (``docs/architecture.md``).  :meth:`TwoLinkArm.lumped` and
    the batch engine's vectorised setup both use this one formula.
    """
    a1 = m1 * lc1**2 + I1 + (m2 + payload) * l1**2
    a2 = m2 * lc2**2 + I2 + payload * l2**2
    p5 = m2 * lc2 + payload * l2
    a3 = p5 * l1
    p4 = m1 * lc1 + (m2 + payload) * l1
    return a1, a2, a3, p4, p5


@dataclass(frozen=True, kw_only=True)
class TwoLinkArm:
    """Parameters of a two-link planar arm swinging in the vertical plane.

    The defaults are the thesis arm (table 6.1): each link's mass at its tip on a massless
    rod. See the module docstring for the equation of motion and the lumped parameters.

    Parameters
    ----------
    m1, m2 : float
        Link masses (kg), > 0.
    l1, l2 : float
        Link lengths (m), > 0.
    lc1, lc2 : float or None
        Distance (m) from joint ``i`` to the centre of mass of link ``i``, in ``[0, l_i]``.
        ``None`` (default) means ``l_i``: the mass at the tip, the thesis model. After
        construction the field holds the resolved float.
    I1, I2 : float
        Rotary inertia (kg m^2) of link ``i`` about its centre of mass, >= 0.
    payload : float
        Point mass (kg) at the tip of link 2, >= 0.
    b1, b2 : float
        Viscous friction coefficients (N m s/rad), >= 0.
    fc1, fc2 : float
        Coulomb friction levels (N m), >= 0; the torque is ``fc_i sign(qd_i)`` (zero at
        ``qd_i = 0``, no stiction model).
    g : float
        Gravitational acceleration (m/s^2) along ``-y``, > 0.

    Raises
    ------
    ParameterError
        A field is not a finite number in its range, or the parameters make the mass
        matrix singular for some ``q`` (a massless link 1 carrying a single point mass).

    Notes
    -----
    The instance is immutable; use :meth:`with_changes` or :meth:`perturbed` for a
    modified copy.
    """

    m1: float = 0.7
    m2: float = 0.5
    l1: float = 1.0
    l2: float = 0.8
    lc1: float | None = None
    lc2: float | None = None
    I1: float = 0.0
    I2: float = 0.0
    payload: float = 0.0
    b1: float = 0.0
    b2: float = 0.0
    fc1: float = 0.0
    fc2: float = 0.0
    g: float = 9.8

    def __post_init__(self) -> None:
        positive = ("m1", "m2", "l1", "l2", "g")
        non_negative = ("I1", "I2", "payload", "b1", "b2", "fc1", "fc2")
        for name in positive:
            object.__setattr__(self, name, _number(name, getattr(self, name), allow_zero=False))
        for name in non_negative:
            object.__setattr__(self, name, _number(name, getattr(self, name), allow_zero=True))
        for lc_name, l_name in (("lc1", "l1"), ("lc2", "l2")):
            length = getattr(self, l_name)
            raw = getattr(self, lc_name)
            lc = length if raw is None else _number(lc_name, raw, allow_zero=True)
            if lc > length:
                raise ParameterError(
                    f"`{lc_name}` must be in [0, {l_name}] = [0, {length!r}], got {raw!r}"
                )
            object.__setattr__(self, lc_name, lc)
        a1, a2, a3, _, _ = self.lumped()
        if a2 <= 0.0 or a1 * a2 - a3 * a3 <= 1e-12 * a1 * a2:
            raise ParameterError(
                "the mass matrix is singular for some q "
                f"(a2 = {a2!r}, min det = a1 a2 - a3^2 = {a1 * a2 - a3 * a3!r}): give link 1 "
                "a centre of mass (`lc1` > 0) or an inertia (`I1` > 0), and link 2 an inertia "
                "(`I2` > 0) or a second mass off its centre of mass (`payload` > 0 with "
                "`lc2` < `l2`)"
            )

    # ------------------------------------------------------------------ parameters

    def lumped(self) -> FloatArray:
        """Return the lumped parameters ``[a1, a2, a3, p4, p5]``.

        Returns
        -------
        ndarray, shape (5,)
            ``a1, a2, a3`` in kg m^2 and ``p4, p5`` in kg m, as defined in the module
            docstring (``docs/architecture.md``).
        """
        return np.array(
            lumped_parameters(self.m1, self.m2, self.l1, self.l2, self.lc1, self.lc2,
                              self.I1, self.I2, self.payload),
            dtype=float,
        )  # fmt: skip

    def parameters(self) -> FloatArray:
        """Return the constant parameter vector ``phi`` of the linear parameterisation.

        ``M(q) a + C(q, qd) v + G(q) = Y(q, qd, v, a) phi`` (thesis sec. 5.3, eqs. 5.1
        and 5.5) with ``Y`` from :meth:`regressor` and ``g`` treated as known. ``phi`` is
        the lumped vector of :meth:`lumped`; for tip masses it is ``((m1+m2) l1^2,
        m2 l2^2, m2 l1 l2, (m1+m2) l1, m2 l2)``.

        Returns
        -------
        ndarray, shape (5,)
            ``[a1, a2, a3, p4, p5]`` (kg m^2, kg m^2, kg m^2, kg m, kg m).
        """
        return self.lumped()

    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius (m) of the reachable annulus, ``(|l1 - l2|, l1 + l2)``."""
        return abs(self.l1 - self.l2), self.l1 + self.l2

    def with_changes(self, **changes: Any) -> TwoLinkArm:
        """Return a copy with some fields replaced (validated again).

        A centre of mass at the tip stays at the tip: if ``l_i`` changes, ``lc_i`` is not
        given and the current ``lc_i`` equals the current ``l_i``, the new ``lc_i`` is the
        new ``l_i``.

        Parameters
        ----------
        **changes
            Field names and new values, as for the constructor.

        Returns
        -------
        TwoLinkArm
        """
        for lc_name, l_name in (("lc1", "l1"), ("lc2", "l2")):
            if (
                l_name in changes
                and lc_name not in changes
                and getattr(self, lc_name) == getattr(self, l_name)
            ):
                changes[lc_name] = None
        return dataclasses.replace(self, **changes)

    def perturbed(self, rng: np.random.Generator, rel_std: float) -> TwoLinkArm:
        """Return an arm with randomly scaled masses (parametric uncertainty).

        ``m1``, ``m2`` and ``payload`` are each multiplied by ``1 + rel_std * z`` with
        ``z ~ N(0, 1)`` drawn from ``rng`` in that order (three draws, always), the factor
        clipped below at ``MIN_MASS_FACTOR`` (1e-3) so that masses stay positive. Each
        link's inertia ``I_i`` is scaled with its mass (same geometry); lengths, centres of
        mass and friction are kept. ``self`` is not changed.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of randomness; the result depends only on its state.
        rel_std : float
            Relative standard deviation of the mass factors, >= 0.

        Returns
        -------
        TwoLinkArm
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"`rng` must be a numpy.random.Generator, got {rng!r}")
        rel_std = _number("rel_std", rel_std, allow_zero=True)
        f1, f2, fp = np.maximum(1.0 + rel_std * rng.standard_normal(3), MIN_MASS_FACTOR)
        return dataclasses.replace(
            self,
            m1=self.m1 * float(f1),
            m2=self.m2 * float(f2),
            payload=self.payload * float(fp),
            I1=self.I1 * float(f1),
            I2=self.I2 * float(f2),
        )

    # ------------------------------------------------------------------ dynamics

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Inertia matrix ``M(q)`` (thesis eq. 3.20, docs/model.md erratum 1).

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., 2, 2)
            Symmetric positive definite, kg m^2.
        """
        q = _joint("q", q)
        a1, a2, a3, _, _ = self.lumped()
        c2 = np.cos(q[..., 1])
        m12 = a2 + a3 * c2
        return _mat(a1 + a2 + 2.0 * a3 * c2, m12, m12, a2)

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Coriolis and centrifugal matrix ``C(q, qd)`` (thesis eq. 3.20).

        Built from the Christoffel symbols of ``M``, so ``Mdot - 2 C`` is skew-symmetric.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).
        qd : array_like, shape (..., 2)
            Joint rates (rad/s).

        Returns
        -------
        ndarray, shape (..., 2, 2)
            ``C`` in kg m^2/s; ``C @ qd`` is a torque (N m).
        """
        q = _joint("q", q)
        qd = _joint("qd", qd)
        a3 = self.lumped()[2]
        h = a3 * np.sin(q[..., 1])
        qd1, qd2 = qd[..., 0], qd[..., 1]
        return _mat(-h * qd2, -h * (qd1 + qd2), h * qd1, np.zeros_like(h * qd1))

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Gravity torque ``G(q) = dV/dq`` (thesis eq. 3.20; ``g`` included, erratum 9).

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., 2)
            N m.
        """
        q = _joint("q", q)
        _, _, _, p4, p5 = self.lumped()
        g12 = self.g * p5 * np.cos(q[..., 0] + q[..., 1])
        return _vec(self.g * p4 * np.cos(q[..., 0]) + g12, g12)

    def friction(self, qd: ArrayLike) -> FloatArray:
        """Joint friction torque ``F(qd) = b qd + fc sign(qd)``.

        Parameters
        ----------
        qd : array_like, shape (..., 2)
            Joint rates (rad/s).

        Returns
        -------
        ndarray, shape (..., 2)
            N m, opposing the motion when added to the left-hand side.
        """
        qd = _joint("qd", qd)
        b = np.array([self.b1, self.b2])
        fc = np.array([self.fc1, self.fc2])
        return b * qd + fc * np.sign(qd)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> FloatArray:
        """Joint torque ``tau = M qdd + C qd + G + F(qd)`` for a given motion.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (..., 2)
            Joint angles (rad), rates (rad/s) and accelerations (rad/s^2).

        Returns
        -------
        ndarray, shape (..., 2)
            Torque (N m) that produces ``qdd`` (with no disturbance).
        """
        q = _joint("q", q)
        qd = _joint("qd", qd)
        qdd = _joint("qdd", qdd)
        m = self.mass_matrix(q)
        c = self.coriolis_matrix(q, qd)
        return (
            (m @ qdd[..., None])[..., 0]
            + (c @ qd[..., None])[..., 0]
            + self.gravity(q)
            + self.friction(qd)
        )

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint acceleration solving ``M qdd = tau - C qd - G - F(qd)``.

        Uses the explicit inverse of the 2x2 matrix, batched.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).
        tau : array_like, shape (..., 2)
            Applied torque (N m), disturbance included.

        Returns
        -------
        ndarray, shape (..., 2)
            ``qdd`` in rad/s^2.
        """
        q = _joint("q", q)
        qd = _joint("qd", qd)
        tau = _joint("tau", tau)
        a1, a2, a3, _, _ = self.lumped()
        c2 = np.cos(q[..., 1])
        m11 = a1 + a2 + 2.0 * a3 * c2
        m12 = a2 + a3 * c2
        det = m11 * a2 - m12 * m12
        rhs = tau - (self.coriolis_matrix(q, qd) @ qd[..., None])[..., 0]
        rhs = rhs - self.gravity(q) - self.friction(qd)
        r1, r2 = rhs[..., 0], rhs[..., 1]
        return _vec((a2 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)

    def energy(self, q: ArrayLike, qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Kinetic and potential energy (thesis eqs. 3.17-3.18, erratum 2 re-derived).

        ``T = qd^T M(q) qd / 2`` and ``V = g (p4 sin q1 + p5 sin(q1 + q2))``: potential
        zero at ``y = 0`` (the height of joint 1), ``y`` up, gravity along ``-y``.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        kinetic, potential : ndarray, shape (...)
            Energies in J.
        """
        q = _joint("q", q)
        qd = _joint("qd", qd)
        m = self.mass_matrix(q)
        kinetic = 0.5 * np.einsum("...i,...ij,...j->...", qd, m, qd)
        _, _, _, p4, p5 = self.lumped()
        potential = self.g * (p4 * np.sin(q[..., 0]) + p5 * np.sin(q[..., 0] + q[..., 1]))
        kinetic, potential = np.broadcast_arrays(kinetic, potential)
        return np.array(kinetic), np.array(potential)

    def regressor(self, q: ArrayLike, qd: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Regressor ``Y`` with ``Y(q, qd, v, a) @ phi = M(q) a + C(q, qd) v + G(q)``.

        Thesis sec. 5.3 (eqs. 5.1, 5.5); ``phi`` is :meth:`parameters`. With
        ``c2 = cos q2``, ``s2 = sin q2``, ``c1 = cos q1``, ``c12 = cos(q1 + q2)``::

            Y = [[a_1, a_1 + a_2, (2 a_1 + a_2) c2 - s2 (qd2 v1 + (qd1 + qd2) v2),
                  g c1, g c12],
                 [0,   a_1 + a_2, c2 a_1 + s2 qd1 v1, 0, g c12]]

        ``Y`` depends on the arm only through ``g``. Friction is not part of it.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).
        v, a : array_like, shape (..., 2)
            Reference velocity (rad/s) and acceleration (rad/s^2) that ``C`` and ``M``
            multiply.

        Returns
        -------
        ndarray, shape (..., 2, 5)
            ``Y``; ``Y @ phi`` is a torque in N m.
        """
        q = _joint("q", q)
        qd = _joint("qd", qd)
        v = _joint("v", v)
        a = _joint("a", a)
        q1, q2 = q[..., 0], q[..., 1]
        qd1, qd2 = qd[..., 0], qd[..., 1]
        v1, v2 = v[..., 0], v[..., 1]
        acc1, acc2 = a[..., 0], a[..., 1]
        c2, s2 = np.cos(q2), np.sin(q2)
        gc1 = self.g * np.cos(q1)
        gc12 = self.g * np.cos(q1 + q2)
        y13 = (2.0 * acc1 + acc2) * c2 - s2 * (qd2 * v1 + (qd1 + qd2) * v2)
        y23 = c2 * acc1 + s2 * qd1 * v1
        row1 = np.broadcast_arrays(acc1, acc1 + acc2, y13, gc1, gc12)
        zero = np.zeros_like(row1[0])
        row2 = np.broadcast_arrays(zero, acc1 + acc2, y23, zero, gc12)
        return np.stack([np.stack(row1, axis=-1), np.stack(row2, axis=-1)], axis=-2)

    # ------------------------------------------------------------------ kinematics

    def forward_kinematics(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Positions of the elbow and the tip (thesis eqs. 3.1-3.2).

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        elbow, tip : ndarray, shape (..., 2)
            ``(x, y)`` in m, joint 1 at the origin, ``y`` up.
        """
        q = _joint("q", q)
        q1 = q[..., 0]
        q12 = q1 + q[..., 1]
        elbow = _vec(self.l1 * np.cos(q1), self.l1 * np.sin(q1))
        tip = elbow + _vec(self.l2 * np.cos(q12), self.l2 * np.sin(q12))
        return elbow, tip

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Tip Jacobian ``J = d(x, y)/dq``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., 2, 2)
            ``J[..., i, j] = d(tip_i)/d(q_j)`` in m/rad; tip velocity ``= J @ qd``.
        """
        q = _joint("q", q)
        q1 = q[..., 0]
        q12 = q1 + q[..., 1]
        s1, c1 = self.l1 * np.sin(q1), self.l1 * np.cos(q1)
        s12, c12 = self.l2 * np.sin(q12), self.l2 * np.cos(q12)
        return _mat(-s1 - s12, -s12, c1 + c12, c12)

    def jacobian_dot(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Time derivative of the tip Jacobian along the motion ``qd``.

        Tip acceleration ``= J(q) qdd + Jdot(q, qd) qd``.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        ndarray, shape (..., 2, 2)
            m/(rad s).
        """
        q = _joint("q", q)
        qd = _joint("qd", qd)
        q1 = q[..., 0]
        q12 = q1 + q[..., 1]
        w1 = qd[..., 0]
        w12 = qd[..., 0] + qd[..., 1]
        s1, c1 = self.l1 * np.sin(q1) * w1, self.l1 * np.cos(q1) * w1
        s12, c12 = self.l2 * np.sin(q12) * w12, self.l2 * np.cos(q12) * w12
        return _mat(-c1 - c12, -c12, -s1 - s12, -s12)

    def inverse_kinematics(
        self, x: ArrayLike, y: ArrayLike, *, elbow: Literal["up", "down"] = "down"
    ) -> FloatArray:
        """Joint angles that put the tip at ``(x, y)`` (thesis eqs. 3.3-3.7, erratum 6).

        ``c2 = (x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2)``,
        ``q2 = atan2(±sqrt(1 - c2^2), c2)``,
        ``q1 = atan2(y, x) - atan2(l2 sin q2, l1 + l2 cos q2)``.
        ``c2`` within ``IK_TOLERANCE`` (1e-12) outside ``[-1, 1]`` is clipped.

        Parameters
        ----------
        x, y : array_like, broadcastable
            Tip position (m), joint 1 at the origin, ``y`` up.
        elbow : {"down", "up"}
            ``"down"`` takes the ``+`` branch, ``q2 in [0, pi]`` (for a tip to the right of
            the base the elbow is below the base-tip line); ``"up"`` takes the ``-``
            branch, ``q2 in [-pi, 0]``.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(q1, q2)`` in rad, ``q1`` in ``(-2 pi, 2 pi)``.

        Raises
        ------
        ParameterError
            ``elbow`` is not ``"up"`` or ``"down"``, or ``x``/``y`` is not finite.
        WorkspaceError
            A target lies outside the annulus ``|l1 - l2| <= r <= l1 + l2``.
        """
        if elbow not in ("up", "down"):
            raise ParameterError(f"`elbow` must be 'up' or 'down', got {elbow!r}")
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        for name, arr in (("x", x), ("y", y)):
            if not np.all(np.isfinite(arr)):
                raise ParameterError(f"`{name}` must be finite, got {arr!r}")
        l1, l2 = self.l1, self.l2
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        bad = np.abs(c2) > 1.0 + IK_TOLERANCE
        if np.any(bad):
            idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
            xb, yb = float(x[idx]), float(y[idx])
            lo, hi = self.reach
            raise WorkspaceError(
                f"target (x, y) = ({xb!r}, {yb!r}) m at distance {math.hypot(xb, yb)!r} m "
                f"is outside the workspace: reachable distances are [{lo:.6g}, {hi:.6g}] m "
                f"(|l1 - l2|, l1 + l2); {int(np.count_nonzero(bad))} target(s) unreachable"
            )
        c2 = np.clip(c2, -1.0, 1.0)
        s2 = np.sqrt(1.0 - c2 * c2)
        if elbow == "up":
            s2 = -s2
        q2 = np.arctan2(s2, c2)
        q1 = np.arctan2(y, x) - np.arctan2(l2 * s2, l1 + l2 * c2)
        return _vec(q1, q2)
