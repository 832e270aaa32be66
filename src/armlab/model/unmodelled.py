"""What a controller's model leaves out: actuator, transport delay, sensors, stiction.

Four parts, all off by default, gathered in one :class:`Unmodelled` per run
(:class:`armlab.sim.Run` field ``unmodelled``; scenario tables ``[actuator]``, ``[delay]``,
``[sensor]`` and the Stribeck keys of ``[plant]``, ``docs/scenarios.md``):

* :class:`Actuator` -- between the commanded torque ``u`` (after ``torque_limit``) and the
  torque applied to the joint ``tau_a``: a rate limit, then a first-order lag, a
  second-order lag or a DC motor with gearbox behind a PI current loop (equations in
  ``docs/model.md`` section 8).  Its state is part of the plant state and is integrated by
  the plant's RK4 with the arm.
* :class:`Delay` -- the command applied, and the measurement seen by the law, a whole
  number of control periods late.
* :class:`Sensor` -- encoder quantisation, seeded Gaussian noise on angle and rate, and a
  velocity estimate by backward difference and a first-order filter.
* :class:`Friction` -- the Stribeck static level and velocity, and a regularised Coulomb
  term ``tanh(qd / eps)`` (Armstrong-Helouvry, Dupont and Canudas de Wit, Automatica 30(7),
  1994; Olsson et al., European J. Control 4(3), 1998).

:func:`loop_rows` turns the parts of many runs into the rows the compiled loop reads
(:data:`U_FIELDS`, one per joint); the loop's extended variant
(:mod:`armlab.sim.loop`, ``UNMODELLED``) runs only for batches where :attr:`Unmodelled.active`.
Units: N m, s, rad, rad/s, ohm, H, N m/A, V s/rad, kg m^2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from armlab.errors import ParameterError

__all__ = [
    "Actuator", "Delay", "Friction", "Sensor", "Unmodelled", "OFF", "check_step", "loop_rows",
    "StepProblem", "step_problem", "friction_step_problem",
]  # fmt: skip

#: Actuator models.
ACTUATOR_MODELS = ("none", "first_order", "second_order", "dc_motor")
#: Velocity sources of the law.
VELOCITY_MODES = ("true", "difference")
#: Most delay periods (each one costs a ring-buffer row per arm).
MAX_DELAY = 10_000

# ---- the loop's rows -------------------------------------------------------------------
# Per-joint rows of ``upar[2 * row + joint, arm]`` (row r of joint jt is row 2 r + jt).
# The actuator is the linear system (rates of its state za, zb; ur the rate-limited
# command, qd the joint rate):
#   za' = c0 ur + c1 za + c2 zb + c3 qd,  zb' = c4 ur + c5 za + c6 zb,
#   tau_a = c7 za  (dynamic models)  or  tau_a = ur  (model "none").
U_FIELDS = (
    "dynamic", "c0", "c1", "c2", "c3", "c4", "c5", "c6", "c7", "rate_limit",
    "rotor_inertia", "fs", "inv_vs", "inv_eps", "quantum", "angle_noise", "rate_noise",
    "difference", "alpha", "cmd_delay", "meas_delay",
)  # fmt: skip
(
    U_DYN, U_C0, U_C1, U_C2, U_C3, U_C4, U_C5, U_C6, U_C7, U_RATE, U_JR, U_FS, U_IVS, U_IEPS,
    U_QUANT, U_QNOISE, U_RNOISE, U_DIFF, U_ALPHA, U_CDELAY, U_MDELAY,
) = range(21)  # fmt: skip
N_UF = len(U_FIELDS)


def _pair(name: str, v: Any, *, low: float, strict: bool, inf_ok: bool = False) -> tuple:
    """Two floats (joint 1, joint 2) from a number or a 2-list, each in range."""
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number or 2 numbers, got {v!r}") from None
    if a.size == 1:
        a = np.repeat(a, 2)
    if a.size != 2:
        raise ParameterError(f"`{name}` must have 2 entries (joint 1, joint 2), got {v!r}")
    for x in a:
        ok = (math.isfinite(x) or (inf_ok and x == math.inf)) and (x > low if strict else x >= low)
        if not ok:
            rng = f"> {low:g}" if strict else f">= {low:g}"
            extra = " (inf for none)" if inf_ok else ""
            raise ParameterError(f"`{name}` must be {rng}{extra}, got {v!r}")
    return (float(a[0]), float(a[1]))


def whole_counts(name: str, v: Any) -> tuple[int, int]:
    """Two whole numbers >= 0 (joint 1, joint 2) from one or a 2-list; an integral float
    (``4096.0``) is taken as its integer."""
    items = list(v) if isinstance(v, list | tuple | np.ndarray) else [v]
    if len(items) == 1:
        items = items * 2
    allowed = "a whole number of counts >= 0 (0: no encoder), or two [joint 1, joint 2]"
    if len(items) != 2:
        raise ParameterError(f"`{name}` must be {allowed}, got {v!r}")
    out = []
    for x in items:
        if isinstance(x, bool | np.bool_) or not isinstance(x, int | float | np.integer |
                                                              np.floating):  # fmt: skip
            raise ParameterError(f"`{name}` must be {allowed}, got {v!r}")
        if not (math.isfinite(x) and x >= 0 and float(x).is_integer()):
            raise ParameterError(f"`{name}` must be {allowed}, got {v!r}")
        out.append(int(x))
    return (out[0], out[1])


def _selector_given(part: Any, name: str, default: Any) -> bool:
    """Whether the selector ``name`` of ``part`` was given (not None); sets it to
    ``default`` where it was not."""
    if getattr(part, name) is None:
        object.__setattr__(part, name, default)
        return False
    return True


def _refuse_unselected(part: Any, section: str, selector: str, written: bool,
                       default: Any, keys: dict[str, str]) -> None:
    """Refuse a key of ``part`` that only one choice of ``selector`` reads, given away from
    its default while ``selector`` was left out (``written`` False): it would silently do
    nothing (``Actuator(time_constant=0.05)`` alone is no lag).  A ``selector`` given
    explicitly, even as its ``default``, accepts every key, as in a scenario file
    (:func:`armlab.scenarios.schema._unselected`).  ``keys`` maps each key to the setting
    of ``selector`` that reads it (``"model='first_order'"``)."""
    if written:
        return
    for key, setting in keys.items():
        d = next(f.default for f in fields(part) if f.name == key)
        if getattr(part, key) != (d, d):
            raise ParameterError(
                f"`{section}.{key}` = {getattr(part, key)!r} is set, but `{section}.{selector}` "
                f"is not (its default {default!r} does not use `{key}`, so it would do "
                f"nothing); set {setting}, or write {selector}={default!r} to keep the value "
                "unused"
            )


@dataclass(frozen=True, kw_only=True)
class Actuator:
    """The torque path from the command to the joint (per joint; scalars mean both joints).

    Parameters
    ----------
    model : str
        ``"none"`` (applied = command, the default), ``"first_order"``,
        ``"second_order"`` or ``"dc_motor"``.  Left out, a key that only another model
        reads (``time_constant`` of ``"first_order"``, ...) must stay at its default:
        it would do nothing (:class:`~armlab.errors.ParameterError`).
    time_constant : float or (float, float)
        s, > 0: ``T tau_a' = u - tau_a`` (first_order).
    natural_frequency, damping : float or (float, float)
        rad/s, > 0 and -, > 0: ``tau_a'' = w^2 (u - tau_a) - 2 zeta w tau_a'``
        (second_order).
    rate_limit : float or (float, float)
        N m/s, > 0, ``inf`` for none: the command entering the model ramps at most this
        fast (any model).
    resistance, inductance, torque_constant, back_emf_constant, gear_ratio,
    rotor_inertia, current_loop_bandwidth
        dc_motor: ohm, H, N m/A, V s/rad, -, kg m^2 (motor side), rad/s; all > 0.  The
        joint torque is ``N Kt i``; the PI current loop has ``Kp = L wc``, ``Ki = R wc``
        (its zero cancels the electrical pole: ``i / i_ref = wc / (s + wc)`` without
        back-EMF); the rotor inertia reaches the joint as ``N^2 J`` on the diagonal of the
        mass matrix.
    """

    model: str | None = None  # "none" (None: not given, see above)
    time_constant: Any = 0.005
    natural_frequency: Any = 300.0
    damping: Any = 0.7
    rate_limit: Any = math.inf
    resistance: Any = 1.0
    inductance: Any = 1e-3
    torque_constant: Any = 0.05
    back_emf_constant: Any = 0.05
    gear_ratio: Any = 50.0
    rotor_inertia: Any = 1e-5
    current_loop_bandwidth: Any = 2000.0

    def __post_init__(self) -> None:
        written = _selector_given(self, "model", "none")
        if self.model not in ACTUATOR_MODELS:
            raise ParameterError(
                f"`actuator.model` must be one of {', '.join(ACTUATOR_MODELS)}, got {self.model!r}"
            )
        for name in ("time_constant", "natural_frequency", "damping", "resistance",
                     "inductance", "torque_constant", "back_emf_constant", "gear_ratio",
                     "rotor_inertia", "current_loop_bandwidth"):  # fmt: skip
            object.__setattr__(self, name, _pair(f"actuator.{name}", getattr(self, name),
                                                 low=0.0, strict=True))  # fmt: skip
        object.__setattr__(
            self,
            "rate_limit",
            _pair("actuator.rate_limit", self.rate_limit, low=0.0, strict=True, inf_ok=True),
        )
        readers = {"time_constant": "first_order", "natural_frequency": "second_order",
                   "damping": "second_order"}  # the rest: the DC motor's
        _refuse_unselected(self, "actuator", "model", written, "none", {
            f.name: f"model={readers.get(f.name, 'dc_motor')!r}" for f in fields(self)
            if f.name not in ("model", "rate_limit")})  # fmt: skip

    @property
    def active(self) -> bool:
        return self.model != "none" or any(math.isfinite(r) for r in self.rate_limit)

    def coefficients(self, jt: int) -> tuple[float, ...]:
        """``(dynamic, c0, ..., c7, rotor inertia at the joint)`` of joint ``jt`` (0, 1)."""
        c = [0.0] * 8
        jr = 0.0
        if self.model == "first_order":
            T = self.time_constant[jt]
            c[0], c[1], c[7] = 1.0 / T, -1.0 / T, 1.0
        elif self.model == "second_order":
            w, z = self.natural_frequency[jt], self.damping[jt]
            c[2], c[4], c[5], c[6], c[7] = 1.0, w * w, -w * w, -2.0 * z * w, 1.0
        elif self.model == "dc_motor":
            R, L = self.resistance[jt], self.inductance[jt]
            kt, ke, n = self.torque_constant[jt], self.back_emf_constant[jt], self.gear_ratio[jt]
            wc = self.current_loop_bandwidth[jt]
            # L i' = Kp (i_ref - i) + Ki z - R i - Ke N qd,  z' = i_ref - i,
            # i_ref = u / (N Kt),  Kp = L wc,  Ki = R wc
            c[0] = wc / (n * kt)
            c[1] = -(wc + R / L)
            c[2] = R * wc / L
            c[3] = -ke * n / L
            c[4] = 1.0 / (n * kt)
            c[5] = -1.0
            c[7] = n * kt
            jr = n * n * self.rotor_inertia[jt]
        dyn = 0.0 if self.model == "none" else 1.0
        return (dyn, *c, jr)

    def poles(self, jt: int) -> np.ndarray:
        """Eigenvalues (1/s) of the actuator's state matrix ``[[c1, c2], [c5, c6]]`` of
        joint ``jt`` (0, 1): the modes the plant's RK4 integrates (none for ``"none"``).

        First order: ``-1/T`` (and 0, the unused second state); second order:
        ``w (-zeta +- sqrt(zeta^2 - 1))``; DC motor: ``-wc`` and ``-R/L`` (characteristic
        polynomial ``s^2 + (wc + R/L) s + wc R/L``).
        """
        if self.model == "none":
            return np.empty(0, dtype=complex)
        return np.linalg.eigvals(self.state_matrix(jt)).astype(complex)

    def state_matrix(self, jt: int) -> np.ndarray:
        """``[[c1, c2], [c5, c6]]`` (1/s) of joint ``jt``: ``(za, zb)' = A (za, zb) + ...``."""
        return np.array(self._matrix(jt))

    def _matrix(self, jt: int) -> tuple[tuple[float, float], tuple[float, float]]:
        c = self.coefficients(jt)[1:9]
        return ((c[1], c[2]), (c[5], c[6]))


