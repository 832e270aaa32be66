"""N arms of one scenario in the compiled step: the arrays, the episodes' draws, the calls.

:class:`Arms` is the part shared by the single environments (N = 1) and the vector
environment: it turns a scenario into the arrays of :func:`armlab.gym.kernel.step_arms`
(plant, reference at the action instants, disturbance parameters and tables, controller
parameters in residual mode), keeps one random generator per arm (Gymnasium's
``np_random``; arm ``i`` of a vector environment reset with ``seed`` draws what a single
environment reset with ``seed + i`` draws), and draws each episode's disturbance seed and,
for ArmReach, its target from it.  Every call returns new output arrays.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba.core.types.function_type import WrapperAddressProtocol

from armlab.control.base import Controller
from armlab.errors import ParameterError, SamplingWarning
from armlab.gym import kernel as K
from armlab.gym.checks import integer, number, pair
from armlab.model.unmodelled import (
    U_ALPHA,
    U_DIFF,
    U_DYN,
    U_FS,
    U_IEPS,
    U_IVS,
    U_JR,
    U_QNOISE,
    U_QUANT,
    U_RATE,
    U_RNOISE,
    Unmodelled,
    loop_rows,
)
from armlab.scenarios import Scenario, load_scenario
from armlab.sim.engine import SimConfig
from armlab.sim.loop import _CP, _DPAR, _RS, CP_MAX

#: Action scale (N m per unit action) when neither ``tau_max`` nor the scenario gives one.
DEFAULT_TAU_MAX = 50.0
#: The environments' ``precision`` choices: the plant's RK4 step in float64 (that of
#: :func:`armlab.sim.simulate`, bit for bit) or float32 (:mod:`armlab.sim.rk4_float32`).
PRECISIONS = ("float64", "float32")
#: Largest ``|q2|`` (rad) of a sampled ArmReach target configuration.
REACH_Q2_MAX = 0.9 * math.pi


# ---- calling the compiled step ----------------------------------------------------
class LawAddress(WrapperAddressProtocol):
    """A compiled law (``LAW_SIGNATURE``) as a first-class function whose address is
    looked up once: passing the numba dispatcher itself makes numba look it up on
    every call (two LLVM symbol look-ups, a large part of a one-arm step)."""

    def __init__(self, dispatcher) -> None:
        cres = dispatcher.get_compile_result(K.LAW_SIGNATURE)
        self._dispatcher = dispatcher  # keeps the machine code alive
        self._addr = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)

    def __wrapper_address__(self) -> int:
        return self._addr

    def signature(self):
        return K.LAW_SIGNATURE


_entry: dict[str, Any] = {}
#: Arms from which a step runs its blocks on numba threads: below, the wake-up of the
#: worker threads costs more than the blocks (64 arms, 10 RK4 steps: about 10 us each).
PARALLEL_MIN_ARMS = 1024


def run_step(args: tuple) -> None:
    """Call :func:`~armlab.gym.kernel.step_arms` (blocks on threads) or
    :func:`~armlab.gym.kernel.step_arms_serial` (fewer than :data:`PARALLEL_MIN_ARMS`
    arms) with ``args``.

    The first call of each compiles it, or loads it from numba's disk cache, for these
    argument types, the law a first-class function of ``LAW_SIGNATURE`` (one machine
    code for every law, like the loop shared by all laws in :mod:`armlab.sim.kernels`).  Later
    calls go to the compiled entry points directly: the dispatcher's type resolution of
    23 arguments (a first-class function among them) costs more than a one-arm step.
    The callers (:class:`armlab.gym.arms.Arms`) always pass the same types.
    """
    name = "parallel" if args[2] >= PARALLEL_MIN_ARMS else "serial"
    entry = _entry.get(name)
    if entry is None:  # each variant compiled on first use (tests use the serial one only)
        import numba

        fn = K.step_arms if name == "parallel" else K.step_arms_serial
        _note_first_compile(fn)
        fn.compile(tuple(numba.typeof(a) for a in args))
        fn.disable_compile(True)
        entry = _entry[name] = fn.overloads[fn.signatures[0]].entry_point
    entry(*args)


def _note_first_compile(fn) -> None:
    """Warn (:class:`~armlab.errors.CompileNote`) when ``fn`` is not in numba's disk cache:
    its first compile takes minutes, which a user should not wait through in silence."""
    from pathlib import Path

    from armlab.errors import CompileNote

    folder = Path(fn.stats.cache_path)
    if not any(folder.glob(f"kernel.{fn.__name__}-*.nbi")):
        warnings.warn(f"armlab.gym: compiling the environments' step `{fn.__name__}` (first "
                      f"use with this cache: 2-4 minutes on 2 cores; then cached in {folder})",
                      CompileNote, stacklevel=4)  # fmt: skip


def check_workspace(n: int) -> None:
    """Stop before allocating the persistent workspace of ``n`` arms over the memory
    budget (:mod:`armlab.sim.budget`): ``N_ROWS x 72`` float64 per block of 64 arms,
    1.8 kB per arm."""
    from armlab.sim.budget import check_budget

    n_blocks = (n + K.BLOCK - 1) // K.BLOCK
    check_budget(8.0 * n_blocks * K.N_ROWS * _RS, None,
                 what=f"`num_envs` = {n} (a workspace of {K.N_ROWS} x {_RS} float64 per "
                      f"block of {K.BLOCK} arms)",
                 fix="use fewer arms or raise the limit")  # fmt: skip


def new_workspace(n: int) -> np.ndarray:
    """A zeroed persistent workspace for ``n`` arms."""
    return np.zeros(((n + K.BLOCK - 1) // K.BLOCK, K.N_ROWS, _RS))


def new_extended(n: int, upar: np.ndarray, xflags: np.ndarray) -> np.ndarray:
    """The kernel's extended rows ``X`` of ``n`` arms (actuator at rest, empty delay
    rings) with the loop's parameter rows ``upar``; no rows when ``xflags[XF_ON]`` is 0.
    Raises :class:`ParameterError` when the delay rings would exceed the memory budget
    (:mod:`armlab.sim.budget`)."""
    n_blocks = (n + K.BLOCK - 1) // K.BLOCK
    if not xflags[K.XF_ON]:
        return np.zeros((n_blocks, 0, _RS))
    n_cd, n_md = int(xflags[K.XF_CD]), int(xflags[K.XF_MD])
    rows = K.x_rows(n_cd, n_md)
    from armlab.sim.budget import check_budget

    check_budget(8.0 * n_blocks * rows * _RS, None,
                 what=f"`delay.command_periods` = {n_cd} and `delay.measurement_periods` = "
                      f"{n_md} for {n} arms (a ring buffer per arm)",
                 fix="use fewer arms or shorter delays")  # fmt: skip
    X = np.zeros((n_blocks, rows, _RS))
    X[:, K._X_UP : K._X_UP + upar.size, :] = upar[None, :, None]
    return X


def column(i: np.ndarray | int) -> tuple:
    """``(block, column)`` of arm ``i`` in the workspace (numpy indices)."""
    return np.asarray(i) // K.BLOCK, np.asarray(i) % K.BLOCK


@dataclass(frozen=True)
class Rewards:
    """Reward weights (``docs/gym.md``, *Reward*).

    Every weight is a finite real number >= 0 (booleans and strings are refused with a
    :class:`~armlab.errors.ParameterError` naming the field); ``error`` is a pair of them.

    Parameters
    ----------
    error : (float, float)
        Weight of the squared tracking error of joint 1, 2 (1/rad^2), ArmTrack.
    action : float
        Weight of the squared action ``|a|^2`` (``a = tau / tau_max``, unitless).
    distance : float
        Weight of the squared tip-to-target distance (1/m^2), ArmReach.
    fail : float
        Penalty per action left in the episode when it ends by divergence.
    """

    error: tuple[float, float] = (100.0, 100.0)
    action: float = 0.01
    distance: float = 1.0
    fail: float = 100.0

    def __post_init__(self) -> None:
        e = pair("Rewards.error", self.error, allow_zero=True, scalar=False, unit="1/rad^2")
        object.__setattr__(self, "error", (float(e[0]), float(e[1])))
        for name, unit in (("action", ""), ("distance", "1/m^2"), ("fail", "per action")):
            v = number(f"Rewards.{name}", getattr(self, name), allow_zero=True, unit=unit)
            object.__setattr__(self, name, v)

    def array(self) -> np.ndarray:
        """The weights in the kernel's order (``W_E1``, ``W_E2``, ``W_U``, ``W_D``,
        ``W_FAIL`` of :mod:`armlab.gym.kernel`)."""
        w = np.zeros(5)
        w[K.W_E1], w[K.W_E2] = self.error
        w[K.W_U], w[K.W_D], w[K.W_FAIL] = self.action, self.distance, self.fail
        return w


def resolve_scenario(scenario: Any, default: str | Scenario) -> Scenario:
    """A :class:`Scenario` from a built-in name, a TOML path, a Scenario or a dict."""
    if scenario is None:
        scenario = default
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | Path):
        return load_scenario(scenario)
    if isinstance(scenario, dict):
        return Scenario.from_dict(scenario)
    raise ParameterError(
        f"`scenario` must be a built-in name, a TOML path, a Scenario or a dict, got "
        f"{type(scenario).__name__}"
    )


def sensor_rows(upar: np.ndarray) -> np.ndarray:
    """The kernel's ``sens`` rows (:data:`armlab.gym.kernel.S_QUANT` ...) from a run's loop
    rows ``upar`` (:func:`unmodelled_rows`)."""
    sens = np.zeros((K.N_SENS, 2))
    for r, u in ((K.S_QUANT, U_QUANT), (K.S_QNOISE, U_QNOISE), (K.S_RNOISE, U_RNOISE),
                 (K.S_DIFF, U_DIFF), (K.S_ALPHA, U_ALPHA)):  # fmt: skip
        sens[r] = upar[2 * u : 2 * u + 2]
    return sens


def unmodelled_rows(unmodelled: Unmodelled, plant: Any, period: float) -> tuple:
    """The loop's rows ``upar`` (2 N_UF,) of a run's unmodelled dynamics and the kernel's
    ``xflags`` (:data:`armlab.gym.kernel.XF_ON` ...).

    ``upar`` is :func:`armlab.model.unmodelled.loop_rows` of ``unmodelled`` with the
    action period ``period`` (s) and, where Stribeck friction is off, the static level set
    to the plant's Coulomb level (``inv_vs`` 1), as :func:`armlab.sim.simulate_batch` sets
    it: the loop's own values, so that a residual environment with zero action repeats
    the loop bit for bit.  (A Stribeck level below the Coulomb level never gets here: the
    scenario's schema refuses it, naming ``plant.fs1`` / ``plant.fs2``.)
    """
    fc = (plant.fc1, plant.fc2)
    upar = loop_rows([unmodelled], period)[:, 0]
    for jt in range(2):
        if unmodelled.friction.fs[jt] == 0:
            upar[2 * U_FS + jt] = fc[jt]
            upar[2 * U_IVS + jt] = 1.0
    xflags = np.zeros(4, dtype=np.int64)
    plant_part = False  # the parts the plain RK4 step does not have (the loop's plant_ext)
    for jt in range(2):
        plant_part = plant_part or bool(
            upar[2 * U_DYN + jt] != 0.0 or upar[2 * U_RATE + jt] != math.inf
            or upar[2 * U_FS + jt] != fc[jt] or upar[2 * U_IEPS + jt] != 0.0
            or upar[2 * U_JR + jt] != 0.0
        )  # fmt: skip
    xflags[K.XF_PLANT] = plant_part
    xflags[K.XF_CD] = unmodelled.delay.command_periods
    xflags[K.XF_MD] = unmodelled.delay.measurement_periods
    xflags[K.XF_ON] = plant_part or unmodelled.delay.active
    return upar, xflags


def env_config(sc: Scenario, physics_steps: int | None) -> SimConfig:
    """The time settings of the environment: the scenario's ``dt``, and one action every
    ``physics_steps`` RK4 steps (``None``: the scenario's own control rate)."""
    base = sc.sim_config()
    if physics_steps is None:
        return base
    physics_steps = integer("physics_steps", physics_steps, none_ok=True)
    rate = 1.0 / (base.dt * physics_steps)
    try:
        return SimConfig(t_final=base.t_final, dt=base.dt, control_rate=rate,
                         transient=base.transient, hf_cutoff=min(base.hf_cutoff, 0.25 * rate),
                         q_limit=base.q_limit, qd_limit=base.qd_limit)  # fmt: skip
    except ParameterError as exc:
        raise ParameterError(
            f"`physics_steps` = {physics_steps} with `sim.dt` = {base.dt:g} s of scenario "
            f"`{sc.name}`: {exc}"
        ) from None


def check_tables(sc: Scenario, config: SimConfig, n_ctrl: int, n: int, tables: bool) -> None:
    """Stop before allocating an episode's time-indexed arrays over the memory budget
    (:mod:`armlab.sim.budget`): the reference at the ``n_ctrl + 1`` action instants and,
    with ``tables``, the disturbance table on the half-step grid."""
    from armlab.sim.budget import check_budget, estimate_bytes

    n_steps = n_ctrl * config.n_sub
    need = estimate_bytes(n_ctrl + 1, n, n_references=1, n_tables=int(tables),
                          n_half=2 * n_steps + 1, n_rec=0)  # fmt: skip
    check_budget(
        need, None,
        what=(f"an episode of scenario `{sc.name}`, `sim.t_final` = {config.t_final:g} s at "
              f"{config.period:g} s per action ({n_ctrl + 1:.4g} action instants, "
              f"{n_steps:.4g} RK4 steps)"),
        fix="shorten `sim.t_final`, cut the episode with `max_episode_steps`, or raise the limit",
    )  # fmt: skip


def resolve_controller(residual: Any, sc: Scenario) -> Controller | None:
    """The controller of residual mode: ``None`` / ``False`` for none, ``True`` for the
    scenario's, a registered name (the scenario's controller if it is of that type,
    else that controller with its defaults and the scenario's nominal arm), or an
    instance."""
    if residual is None or residual is False:
        return None
    if isinstance(residual, Controller):
        return residual
    run_ctrl = sc.to_run().controller
    if residual is True:
        return run_ctrl
    if isinstance(residual, str):
        if residual == run_ctrl.name:
            return run_ctrl
        from armlab.control import make_controller

        return make_controller(residual, nominal=sc.nominal.arm())
    raise ParameterError(
        f"`residual` must be None, True, a controller name or a Controller, got {residual!r}"
    )


class Arms:
    """``n`` arms of one scenario in the compiled step.

    Parameters
    ----------
    n : int
        Number of arms.
    task : int
        :data:`armlab.gym.kernel.TRACK` or :data:`~armlab.gym.kernel.REACH`.
    scenario, physics_steps, residual, tau_max, rewards, max_episode_steps, precision
        See :class:`armlab.gym.ArmTrackEnv`.
    """

    def __init__(self, n: int, task: int, *, scenario: Any, default_scenario: Any,
                 physics_steps: int | None, residual: Any, tau_max: Any,
                 rewards: Rewards, max_episode_steps: int | None,
                 precision: str = "float64") -> None:  # fmt: skip
        if not (isinstance(precision, str) and precision in PRECISIONS):
            raise ParameterError(
                f"`precision` must be one of {', '.join(map(repr, PRECISIONS))}, got {precision!r}"
            )
        n = integer("num_envs", n)
        check_workspace(n)
        max_episode_steps = integer("max_episode_steps", max_episode_steps, none_ok=True)
        if tau_max is not None:
            tau_max = pair("tau_max", tau_max, allow_zero=False, scalar=True,
                           unit="N m per unit action")  # fmt: skip
        if not isinstance(rewards, Rewards):
            raise ParameterError(f"`rewards` must be an armlab.gym.Rewards, got {rewards!r}")
        self.n = int(n)
        self.task = task
        self.precision = precision
        self._default = default_scenario
        self._physics_steps = physics_steps
        self._residual_arg = residual
        self._tau_max_arg = tau_max
        self._max_steps = max_episode_steps
        self.weights = rewards.array()
        self.WS = new_workspace(self.n)
        self.seeds = np.zeros(self.n, dtype=np.uint64)
        self.rngs: list[np.random.Generator | None] = [None] * self.n
        self.rng_seeds: list[int | None] = [None] * self.n
        self.set_scenario(scenario)

    # ---- the scenario ------------------------------------------------------------
    def set_scenario(self, scenario: Any) -> None:
        """Load ``scenario`` for every arm (episodes start afresh on their next reset)."""
        from armlab.disturbance import compile_disturbances
        from armlab.model.dynamics import plant_row

        sc = resolve_scenario(scenario, self._default)
        config = env_config(sc, self._physics_steps)
        run = sc.to_run()
        ctrl = resolve_controller(self._residual_arg, sc)
        if ctrl is not None:  # the base controller runs at the action rate: as simulate does
            msg = ctrl.sampling_warning(config.period)
            if msg:
                warnings.warn(f"residual controller at the action rate: {msg}",
                              SamplingWarning, stacklevel=3)  # fmt: skip
        n_ctrl = config.n_ctrl
        if self._max_steps is not None:
            n_ctrl = min(n_ctrl, self._max_steps)
        check_tables(sc, config, n_ctrl, self.n, run.disturbance.has_tables())
        t = np.arange(n_ctrl + 1) * config.period
        qr, qdr, qddr = run.reference.evaluate(t)
        ref = np.ascontiguousarray(np.concatenate([qr, qdr, qddr], axis=1), dtype=np.float64)
        if not np.all(np.isfinite(ref)):
            raise ParameterError(f"scenario `{sc.name}`: the reference is not finite")
        cd = compile_disturbances([run.disturbance], h=config.h, n_steps=n_ctrl * config.n_sub)
        upar, xflags = unmodelled_rows(run.unmodelled, run.plant, config.period)
        if self.precision == "float32" and xflags[K.XF_PLANT]:
            raise ParameterError(
                f"`precision` = 'float32' steps the plain arm only (viscous and Coulomb "
                f"friction included); scenario `{sc.name}` has an actuator, a rate limit, "
                f"rotor inertia, Stribeck friction or a regularised sign, which the float64 "
                f"step alone integrates: use precision='float64' (the default)"
            )
        sens = sensor_rows(upar)
        X = new_extended(self.n, upar, xflags)
        lim = np.asarray(run.torque_limit, dtype=float)
        scale = self._tau_max_arg  # checked in __init__: None or a (2,) array > 0
        if scale is None:
            scale = lim if np.all(np.isfinite(lim)) else DEFAULT_TAU_MAX
        scale = np.broadcast_to(np.asarray(scale, dtype=float), (2,)).copy()
        if ctrl is None and np.all(np.isinf(lim)):
            lim = scale.copy()  # the action alone: |tau| <= tau_max
        x0 = np.array([*run.q0, *run.qd0], dtype=float)
        cs0 = np.zeros(K.CS_MAX)
        if ctrl is not None:
            cpar = np.asarray(ctrl.param_row(), dtype=float)
            if cpar.size > CP_MAX:
                raise ParameterError(f"controller `{ctrl.name}` has too many parameter rows")
            state = np.asarray(ctrl.initial_state(x0[:2], x0[2:], ref[0]), dtype=float)
            cs0[: state.size] = state
            from armlab.sim.kernels import law_module

            self.law_fn = LawAddress(law_module(ctrl.compiled_law()).law_fn)
        else:
            cpar = np.zeros(0)
            self.law_fn = LawAddress(K.no_law)
        WS = self.WS
        WS[:] = 0.0
        WS[:, K._PL : K._PL + 9, :] = plant_row(run.plant)[None, :, None]
        WS[:, K._TMAX : K._TMAX + 2, :] = lim[None, :, None]
        WS[:, _DPAR : _DPAR + 26, :] = cd.dpar[:, :, 0].reshape(-1)[None, :, None]
        WS[:, _CP : _CP + cpar.size, :] = cpar[None, :, None]
        WS[:, K._E_X0 : K._E_X0 + 4, :] = x0[None, :, None]
        WS[:, K._E_CS0 : K._E_CS0 + K.CS_MAX, :] = cs0[None, :, None]
        WS[:, K._E_SCALE : K._E_SCALE + 2, :] = scale[None, :, None]
        WS[:, K._E_LEN, :] = run.plant.l1
        WS[:, K._E_LEN + 1, :] = run.plant.l2
        self.scenario = sc
        self.config = config
        self.controller = ctrl
        self.x0 = x0
        self.plant = run.plant
        self.tau_scale = scale
        self.tau_limit = lim
        self.n_ctrl = n_ctrl
        self.ref = ref
        self.dtab = np.ascontiguousarray(cd.dtab[0])
        self.dflags = np.ascontiguousarray(cd.dflags, dtype=np.int64)
        self.sens = sens
        self.X = X
        self.xflags = xflags
        self.limits = np.array([config.q_limit, config.qd_limit])

    # ---- random draws ---------------------------------------------------------------
    def seed_arms(self, seeds: list[int | None], mask: np.ndarray) -> None:
        """New generators for the arms in ``mask`` given a seed (Gymnasium's seeding)."""
        from gymnasium.utils import seeding

        for i in np.flatnonzero(mask):
            s = seeds[i]
            if s is not None or self.rngs[i] is None:
                self.rngs[i], self.rng_seeds[i] = seeding.np_random(s)

    def new_episodes(self, mask: np.ndarray) -> None:
        """Draw the episode's disturbance seed (and ArmReach target) of the arms in ``mask``."""
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        seeds = np.empty(idx.size, dtype=np.uint64)
        qt = np.zeros((idx.size, 2))
        for k, i in enumerate(idx):
            rng = self.rngs[i]
            if rng is None:
                from gymnasium.utils import seeding

                rng, self.rng_seeds[i] = seeding.np_random(None)
                self.rngs[i] = rng
            seeds[k] = rng.integers(0, 2**63, dtype=np.int64)  # fits info arrays (int64)
            if self.task == K.REACH:
                qt[k] = rng.uniform((-math.pi, -REACH_Q2_MAX), (math.pi, REACH_Q2_MAX))
        self.seeds[idx] = seeds
        if self.task == K.REACH:
            b, c = column(idx)
            _, tip = self.plant.forward_kinematics(qt)
            self.WS[b, K._E_QT, c] = qt[:, 0]
            self.WS[b, K._E_QT + 1, c] = qt[:, 1]
            self.WS[b, K._E_TGT, c] = tip[:, 0]
            self.WS[b, K._E_TGT + 1, c] = tip[:, 1]
            if self.controller is not None:
                self._reach_controller_states(b, c, qt)

    def _reach_controller_states(self, b: np.ndarray, c: np.ndarray, qt: np.ndarray) -> None:
        """ArmReach in residual mode: each new episode's initial controller state from the
        reference the law tracks, the set-point ``(q_t, 0, 0)`` of its target (not the
        scenario's reference, which ArmReach does not use), e.g. the integral SMC's
        ``s(0)``, so that its ``sigma(0) = 0``.  One call of ``initial_state`` per arm
        starting an episode (about 20 us for the integral SMC, 0.4 us for the SMC)."""
        ctrl = self.controller
        q0, qd0 = self.x0[:2], self.x0[2:]
        for k in range(qt.shape[0]):
            ref0 = np.array([qt[k, 0], qt[k, 1], 0.0, 0.0, 0.0, 0.0])
            state = np.asarray(ctrl.initial_state(q0, qd0, ref0), dtype=float)
            self.WS[b[k], K._E_CS0 : K._E_CS0 + state.size, c[k]] = state

    # ---- the compiled call ------------------------------------------------------------
    def call(self, actions: np.ndarray | None, reset: np.ndarray, do_step: bool) -> tuple:
        """Run :func:`~armlab.gym.kernel.step_arms`; returns new ``obs, rew, term, trunc``."""
        n = self.n
        if actions is None:
            act = np.zeros((n, 2))
        else:
            act = np.ascontiguousarray(actions, dtype=np.float64).reshape(n, 2)
        obs = np.empty((n, K.OBS_SIZE), dtype=np.float32)
        rew = np.empty(n)
        term = np.empty(n, dtype=np.bool_)
        trunc = np.empty(n, dtype=np.bool_)
        c = self.config
        args = (self.WS, self.X, n, self.seeds, act,
                np.ascontiguousarray(reset, dtype=np.bool_), bool(do_step), self.ref,
                self.dtab, self.dflags, self.sens, self.xflags, c.h, c.n_sub, self.n_ctrl,
                self.limits, self.task, self.weights, self.controller is not None,
                self.precision == "float32", self.law_fn, obs, rew, term, trunc)  # fmt: skip
        run_step(args)
        return obs, rew, term, trunc

    # ---- reading the state --------------------------------------------------------------
    def info_one(self) -> dict[str, Any]:
        """Time (s), state, measured state, torque commanded and at the joint (N m),
        disturbance (N m) and seed of arm 0."""
        W = self.WS[0]
        return {
            "t": float(W[K._E_K, 0] * self.config.period),
            "state": W[K._Q1 : K._Q1 + 4, 0].copy(),
            "measured": W[K._E_QM : K._E_QM + 4, 0].copy(),
            "torque": W[K._TAU1 : K._TAU1 + 2, 0].copy(),
            "applied_torque": self.applied_torque()[0],
            "disturbance": W[K._DA1 : K._DA1 + 2, 0].copy(),
            "seed": int(self.seeds[0]),
        }

    def state(self) -> np.ndarray:
        """(n, 4): q1, q2 (rad), qd1, qd2 (rad/s) of every arm."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._Q1 + r, c] for r in range(4)], axis=1)

    def measured(self) -> np.ndarray:
        """(n, 4): the sensor's q1, q2 (rad), qd1, qd2 (rad/s) of every arm at the current
        instant (the true state without a ``[sensor]``)."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._E_QM + r, c] for r in range(4)], axis=1)

    def torque(self) -> np.ndarray:
        """(n, 2): the torque (N m) applied over the last action period."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._TAU1 + r, c] for r in range(2)], axis=1)

    def applied_torque(self) -> np.ndarray:
        """(n, 2): the torque (N m) at the joint at the start of the last action period,
        after the command delay, the rate limit and the actuator (the command itself
        without them; 0 after a reset)."""
        b, c = column(np.arange(self.n))
        if self.xflags[K.XF_ON] and (self.xflags[K.XF_PLANT] or self.xflags[K.XF_CD]):
            return np.stack([self.X[b, K._X_TA + r, c] for r in range(2)], axis=1)
        return self.torque()

    def actuator_state(self) -> np.ndarray:
        """(n, 6): actuator state za1, zb1, za2, zb2 and rate-limited command ur1, ur2 of
        every arm (zeros without an actuator; the units of the model, N m and N m/s, or
        A and A s for the DC motor; ``docs/model.md`` section 8)."""
        if not self.xflags[K.XF_ON]:
            return np.zeros((self.n, 6))
        b, c = column(np.arange(self.n))
        return np.stack([self.X[b, K._X_ZA + r, c] for r in range(6)], axis=1)

    def disturbance(self) -> np.ndarray:
        """(n, 2): the disturbance torque (N m) at the current instant."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._DA1 + r, c] for r in range(2)], axis=1)

    def time(self) -> np.ndarray:
        """(n,): time (s) in each arm's episode."""
        b, c = column(np.arange(self.n))
        return self.WS[b, K._E_K, c] * self.config.period

    def targets(self) -> np.ndarray:
        """(n, 2): ArmReach target (m)."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._E_TGT + r, c] for r in range(2)], axis=1)

    def set_points(self) -> np.ndarray:
        """(n, 2): ArmReach's joint set-point (rad) of each arm's episode: the angles its
        target was drawn from (the target is their tip), the reference of the residual
        law (with zero rate and acceleration); not in the observation."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._E_QT + r, c] for r in range(2)], axis=1)

    def reference(self) -> np.ndarray:
        """(n, 2): the reference angles (rad) at the current instant."""
        b, c = column(np.arange(self.n))
        return np.stack([self.WS[b, K._REF + r, c] for r in range(2)], axis=1)