@dataclass(frozen=True, kw_only=True)
class Delay:
    """Transport delays in whole control periods (both joints).

    Parameters
    ----------
    command_periods : int
        >= 0: the command the law gave ``k`` periods ago enters the actuator now (zero
        torque before the first command arrives).
    measurement_periods : int
        >= 0: the law sees the sensor output of ``k`` periods ago (the first sample's
        before that).
    """

    command_periods: int = 0
    measurement_periods: int = 0

    def __post_init__(self) -> None:
        for name in ("command_periods", "measurement_periods"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | np.integer)
                or not (0 <= v <= MAX_DELAY)
            ):
                raise ParameterError(
                    f"`delay.{name}` must be an integer in [0, {MAX_DELAY}], got {v!r}"
                )
            object.__setattr__(self, name, int(v))

    @property
    def active(self) -> bool:
        return self.command_periods > 0 or self.measurement_periods > 0


@dataclass(frozen=True, kw_only=True)
class Sensor:
    """What the law measures (per joint; scalars mean both joints).

    Parameters
    ----------
    counts_per_rev : int or (int, int)
        Encoder counts per revolution, a whole number >= 0 (0: no quantisation); the angle
        is rounded to the nearest multiple of ``2 pi / counts``.
    angle_noise : float or (float, float)
        rad, >= 0: standard deviation of Gaussian noise added to the (quantised) angle.
    rate_noise : float or (float, float)
        rad/s, >= 0: standard deviation of Gaussian noise added to the rate the law gets.
    velocity : str
        ``"true"`` (the plant's rate, the default) or ``"difference"``: the backward
        difference of the measured angle over a control period through a first-order
        low-pass filter.
    velocity_cutoff : float or (float, float)
        Hz, > 0: cut-off of that filter; away from its default only with ``velocity``
        given (else it would do nothing: :class:`~armlab.errors.ParameterError`).
    """

    counts_per_rev: Any = 0
    angle_noise: Any = 0.0
    rate_noise: Any = 0.0
    velocity: str | None = None  # "true" (None: not given, see above)
    velocity_cutoff: Any = 100.0

    def __post_init__(self) -> None:
        written = _selector_given(self, "velocity", "true")
        if self.velocity not in VELOCITY_MODES:
            raise ParameterError(
                f"`sensor.velocity` must be one of {', '.join(VELOCITY_MODES)}, "
                f"got {self.velocity!r}"
            )
        object.__setattr__(self, "counts_per_rev",
                           whole_counts("sensor.counts_per_rev", self.counts_per_rev))  # fmt: skip
        for name in ("angle_noise", "rate_noise"):
            object.__setattr__(self, name, _pair(f"sensor.{name}", getattr(self, name),
                                                 low=0.0, strict=False))  # fmt: skip
        object.__setattr__(
            self,
            "velocity_cutoff",
            _pair("sensor.velocity_cutoff", self.velocity_cutoff, low=0.0, strict=True),
        )
        _refuse_unselected(self, "sensor", "velocity", written, "true",
                           {"velocity_cutoff": "velocity='difference'"})  # fmt: skip

    @property
    def active(self) -> bool:
        return (self.velocity != "true" or any(c > 0 for c in self.counts_per_rev)
                or any(s > 0 for s in self.angle_noise + self.rate_noise))  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class Friction:
    """Joint friction beyond the arm's ``b qd + fc sign(qd)`` (per joint).

    ``F = (fc + (fs - fc) exp(-(qd / vs)^2)) sgn(qd) + b qd`` with ``sgn = tanh(qd / eps)``
    when ``eps > 0`` (Stribeck curve: Armstrong-Helouvry et al. 1994, eq. 2.4; the tanh
    regularisation: Olsson et al. 1998, section 3).

    Parameters
    ----------
    fs : float or (float, float)
        N m, >= 0: static (breakaway) level, >= the arm's Coulomb level ``fc``; 0 = off
        (the default).
    vs : float or (float, float)
        rad/s, > 0: Stribeck velocity; away from its default only with ``fs`` given
        (else it would do nothing: :class:`~armlab.errors.ParameterError`).
    coulomb_eps : float or (float, float)
        rad/s, >= 0: regularisation velocity of the sign (0: the discontinuous sign).
    """

    fs: Any = None  # 0.0 (None: not given, see above)
    vs: Any = 0.01
    coulomb_eps: Any = 0.0

    def __post_init__(self) -> None:
        written = _selector_given(self, "fs", 0.0)
        object.__setattr__(self, "fs", _pair("plant.fs", self.fs, low=0.0, strict=False))
        object.__setattr__(self, "vs", _pair("plant.vs", self.vs, low=0.0, strict=True))
        object.__setattr__(self, "coulomb_eps", _pair("plant.coulomb_eps", self.coulomb_eps,
                                                      low=0.0, strict=False))  # fmt: skip
        _refuse_unselected(self, "plant", "fs", written, 0.0,
                           {"vs": "fs (N m, >= the arm's Coulomb level fc)"})

    @property
    def active(self) -> bool:
        return any(x > 0 for x in self.fs + self.coulomb_eps)


@dataclass(frozen=True, kw_only=True)
class Unmodelled:
    """The unmodelled dynamics of one run; the default has everything off."""

    actuator: Actuator = field(default_factory=Actuator)
    delay: Delay = field(default_factory=Delay)
    sensor: Sensor = field(default_factory=Sensor)
    friction: Friction = field(default_factory=Friction)

    def __post_init__(self) -> None:
        for name, cls in (("actuator", Actuator), ("delay", Delay), ("sensor", Sensor),
                          ("friction", Friction)):  # fmt: skip
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(
                    f"`unmodelled.{name}` must be a {cls.__name__}, got {getattr(self, name)!r}"
                )

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The parts as plain tables (lists for per-joint values)."""

        def plain(v: Any) -> Any:
            return list(v) if isinstance(v, tuple) else v

        return {
            name: {f.name: plain(getattr(part, f.name)) for f in fields(part)}
            for name, part in (
                ("actuator", self.actuator),
                ("delay", self.delay),
                ("sensor", self.sensor),
                ("friction", self.friction),
            )
        }

    @property
    def active(self) -> bool:
        """Whether any part is on (the loop's extended variant is needed)."""
        return (self.actuator.active or self.delay.active or self.sensor.active
                or self.friction.active)  # fmt: skip


#: Everything off.
OFF = Unmodelled()


def loop_rows(items: Sequence[Unmodelled], period: float) -> np.ndarray:
    """The loop's rows ``upar`` (2 N_UF, n) of ``items``.

    ``period`` (s) is the control period (the velocity filter's coefficient
    ``alpha = 1 - exp(-2 pi fc Tc)``, the exact discretisation of ``y' = 2 pi fc (v - y)``
    with ``v`` held over a period).  The Stribeck velocity and the regularisation width
    enter as reciprocals (``inv_vs`` in s/rad; ``inv_eps``, 0 for none), so that the loop
    multiplies instead of dividing.  With Stribeck off the row ``fs`` is 0 and ``inv_vs`` 1:
    the caller sets ``fs`` to the run's Coulomb level, so that ``fc + (fs - fc) exp(..)``
    is ``fc`` exactly.
    """
    n = len(items)
    out = np.zeros((2 * N_UF, n))
    for k, u in enumerate(items):
        a, s, f, d = u.actuator, u.sensor, u.friction, u.delay
        for jt in range(2):
            coef = a.coefficients(jt)
            row = {U_DYN: coef[0], U_JR: coef[9], U_RATE: a.rate_limit[jt]}
            for m in range(8):
                row[U_C0 + m] = coef[1 + m]
            fs = f.fs[jt]
            row[U_FS] = fs
            row[U_IVS] = 1.0 / f.vs[jt] if fs > 0 else 1.0
            eps = f.coulomb_eps[jt]
            row[U_IEPS] = 1.0 / eps if eps > 0 else 0.0
            cpr = s.counts_per_rev[jt]
            row[U_QUANT] = 2.0 * math.pi / cpr if cpr > 0 else 0.0
            row[U_QNOISE] = s.angle_noise[jt]
            row[U_RNOISE] = s.rate_noise[jt]
            row[U_DIFF] = 1.0 if s.velocity == "difference" else 0.0
            row[U_ALPHA] = 1.0 - math.exp(-2.0 * math.pi * s.velocity_cutoff[jt] * period)
            row[U_CDELAY] = float(d.command_periods)
            row[U_MDELAY] = float(d.measurement_periods)
            for r, v in row.items():
                out[2 * r + jt, k] = v
    return out


def _round(x: float, up: bool) -> float:
    """``x`` to 4 significant digits, rounded up (a lower bound) or down (an upper one)."""
    e = 10.0 ** (math.floor(math.log10(x)) - 3)
    return (math.ceil(x / e - 1e-9) if up else math.floor(x / e + 1e-9)) * e


@dataclass(frozen=True)
class StepProblem:
    """A mode of an actuator that the plant's RK4 step cannot integrate (:func:`step_problem`).

    Attributes
    ----------
    field : str
        The parameter that sets the fast pole (``"time_constant"``, ``"natural_frequency"``,
        ``"inductance"`` or ``"current_loop_bandwidth"``).
    joint : int
        0 or 1.
    value : float
        Its value (s, rad/s, H).
    allowed : str
        What is allowed at this step (the bound rounded to 4 digits on the safe side).
    pole : complex
        The unstable mode ``lambda``, 1/s.
    factor : float
        ``|R(h lambda)| > 1``, its growth per step.
    """

    field: str
    joint: int
    value: float
    allowed: str
    pole: complex
    factor: float

    def message(self, dt: float) -> str:
        """Why, and what is allowed at ``sim.dt`` = ``dt`` (s)."""
        unit = {"time_constant": "s", "inductance": "H"}.get(self.field, "rad/s")
        p = self.pole
        pole = f"{p.real:.4g}" if p.imag == 0 else f"{p.real:.4g} +- {abs(p.imag):.4g}j"
        growth = f"{self.factor:.4g}" if self.factor > 1.001 else f"{self.factor:.8g}"
        return (f"joint {self.joint + 1}: {self.value:g} {unit} gives the actuator a pole "
                f"{pole} 1/s that the plant's fixed RK4 step cannot integrate at `sim.dt` = "
                f"{dt:g} s (|R(h lambda)| = {growth} > 1, RK4 stability: Hairer & "
                f"Wanner II, sec. IV.2; the run would blow up); allowed at `sim.dt` = {dt:g} s: "
                f"{self.allowed}, or a smaller `sim.dt`")  # fmt: skip


def step_problem(actuator: Actuator, h: float) -> StepProblem | None:
    """The first mode of ``actuator`` that the plant's RK4 step ``h`` (s) cannot integrate.

    A mode ``lambda`` (:meth:`Actuator.poles`) is integrated stably iff
    ``|R(h lambda)| <= 1``, ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (Hairer and Wanner,
    *Solving ODEs II*, section IV.2; :mod:`armlab.sim.stability`); beyond it the
    actuator's state grows by ``|R|`` a step and the run leaves its state limits.

    Returns
    -------
    StepProblem or None
        ``None`` when every mode is stable.  The bounds it states are exact: first order
        ``T >= h / 2.7853``; second order ``w <= r(theta) / (h |mu|)`` with
        ``mu = -zeta +- sqrt(zeta^2 - 1)`` the fast pole at ``w = 1`` (1/s) and
        ``r(theta)`` where its ray leaves the region
        (:func:`~armlab.sim.stability.rk4_ray_limit`); DC motor (poles ``-R/L`` and
        ``-wc``) ``L >= R h / 2.7853`` and ``wc <= 2.7853 / h``.
    """
    from armlab.sim.stability import RK4_REAL_LIMIT, rk4_factor, rk4_ray_limit

    if actuator.model == "none":
        return None
    lim = RK4_REAL_LIMIT
    poles = np.linalg.eigvals(np.array([actuator._matrix(0), actuator._matrix(1)]))
    growth = rk4_factor(h * poles)  # (joint, mode)
    if growth.max() <= 1.0 + 1e-12:
        return None
    jt = int(np.argmax(growth.max(axis=1) > 1.0 + 1e-12))  # the first joint that fails
    k = int(np.argmax(growth[jt]))
    pole, factor = complex(poles[jt, k]), float(growth[jt, k])
    if actuator.model == "first_order":
        t_min = _round(h / lim, up=True)
        return StepProblem("time_constant", jt, actuator.time_constant[jt],
                           f"`time_constant` >= {t_min:.4g} s", pole, factor)  # fmt: skip
    if actuator.model == "second_order":
        z = actuator.damping[jt]
        if z < 1.0:
            mu, angle = 1.0, math.acos(-z)
        else:
            mu, angle = z + math.sqrt(z * z - 1.0), math.pi
        w_max = _round(rk4_ray_limit(angle) / (h * mu), up=False)
        return StepProblem(
            "natural_frequency", jt, actuator.natural_frequency[jt],
            f"`natural_frequency` <= {w_max:.4g} rad/s at `damping` = {z:g}", pole, factor,
        )  # fmt: skip
    r, ind = actuator.resistance[jt], actuator.inductance[jt]
    wc = actuator.current_loop_bandwidth[jt]
    if r / ind >= wc:
        l_min = _round(r * h / lim, up=True)
        return StepProblem(
            "inductance", jt, ind,
            f"`inductance` >= {l_min:.4g} H at `resistance` = {r:g} ohm (the electrical "
            "pole: R / L <= 2.785 / h)", pole, factor,
        )  # fmt: skip
    wc_max = _round(lim / h, up=False)
    return StepProblem("current_loop_bandwidth", jt, wc,
                       f"`current_loop_bandwidth` <= {wc_max:.4g} rad/s", pole,
                       factor)  # fmt: skip


def check_step(
    actuators: Sequence[Actuator], h: float, dt: float, prefixes: Sequence[str] | None = None
) -> None:
    """Raise :class:`ParameterError` when the RK4 step ``h`` (s) cannot integrate one of
    ``actuators`` (:func:`step_problem`), naming the first such.

    ``dt`` is ``sim.dt`` as the user wrote it (s); ``prefixes[k]`` names the run of
    ``actuators[k]`` (``"runs[3]."``).  The poles of all of them are found in one
    ``numpy.linalg.eigvals`` of the stacked state matrices.
    """
    from armlab.sim.stability import rk4_factor

    dynamic = [k for k, a in enumerate(actuators) if a.model != "none"]
    if not dynamic:
        return
    mats = np.array([[actuators[k]._matrix(jt) for jt in range(2)] for k in dynamic])
    growth = rk4_factor(h * np.linalg.eigvals(mats)).max(axis=(1, 2))
    for k, g in zip(dynamic, growth, strict=True):
        problem = step_problem(actuators[k], h) if g > 1.0 + 1e-12 else None
        if problem is not None:
            prefix = prefixes[k] if prefixes is not None else ""
            raise ParameterError(f"`{prefix}actuator.{problem.field}`: {problem.message(dt)}")


def friction_step_problem(row: Sequence[float], um: Unmodelled, h: float, dt: float) -> str | None:
    """Why the plant's RK4 step ``h`` (s) cannot integrate the regularised sign of
    ``um.friction`` on the arm of plant row ``row`` (``PLANT_FIELDS``) with the rotor
    inertia ``jr`` of ``um.actuator``, or ``None``.

    Near rest the friction ``level tanh(qd / eps) + b qd`` is a damper of slope
    ``d = level / eps + b`` (N m s/rad; ``level`` the Stribeck level ``fs``, else ``fc``):
    the joints' rates then follow ``qd' = -M(q)^-1 D qd``, whose modes ``-lambda`` solve
    ``det(D - lambda (M + diag(jr))) = 0`` (real, ``M`` depends on ``cos q2`` only).  RK4
    is stable for them iff ``h lambda <= 2.7853`` (Hairer and Wanner II, section IV.2;
    :mod:`armlab.sim.stability`) at every ``q2``; docs/model.md, section 8.  Beyond it a
    joint near rest does not settle: its rate keeps oscillating at the step, about ``eps``
    in size (the ``tanh`` saturates it), a numerical chattering.  The bound stated scales
    both joints' ``eps`` by one factor, found by bisection.
    """
    from armlab.sim.stability import RK4_REAL_LIMIT

    friction = um.friction
    eps = np.asarray(friction.coulomb_eps, dtype=float)
    if not np.any(eps > 0):
        return None
    a1, a2, a3, _, _, b1, b2, fc1, fc2 = (float(x) for x in row)
    jr = (um.actuator.coefficients(0)[-1], um.actuator.coefficients(1)[-1])
    level = np.array([friction.fs[j] if friction.fs[j] > 0 else (fc1, fc2)[j] for j in (0, 1)])
    on = (eps > 0) & (level > 0)
    if not on.any():
        return None
    c2 = np.linspace(-1.0, 1.0, 65)
    m11, m12, m22 = a1 + a2 + 2.0 * a3 * c2 + jr[0], a2 + a3 * c2, np.full(65, a2 + jr[1])
    det = m11 * m22 - m12 * m12

    def fastest(scale: float) -> float:
        d1, d2 = (level / np.where(on, scale * eps, np.inf)) + np.array([b1, b2])
        tr = d1 * m22 + d2 * m11
        return float(np.max((tr + np.sqrt(np.maximum(tr * tr - 4.0 * det * d1 * d2, 0.0)))
                            / (2.0 * det)))  # fmt: skip

    lam = fastest(1.0)
    if h * lam <= RK4_REAL_LIMIT:
        return None
    lo, hi = 1.0, 1e12  # the eps factor that brings h lambda to the limit
    if h * fastest(hi) > RK4_REAL_LIMIT:
        allowed = "a smaller `sim.dt` (the viscous friction `b` alone is too stiff)"
    else:
        for _ in range(200):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if h * fastest(mid) > RK4_REAL_LIMIT else (lo, mid)
            if hi / lo < 1 + 1e-6:
                break
        need = ", ".join(f"{hi * e:.4g}" if o else "0" for e, o in zip(eps, on, strict=True))
        allowed = f"`coulomb_eps` >= ({need}) rad/s, or a smaller `sim.dt`"
    return (f"({eps[0]:g}, {eps[1]:g}) rad/s with friction levels ({level[0]:g}, "
            f"{level[1]:g}) N m: the regularised sign's slope level / eps makes the joints' "
            f"friction mode as fast as {lam:.4g} 1/s, which the plant's fixed RK4 step cannot "
            f"integrate at `sim.dt` = {dt:g} s (h lambda = {h * lam:.4g} > 2.785, RK4 "
            f"stability: Hairer & Wanner II, sec. IV.2: near rest the rates would oscillate "
            f"at the step, about eps in size, instead of settling); allowed: "
            f"{allowed}")  # fmt: skip


def check_friction(friction: Friction, fc: Sequence[float], prefix: str = "") -> None:
    """Raise :class:`ParameterError` when a Stribeck level is below the Coulomb level."""
    for jt in range(2):
        fs = friction.fs[jt]
        if 0 < fs < fc[jt]:
            raise ParameterError(
                f"`{prefix}plant.fs{jt + 1}` must be >= the Coulomb level "
                f"`plant.fc{jt + 1}` = {fc[jt]:g} N m (or 0 for off), got {fs!r}"
            )
