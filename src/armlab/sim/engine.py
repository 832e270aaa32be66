"""Preparing runs for the compiled loop, running it, and reading its output.

A single run (:func:`simulate`) is a batch of one (:func:`simulate_batch`): both fill the
same structure-of-arrays and call the same compiled loop, so a member of a batch equals
the single run bit for bit.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armlab.control.base import Controller
from armlab.disturbance import NONE, Disturbance, NonFiniteDisturbance, compile_disturbances
from armlab.errors import ParameterError, SamplingWarning, SimulationError
from armlab.metrics import CHATTER_METRICS
from armlab.model import TwoLinkArm
from armlab.model.dynamics import plant_row, plant_rows
from armlab.model.unmodelled import (
    OFF,
    Unmodelled,
    check_friction,
    check_step,
    friction_step_problem,
    loop_rows,
)
from armlab.sim import loop as L
from armlab.sim import status as S
from armlab.sim.budget import check_budget, estimate_bytes, human
from armlab.sim.budget import memory_limit as _budget
from armlab.sim.kernels import kernel as _kernel
from armlab.sim.result import SimulationResult
from armlab.trajectory.reference import Reference

#: Metric names produced by the loop, each a (2,) array per run (joint 1, joint 2).
METRICS = (
    "rms_error", "max_error", "rms_error_after", "max_error_after", "iae", "itae",
    "control_energy", "peak_torque", "torque_variation", "hf_share", "reaching_time",
)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """Time settings shared by all runs of a batch.

    Parameters
    ----------
    t_final : float
        Duration (s).
    dt : float
        Plant RK4 step (s).
    control_rate : float
        Controller sampling rate (Hz); ``1 / control_rate`` must be a multiple of ``dt``.
    transient : float
        Start (s) of the window of the ``*_after`` metrics.
    hf_cutoff : float
        Cut-off (Hz) of the high-pass filter of the ``hf_share`` chattering metric, and of
        the one that separates chattering from motion in the single run's chattering
        metrics (:func:`armlab.metrics.chattering`).
    q_limit, qd_limit : float
        A state beyond these (rad, rad/s) counts as diverged.
    """

    t_final: float = 20.0
    dt: float = 1e-4
    control_rate: float = 1e4
    transient: float = 5.0
    hf_cutoff: float = 10.0
    q_limit: float = 1e3
    qd_limit: float = 1e4

    def __post_init__(self) -> None:
        for name in ("t_final", "dt", "control_rate", "hf_cutoff", "q_limit", "qd_limit"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(f"`{name}` must be a finite number > 0, got {v!r}")
        if not (math.isfinite(self.transient) and 0 <= self.transient <= self.t_final):
            raise ParameterError(
                f"`transient` must be in [0, t_final = {self.t_final}], got {self.transient!r}"
            )
        ratio = 1.0 / (self.control_rate * self.dt)
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ParameterError(
                f"`control_rate` {self.control_rate:g} Hz: the control period must be a whole "
                f"multiple of `dt` = {self.dt:g} s (e.g. control_rate = {1 / self.dt:g} Hz "
                f"or {1 / (10 * self.dt):g} Hz)"
            )
        n = self.t_final * self.control_rate
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ParameterError(
                f"`t_final` {self.t_final!r} s must be a whole number of control periods "
                f"({1 / self.control_rate:g} s)"
            )
        if self.hf_cutoff >= 0.5 * self.control_rate:
            raise ParameterError(
                f"`hf_cutoff` {self.hf_cutoff:g} Hz must be below the Nyquist rate "
                f"{0.5 * self.control_rate:g} Hz"
            )

    @property
    def period(self) -> float:
        """Control period (s)."""
        return 1.0 / self.control_rate

    @property
    def n_sub(self) -> int:
        """RK4 steps per control period."""
        return int(round(1.0 / (self.control_rate * self.dt)))

    @property
    def n_ctrl(self) -> int:
        """Control periods in the run (samples are ``n_ctrl + 1``, both ends included)."""
        return int(round(self.t_final * self.control_rate))

    @property
    def h(self) -> float:
        """The RK4 step actually used: ``period / n_sub`` (s)."""
        return self.period / self.n_sub

    def sample_times(self) -> np.ndarray:
        """Control instants (s), ``n_ctrl + 1`` of them."""
        return np.arange(self.n_ctrl + 1) * self.period


@dataclass(frozen=True, kw_only=True)
class Run:
    """Everything that may differ between the runs of a batch.

    Parameters
    ----------
    plant : TwoLinkArm
        The simulated arm.
    controller : Controller
        The controller (with its own nominal arm).
    reference : Reference
        Joint reference.
    disturbance : Disturbance
        External torques.
    q0, qd0 : (float, float)
        Initial angles (rad) and rates (rad/s).
    seed : int
        Seed of the random disturbance terms (0 <= seed < 2**64).
    torque_limit : (float, float)
        Actuator limit per joint (N m); ``inf`` for none.
    unmodelled : Unmodelled
        Actuator, delays, sensors and Stribeck friction (:mod:`armlab.model.unmodelled`);
        default: all off.  A group of runs with any of it on runs the loop's extended
        variant, which gives the runs with it off the same numbers as the plain loop.
    """

    plant: TwoLinkArm = field(default_factory=TwoLinkArm)
    controller: Controller
    reference: Reference
    disturbance: Disturbance = NONE
    q0: tuple[float, float] = (0.0, 0.0)
    qd0: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    torque_limit: tuple[float, float] = (math.inf, math.inf)
    unmodelled: Unmodelled = OFF


@dataclass(frozen=True, repr=False)
class BatchResult:
    """Output of :func:`simulate_batch`.

    Attributes
    ----------
    metrics : dict of (N, 2) arrays -- per run and joint, NaN for runs that did not finish.
    status : (N,) int -- loop status codes: 0 finished, 1 diverged (non-finite state),
        2 state beyond the limits; :attr:`status_text` gives the texts of
        :mod:`armlab.sim.status`.
    fail_time : (N,) s -- time of divergence (NaN if none).
    fail_state : (N, 4) -- q1, q2, qd1, qd2 when it diverged (NaN if none).
    final_state : (N, 4) -- q1, q2, qd1, qd2 at t_final.
    t : (n_rec,) s and trajectories : (16, n_rec, N) with rows ``loop.REC_FIELDS``, when
        recorded (``record_stride > 0``), else empty.
    final_controller_state : (n_state, N) -- controller state at t_final, rows
        ``state_names`` of the controller class (one zero row if it has none).
    reference_table : (n_ref, n_samples, 6) and reference_index : (N,) -- the distinct
        references at the control instants (q1, q2, qd1, qd2, qdd1, qdd2) and which one
        each run used.
    timings : dict -- wall time (s) of ``setup`` (arrays, tables), ``loop`` (the compiled
        loop, including compilation on a first call) and ``finish`` (metrics).
    t_final : (N,) s -- duration of each run.
    measured : (6, n_rec, N), rows ``loop.XREC_FIELDS`` -- what the law got (angles rad,
        rates rad/s, after sensor and measurement delay) and the torque applied to the
        joint (N m, after command delay, rate limit and actuator), when recorded; equal to
        the true state and ``tau`` for runs without unmodelled dynamics.
    """

    metrics: dict[str, np.ndarray]
    status: np.ndarray
    fail_time: np.ndarray
    fail_state: np.ndarray
    final_state: np.ndarray
    t: np.ndarray
    trajectories: np.ndarray
    final_controller_state: np.ndarray | None = None
    reference_table: np.ndarray | None = None
    reference_index: np.ndarray | None = None
    timings: dict[str, float] = field(default_factory=dict)
    t_final: np.ndarray | None = None
    measured: np.ndarray = field(default_factory=lambda: np.zeros((len(L.XREC_FIELDS), 0, 0)))

    @property
    def n(self) -> int:
        return int(self.status.size)

    def reference_angles(self) -> np.ndarray | None:
        """The reference angles (rad) of each run at the recorded times, shape (n_rec, 2,
        N) as ``q_ref`` of :func:`armlab.metrics.chattering_batch`; None unless every
        control sample was recorded (the reference table is at the control instants)."""
        table = self.reference_table
        if table is None or self.reference_index is None or table.shape[1] != self.t.size:
            return None
        return table[self.reference_index][:, :, 0:2].transpose(1, 2, 0)

    @property
    def status_text(self) -> np.ndarray:
        """(N,) str -- how each run ended: ``finished``, ``diverged`` or ``state_limit``."""
        return np.array([S.status_text(c) for c in self.status], dtype=object)

    @property
    def success(self) -> np.ndarray:
        """(N,) bool -- the runs that finished."""
        return self.status == L.OK

    def message(self, i: int) -> str:
        """One line saying how run ``i`` ended (:func:`armlab.sim.status.status_message`)."""
        t_final = float(self.t_final[i]) if self.t_final is not None else float("nan")
        return S.status_message(self.status[i], t_final, self.fail_time[i], self.fail_state[i])

    def __repr__(self) -> str:
        from armlab.html.notebook import short_repr

        return short_repr(self, "batch")

    def _repr_html_(self) -> str:
        """Notebook display: runs per status, metric statistics with units."""
        from armlab.html.notebook import batch_html

        return batch_html(self)


def _pair(name: str, v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size == 1:
        a = np.repeat(a, 2)
    if a.size != 2:
        raise ParameterError(f"`{name}` must have 2 entries (joint 1, joint 2), got {v!r}")
    return a


def _limit(name: str, v: Any) -> np.ndarray:
    lim = _pair(name, v)
    if np.any(lim <= 0):
        raise ParameterError(f"`{name}` must be > 0, got {v!r}")
    return lim


def _seed(seed: Any) -> int:
    if not (isinstance(seed, int | np.integer) and 0 <= int(seed) < 2**64):
        raise ParameterError(f"`seed` must be an integer in [0, 2**64), got {seed!r}")
    return int(seed)


def _ref_key(ref: Reference) -> str:
    return repr(ref.to_dict())


def simulate_batch(
    runs: Sequence[Run],
    config: SimConfig | Sequence[SimConfig] | None = None,
    *,
    record_stride: int = 0,
    threads: int | None = None,
    warn: bool = True,
    memory_limit: float | str | None = None,
) -> BatchResult:
    """Simulate many arms at once on the compiled loop.

    Parameters
    ----------
    runs : sequence of Run
        One entry per arm.  Anything a run holds may differ between runs, the controller
        type included.
    config : SimConfig or sequence of SimConfig
        Time settings: one for all runs, or one per run.  Runs are grouped by compiled law
        (controller class, and for ``smc`` tanh or not) and time settings; each group is
        one call of the compiled loop, and the results come back in the order of ``runs``.
    record_stride : int
        Keep trajectories every ``record_stride`` control samples (0: keep none; memory
        ``16 * 8 * N * n_samples / stride`` bytes).  Needs one time setting for all runs.
    threads : int, optional
        numba threads for the blocks of arms (default: all cores).
    warn : bool
        Emit :class:`~armlab.errors.SamplingWarning` when the rate is too slow.
    memory_limit : float or str, optional
        Budget (bytes, or a size such as ``"2GB"``) of the time-indexed arrays; default:
        ``ARMLAB_MEMORY_LIMIT`` or half the available memory (:mod:`armlab.sim.budget`).

    Returns
    -------
    BatchResult
        Metrics accumulated in the loop, status and failure details per run.

    Raises
    ------
    ParameterError
        For bad input, found before the loop starts: a reference or disturbance that is
        not finite over the run (the message names ``runs[k].reference.q1`` or
        ``runs[k].disturbance.d1`` and the first time it fails), an actuator whose pole
        the RK4 step cannot integrate (``runs[k].actuator.time_constant`` ...,
        :func:`armlab.model.unmodelled.step_problem`), or a run whose arrays would not fit
        in ``memory_limit``.
    """
    if len(runs) == 0:
        raise ParameterError("`runs` is empty: give at least one run")
    if config is None or isinstance(config, SimConfig):
        configs = [config or SimConfig()] * len(runs)
    else:
        configs = list(config)
        if len(configs) != len(runs):
            raise ParameterError(
                f"`config` has {len(configs)} entries for {len(runs)} runs: give one "
                f"SimConfig, or one per run"
            )
        for k, c in enumerate(configs):
            if not isinstance(c, SimConfig):
                raise ParameterError(f"`config[{k}]` must be a SimConfig, got {c!r}")
    groups: dict[tuple, list[int]] = {}
    for k, (r, c) in enumerate(zip(runs, configs, strict=True)):
        if not isinstance(r, Run):
            raise ParameterError(f"`runs[{k}]` must be a Run, got {type(r).__name__}")
        law = r.controller.compiled_law()
        groups.setdefault((type(r.controller), law, c), []).append(k)
    names = [f"runs[{k}]." for k in range(len(runs))]
    if len(groups) == 1:
        return _simulate_group(runs, configs[0], record_stride, threads, warn, names,
                               memory_limit)  # fmt: skip
    if record_stride and len({c for c in configs}) > 1:
        raise ParameterError(
            "`record_stride` > 0 needs one time setting for all runs (one time grid); "
            "record the groups of equal `config` separately"
        )
    parts = [
        (np.asarray(idx), _simulate_group([runs[k] for k in idx], configs[idx[0]],
                                          record_stride, threads, warn,
                                          [names[k] for k in idx], memory_limit))
        for idx in groups.values()
    ]  # fmt: skip
    return _merge(parts, len(runs), same_grid=len({c for c in configs}) == 1)


def _merge(parts: list[tuple[np.ndarray, BatchResult]], n: int, same_grid: bool) -> BatchResult:
    """One :class:`BatchResult` in run order from the results of groups of runs."""

    def fill(get, shape_tail=(), dtype=float, pad=np.nan):
        out = np.full((n, *shape_tail), pad, dtype=dtype)
        for idx, res in parts:
            out[idx] = get(res)
        return out

    first = parts[0][1]
    metrics = {key: fill(lambda r, key=key: r.metrics[key], (2,)) for key in first.metrics}
    n_state = max(r.final_controller_state.shape[0] for _, r in parts)
    state = np.full((n_state, n), np.nan)
    for idx, r in parts:
        state[: r.final_controller_state.shape[0], idx] = r.final_controller_state
    if same_grid:
        tables, index, offset = [], np.empty(n, dtype=np.int64), 0
        for idx, r in parts:
            tables.append(r.reference_table)
            index[idx] = r.reference_index + offset
            offset += r.reference_table.shape[0]
        table, ref_index = np.concatenate(tables), index
        rec = np.zeros((*first.trajectories.shape[:2], n if first.trajectories.size else 0))
        xrec = np.zeros((*first.measured.shape[:2], n if first.measured.size else 0))
        if rec.size:
            for idx, r in parts:
                rec[:, :, idx] = r.trajectories
                xrec[:, :, idx] = r.measured
    else:
        table, ref_index, rec = None, None, np.zeros((len(L.REC_FIELDS), 0, 0))
        xrec = np.zeros((len(L.XREC_FIELDS), 0, 0))
    return BatchResult(
        metrics=metrics,
        status=fill(lambda r: r.status, dtype=np.int64, pad=0),
        fail_time=fill(lambda r: r.fail_time),
        fail_state=fill(lambda r: r.fail_state, (4,)),
        final_state=fill(lambda r: r.final_state, (4,)),
        t=first.t if same_grid else np.empty(0),
        trajectories=rec,
        final_controller_state=state,
        reference_table=table,
        reference_index=ref_index,
        timings={k: sum(r.timings[k] for _, r in parts) for k in first.timings},
        t_final=fill(lambda r: r.t_final),
        measured=xrec,
    )


def _simulate_group(
    runs: Sequence[Run], config: SimConfig, record_stride: int, threads: int | None, warn: bool,
    names: Sequence[str], memory_limit: float | str | None = None,
) -> BatchResult:  # fmt: skip
    """:func:`simulate_batch` for runs of one compiled law and one time setting.

    ``names[k]`` prefixes the argument names of run ``k`` in error messages (``"runs[3]."``
    in a batch, ``""`` for :func:`simulate`).
    """
    t_start = time.perf_counter()
    ctrl_cls = type(runs[0].controller)
    law = runs[0].controller.compiled_law()
    if not isinstance(record_stride, int | np.integer) or record_stride < 0:
        raise ParameterError(f"`record_stride` must be an integer >= 0, got {record_stride!r}")
    record_stride = int(record_stride)
    n = len(runs)
    h, n_sub, n_ctrl, period = config.h, config.n_sub, config.n_ctrl, config.period
    n_rec = (n_ctrl // record_stride + 1) if record_stride else 0
    _check_size(runs, config, n_rec, memory_limit)
    t_samples = config.sample_times()

    if warn:
        seen: set[str] = set()
        for c in dict.fromkeys(r.controller for r in runs):  # distinct controllers, in order
            msg = c.sampling_warning(period)
            if msg and msg not in seen:
                seen.add(msg)
                warnings.warn(msg, SamplingWarning, stacklevel=2)

    # references: one table per distinct reference, shared by the arms that use it
    ref_keys: dict[str, int] = {}
    ref_list: list[Reference] = []
    ref_idx = np.empty(n, dtype=np.int64)
    key_of: dict[int, str] = {}  # id(reference) -> key: to_dict once per object
    for k, r in enumerate(runs):
        key = key_of.get(id(r.reference))
        if key is None:
            key = key_of[id(r.reference)] = _ref_key(r.reference)
        if key not in ref_keys:
            ref_keys[key] = len(ref_list)
            ref_list.append(r.reference)
        ref_idx[k] = ref_keys[key]
    ref = np.empty((len(ref_list), n_ctrl + 1, 6))
    for k, rf in enumerate(ref_list):
        with np.errstate(all="ignore"):  # a non-finite value is reported below, by name
            qr, qdr, qddr = rf.evaluate(t_samples)
        ref[k, :, 0:2] = qr
        ref[k, :, 2:4] = qdr
        ref[k, :, 4:6] = qddr
        _check_reference(rf, ref[k], t_samples, names[int(np.argmax(ref_idx == k))])

    plant = _columns([r.plant for r in runs], plant_rows)
    cpar = _columns([r.controller for r in runs], _stacked(lambda c: c.param_row()))
    n_state = max(1, len(ctrl_cls.state_names))
    if cpar.shape[0] > L.CP_MAX or n_state > L.CS_MAX:
        raise ParameterError(
            f"controller `{ctrl_cls.name}` has {cpar.shape[0]} parameter rows and {n_state} "
            f"state rows; the compiled loop holds at most {L.CP_MAX} and {L.CS_MAX}"
        )
    cstate = np.zeros((n_state, n))
    x0 = np.empty((4, n))  # C order: numba compiles one loop per array layout
    x0[:2] = _values("q0", [r.q0 for r in runs], _pair).T
    x0[2:] = _values("qd0", [r.qd0 for r in runs], _pair).T
    tau_max = np.ascontiguousarray(
        _values("torque_limit", [r.torque_limit for r in runs], _limit).T
    )
    seeds = np.array([_seed(r.seed) for r in runs], dtype=np.uint64)
    if ctrl_cls.state_names:
        for k, r in enumerate(runs):
            cstate[:, k] = r.controller.initial_state(x0[:2, k], x0[2:, k], ref[ref_idx[k], 0])
    boundary = _columns([r.controller for r in runs], _stacked(lambda c: c.boundary()))
    phi = np.where(np.isnan(boundary), np.inf, boundary)
    if not np.all(np.isfinite(x0)):
        raise ParameterError("`q0` / `qd0` must be finite")
    try:
        cd = compile_disturbances([r.disturbance for r in runs], h=h, n_steps=n_ctrl * n_sub)
    except NonFiniteDisturbance as exc:
        raise NonFiniteDisturbance(exc.arm, exc.joint, exc.time, exc.value,
                                   prefix=names[exc.arm]) from None  # fmt: skip

    sos = _highpass_sos(config.hf_cutoff, config.control_rate)
    k_after = int(math.ceil(config.transient / period - 1e-9))
    rec = np.zeros((len(L.REC_FIELDS), n_rec, n if n_rec else 0))
    stride = max(record_stride, 1)
    acc = np.zeros((len(L.ACC_FIELDS), 2, n))
    status = np.zeros(n, dtype=np.int64)
    fail = np.full((5, n), np.nan)
    limits = np.array([config.q_limit, config.qd_limit])
    for k, r in enumerate(runs):
        if not isinstance(r.unmodelled, Unmodelled):
            raise ParameterError(f"`{names[k]}unmodelled` must be an Unmodelled, got "
                                 f"{r.unmodelled!r}")  # fmt: skip
    extended = any(r.unmodelled.active for r in runs)
    if extended:
        seen_f: set = set()
        for k, r in enumerate(runs):
            check_friction(r.unmodelled.friction, (r.plant.fc1, r.plant.fc2), names[k])
            key = (r.plant, r.unmodelled.friction, r.unmodelled.actuator)
            if max(key[1].coulomb_eps) > 0 and key not in seen_f:
                seen_f.add(key)
                why = friction_step_problem(plant_row(r.plant), r.unmodelled, h, config.dt)
                if why:
                    raise ParameterError(f"`{names[k]}plant.coulomb_eps`: {why}")
        first: dict = {}  # each distinct actuator once, named by its first run
        for k, r in enumerate(runs):
            first.setdefault(r.unmodelled.actuator, k)
        check_step(list(first), h, config.dt, [names[k] for k in first.values()])
        upar = _columns([r.unmodelled for r in runs], lambda items: loop_rows(items, period))
        # with Stribeck off the loop's static level is the run's own Coulomb level
        from armlab.model.unmodelled import U_FS, U_IVS

        off = np.array([[r.unmodelled.friction.fs[jt] == 0 for r in runs] for jt in range(2)])
        for jt in range(2):
            upar[2 * U_FS + jt] = np.where(off[jt], plant[7 + jt], upar[2 * U_FS + jt])
            upar[2 * U_IVS + jt] = np.where(off[jt], 1.0, upar[2 * U_IVS + jt])
        xrec = np.zeros((len(L.XREC_FIELDS), n_rec, n if n_rec else 0))
    else:
        upar = np.zeros((2 * L.N_UF, n))
        xrec = np.zeros((len(L.XREC_FIELDS), 0, 0))

    kernel = _kernel(law, n, extended)
    t_loop = time.perf_counter()
    import numba

    if threads is not None:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    arrays = (plant, cpar, cstate, x0, ref, ref_idx, cd.dtab, cd.dtab_idx, cd.dpar, seeds,
              cd.dflags, tau_max, phi)  # fmt: skip
    assert all(a.flags.c_contiguous for a in arrays)  # else numba compiles the loop again
    kernel(
        plant, cpar, cstate, x0, ref, ref_idx, cd.dtab, cd.dtab_idx, cd.dpar, seeds, cd.dflags,
        tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, stride, rec, acc, status, fail,
        upar, xrec, numba.get_num_threads(),
    )  # fmt: skip
    if not extended and n_rec:  # measured = true, applied = commanded
        xrec = np.concatenate([rec[0:4], rec[6:8]])

    t_finish = time.perf_counter()
    metrics = _finish_metrics(acc, config, n_ctrl, k_after, status, np.isnan(boundary.T))
    return BatchResult(
        metrics=metrics,
        status=status,
        fail_time=fail[0],
        fail_state=fail[1:].T.copy(),
        final_state=x0.T.copy(),
        t=t_samples[::stride][:n_rec] if n_rec else np.empty(0),
        trajectories=rec,
        final_controller_state=cstate,
        reference_table=ref,
        reference_index=ref_idx,
        timings={
            "setup": t_loop - t_start,
            "loop": t_finish - t_loop,
            "finish": time.perf_counter() - t_finish,
        },
        t_final=np.full(n, config.t_final),
        measured=xrec,
    )


_QUANTITY = ("angle", "angle", "rate", "rate", "acceleration", "acceleration")
_UNIT = ("rad", "rad", "rad/s", "rad/s", "rad/s^2", "rad/s^2")


def _check_reference(rf: Reference, table: np.ndarray, t: np.ndarray, prefix: str) -> None:
    """Raise :class:`ParameterError` naming the reference key whose table is not finite."""
    bad = ~np.isfinite(table)
    if not bad.any():
        return
    row = int(np.argmax(bad.any(axis=1)))
    col = int(np.argmax(bad[row]))
    joint = col % 2
    key = f"{prefix}reference.{rf.source_key(joint)}"
    what = f"{_QUANTITY[col]} {('q', 'qd', 'qdd')[col // 2]}{joint + 1}"
    raise ParameterError(
        f"`{key}` is not finite over the run: at t = {t[row]:.6g} s its {what} is "
        f"{table[row, col]:g} {_UNIT[col]}; the reference and its first two derivatives must "
        f"be finite on [0, {t[-1]:g}] s"
    )


def _need(runs: Sequence[Run], config: SimConfig, n_rec: int) -> tuple[float, str]:
    """Bytes of the time-indexed arrays of a group recording ``n_rec`` samples per run,
    and the settings that set them (for messages)."""
    n_steps = config.n_ctrl * config.n_sub
    n_refs = len({id(r.reference) for r in runs})
    n_tables = len({id(r.disturbance) for r in runs if r.disturbance.has_tables()})
    fields = len(L.REC_FIELDS) + (len(L.XREC_FIELDS) if any(r.unmodelled.active for r in runs)
                                  else 0)  # fmt: skip
    need = estimate_bytes(config.n_ctrl + 1, len(runs), n_references=n_refs,
                          n_tables=n_tables, n_half=2 * n_steps + 1, n_rec=n_rec,
                          n_rec_fields=fields)  # fmt: skip
    what = (f"a run of `sim.t_final` = {config.t_final:g} s at `sim.dt` = {config.dt:g} s "
            f"and `sim.control_rate` = {config.control_rate:g} Hz ({config.n_ctrl + 1:.4g} "
            f"samples, {n_steps:.4g} RK4 steps, {len(runs)} run(s), {n_rec:.4g} recorded "
            f"samples each)")  # fmt: skip
    return need, what


def _check_size(runs: Sequence[Run], config: SimConfig, n_rec: int, limit: Any) -> None:
    """Estimate the time-indexed arrays of a group and stop before allocating them."""
    need, what = _need(runs, config, n_rec)
    check_budget(
        need, limit, what=what,
        fix=("shorten `sim.t_final`, lengthen `sim.dt` / lower `sim.control_rate` where the "
             "accuracy allows, record fewer samples (`sim.record_every`, `--every`), or raise "
             "the limit"),
    )  # fmt: skip


def _full_recording(run: Run, config: SimConfig, limit: Any) -> str:
    """``""`` when the single run can record every control sample and compute the
    chattering metrics within the memory budget, else the reason it cannot (one line).

    The need is the recording of every sample (:func:`_need`) plus the working arrays of
    :func:`armlab.metrics.chattering`, :data:`armlab.metrics.CHATTER_WORK_BYTES` per
    sample of its window.
    """
    from armlab.metrics import CHATTER_WORK_BYTES

    n_full = config.n_ctrl + 1
    need, _ = _need([run], config, n_full)
    n_window = n_full - int(math.ceil(config.transient / config.period - 1e-9))
    need += CHATTER_WORK_BYTES * max(n_window, 0)
    budget, source = _budget(limit)
    if need <= budget:
        return ""
    return (
        f"the chattering metrics ({', '.join(CHATTER_METRICS)}) were not computed: "
        f"recording every control sample of this run ({n_full:.4g} samples) and "
        f"filtering it needs about {human(need)} of memory, over the limit of "
        f"{human(budget)} ({source}); shorten `sim.t_final` or raise the limit"
    )


@functools.lru_cache(maxsize=32)
def _highpass_sos(cutoff: float, rate: float) -> np.ndarray:
    """4th-order Butterworth high-pass (``hf_share`` metric) as second-order sections.

    Designed by :func:`scipy.signal.butter` once per (cut-off Hz, rate Hz) and kept in the
    armlab cache folder: importing ``scipy.signal`` takes longer than a short run.
    """
    from armlab.files import atomic_write
    from armlab.sim.kernels import cache_dir

    path = cache_dir() / "filters" / f"butter4_highpass_{cutoff!r}_{rate!r}.npy"
    try:
        sos = np.load(path)
        if sos.shape == (2, 6) and np.all(np.isfinite(sos)):
            return np.ascontiguousarray(sos, dtype=np.float64)
    except (OSError, ValueError):
        pass
    from scipy.signal import butter

    sos = np.ascontiguousarray(butter(4, cutoff, btype="highpass", fs=rate, output="sos"))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda p: np.save(p, sos))
    except OSError:  # a read-only cache only costs the import next time
        pass
    return sos


def _columns(objects: Sequence[Any], columns: Any) -> np.ndarray:
    """``columns(distinct)[:, index]``: ``columns`` builds the (rows, n) array of a list of
    distinct objects once (runs of a batch usually share their plant and controller
    objects), and each run gets the column of its object."""
    first: dict[int, int] = {}
    distinct: list[Any] = []
    index = np.empty(len(objects), dtype=np.int64)
    for k, o in enumerate(objects):
        j = first.get(id(o))
        if j is None:
            j = first[id(o)] = len(distinct)
            distinct.append(o)
        index[k] = j
    return np.ascontiguousarray(np.asarray(columns(distinct), dtype=np.float64)[:, index])


def _stacked(row: Any) -> Any:
    """``columns`` for :func:`_columns` from a function of one object."""
    return lambda objs: np.stack([np.asarray(row(o), dtype=np.float64) for o in objs], axis=1)


def _values(name: str, values: Sequence[Any], convert: Any) -> np.ndarray:
    """``np.stack([convert(name, v) for v in values])``, converting each distinct value once."""
    seen: dict[Any, np.ndarray] = {}
    out = []
    for v in values:
        try:
            a = seen.get(v)
        except TypeError:  # unhashable (a list): convert it each time
            a = None
        if a is None:
            a = convert(name, v)
            try:
                seen[v] = a
            except TypeError:
                pass
        out.append(a)
    return np.stack(out)


def _finish_metrics(acc, config, n_ctrl, k_after, status, no_layer) -> dict[str, np.ndarray]:
    """Turn the loop's accumulators (11, 2, N) into metrics (N, 2), as :mod:`armlab.metrics`."""
    a = {name: acc[k].T for k, name in enumerate(L.ACC_FIELDS)}
    n_samples = n_ctrl + 1
    n_after = max(n_samples - k_after, 1)
    period = config.period
    with np.errstate(invalid="ignore", divide="ignore"):
        hf = np.where(a["sum_tau2"] > 0, a["sum_hp2"] / a["sum_tau2"], 0.0)
    last = a["last_outside"]
    t_end = n_ctrl * period
    reach = np.where(last < 0, 0.0, last + period)
    reach = np.where(last >= t_end - 0.5 * period, np.nan, reach)
    reach = np.where(no_layer, np.nan, reach)
    out = {
        "rms_error": np.sqrt(a["sum_e2"] / n_samples),
        "max_error": a["max_e"],
        "rms_error_after": np.sqrt(a["sum_e2_after"] / n_after),
        "max_error_after": a["max_e_after"],
        "iae": a["sum_abs_e"] * period,
        "itae": a["sum_t_abs_e"] * period,
        "control_energy": a["sum_tau2"] * period,
        "peak_torque": a["peak_tau"],
        "torque_variation": a["sum_dtau"] / t_end,
        "hf_share": hf,
        "reaching_time": reach,
    }
    bad = status != 0
    for v in out.values():
        v[bad] = np.nan
    return out


def simulate(
    plant: TwoLinkArm,
    controller: Controller,
    reference: Reference,
    disturbance: Disturbance = NONE,
    *,
    q0: Sequence[float] = (0.0, 0.0),
    qd0: Sequence[float] = (0.0, 0.0),
    seed: int = 0,
    torque_limit: Sequence[float] | float = math.inf,
    unmodelled: Unmodelled = OFF,
    config: SimConfig | None = None,
    warn: bool = True,
    info: dict[str, Any] | None = None,
    record_every: int = 1,
    raise_on_failure: bool = False,
    memory_limit: float | str | None = None,
) -> SimulationResult:
    """Simulate one arm under ``controller`` and return its trajectories and metrics.

    Like SciPy's ``solve_ivp``, a run that does not finish is a result, not an exception:
    ``result.status`` says how it ended (:mod:`armlab.sim.status`: ``finished``,
    ``diverged``, ``state_limit``), ``result.message`` says when and in which state, and
    the trajectories stop at the last sample before the failure.

    Parameters
    ----------
    plant : TwoLinkArm
        The simulated arm.
    controller : Controller
        The controller, with its own nominal arm.
    reference : Reference
        Joint reference (rad).
    disturbance : Disturbance
        External torques (N m).
    q0, qd0 : (float, float)
        Initial angles (rad) and rates (rad/s).
    seed : int
        Seed of random disturbance terms.
    torque_limit : float or (float, float)
        Actuator limit (N m), ``inf`` for none.
    unmodelled : Unmodelled
        Actuator, delays, sensors and Stribeck friction (:mod:`armlab.model.unmodelled`);
        default: all off (the plain loop, the same numbers as without the argument).
    config : SimConfig
        Duration, plant step and control rate (defaults: 20 s, 1e-4 s, 10 kHz).
    warn : bool
        Warn when the control period is too long for the gains.
    info : dict, optional
        Extra entries for ``result.info`` (e.g. the scenario name).
    record_every : int
        Keep every ``record_every``-th control sample in the result (1: all).  The metrics
        use every sample whatever the stride: the loop accumulates most of them, and the
        chattering metrics (:data:`armlab.metrics.CHATTER_METRICS`) come from every sample
        recorded in memory, the result being thinned afterwards.  When that recording would
        not fit ``memory_limit``, the run records every ``record_every``-th sample only, the
        chattering metrics are NaN and ``result.info["chatter_note"]`` says why.
    raise_on_failure : bool
        Raise :class:`~armlab.errors.SimulationError` instead of returning a result whose
        status is not ``finished``.
    memory_limit : float or str, optional
        Budget of the run's arrays (bytes or ``"2GB"``); default ``ARMLAB_MEMORY_LIMIT`` or
        half the available memory (:mod:`armlab.sim.budget`).

    Returns
    -------
    SimulationResult
        Trajectories (up to the failure, if any), metrics (NaN unless finished), status.

    Raises
    ------
    ParameterError
        For bad input, before the loop starts: e.g. a reference or disturbance that is not
        finite over the run (naming ``reference.q1`` / ``disturbance.d1`` and the time), an
        actuator too fast for the RK4 step (naming ``actuator.time_constant`` ... and
        ``sim.dt``), or a run too large for ``memory_limit`` (naming ``t_final`` and ``dt``).
    SimulationError
        With ``raise_on_failure`` only: the run did not finish; the message names the time
        (s) and the state.
    """
    config = config or SimConfig()
    if not isinstance(config, SimConfig):
        raise ParameterError(f"`config` must be a SimConfig, got {config!r}")
    if not (isinstance(record_every, int | np.integer) and not isinstance(record_every, bool)
            and record_every >= 1):  # fmt: skip
        raise ParameterError(f"`record_every` must be an integer >= 1, got {record_every!r}")
    tl = tuple(_pair("torque_limit", torque_limit))
    run = Run(plant=plant, controller=controller, reference=reference, disturbance=disturbance,
              q0=tuple(q0), qd0=tuple(qd0), seed=seed, torque_limit=tl,
              unmodelled=unmodelled)  # fmt: skip
    stride = int(record_every)
    # every control sample is recorded when it and the filter's work fit the budget, for
    # the chattering metrics; the result is then thinned to `stride`
    chatter_note = _full_recording(run, config, memory_limit)
    out = _simulate_group([run], config, stride if chatter_note else 1, None, warn, [""],
                          memory_limit)  # fmt: skip
    message = out.message(0)
    if raise_on_failure and out.status[0] != L.OK:
        raise SimulationError(f"simulation {message}")
    metrics = {k: v[0].copy() for k, v in out.metrics.items()}
    metrics.update(_chatter(out, config, chatter_note))
    step = 1 if chatter_note else stride  # thinning still to do
    rec, t, xrec = out.trajectories[:, ::step, 0], out.t[::step], out.measured[:, ::step, 0]
    table = out.reference_table[0, ::stride][: t.size]
    if stride > 1:  # copies: a strided view would keep every sample alive
        rec, t, xrec, table = (np.ascontiguousarray(a) for a in (rec, t, xrec, table))
    if out.status[0] != L.OK:  # keep the samples before the failure (the loop went on at rest)
        keep = int(np.searchsorted(t, out.fail_time[0] - 0.5 * config.period))
        rec, t, table = rec[:, :keep], t[:keep], table[:keep]
        xrec = xrec[:, :keep]
    qr, qdr, qddr = table[:, 0:2], table[:, 2:4], table[:, 4:6]

    def two(a: int) -> np.ndarray:
        return rec[a : a + 2].T  # (n, 2) view: column k is contiguous

    tau, tau_sw = two(6), two(8)
    meta = {
        "controller": controller.to_dict(),
        "plant": _arm_dict(plant),
        "nominal": _arm_dict(controller.nominal),
        "reference": reference.to_dict(),
        "disturbance": disturbance.to_dict(),
        "q0": list(map(float, q0)),
        "qd0": list(map(float, qd0)),
        "seed": int(seed),
        "torque_limit": [float(x) for x in tl],
        "t_final": config.t_final,
        "dt": config.h,
        "control_rate": config.control_rate,
        "transient": config.transient,
        "record_every": stride,
        "boundary": [float(x) for x in controller.boundary()],
    }
    if chatter_note:
        meta["chatter_note"] = chatter_note
    if unmodelled.active:
        meta["unmodelled"] = unmodelled.to_dict()
    if out.status[0] != L.OK:
        meta["fail_time"] = float(out.fail_time[0])
        meta["fail_state"] = [float(x) for x in out.fail_state[0]]
    meta.update(info or {})
    return SimulationResult(
        t=t, q=two(0), qd=two(2), qdd=two(4), q_ref=qr, qd_ref=qdr, qdd_ref=qddr,
        tau=tau, tau_nominal=tau - tau_sw, tau_switching=tau_sw, s=two(10),
        disturbance=two(12), estimate=two(14),
        q_meas=xrec[0:2].T, qd_meas=xrec[2:4].T, tau_applied=xrec[4:6].T,
        metrics=metrics, status=S.status_text(out.status[0]), message=message, info=meta,
    )  # fmt: skip


def _chatter(out: BatchResult, config: SimConfig, note: str) -> dict[str, np.ndarray]:
    """The chattering metrics of the single run in ``out`` (recorded at every control
    sample unless ``note`` says why not): :func:`armlab.metrics.chattering` of ``s`` and
    of the tracking error ``q - q_ref`` after ``config.transient``, cut-off
    ``config.hf_cutoff``, as the chattering study's
    :func:`~armlab.metrics.chattering_batch` with ``q_ref``; NaN when the run did not
    finish or ``note`` is set."""
    from armlab.metrics import chattering

    if note or out.status[0] != L.OK or out.t.size < 2:
        return {k: np.full(2, np.nan) for k in CHATTER_METRICS}
    rec = out.trajectories[:, :, 0]
    q_ref = out.reference_table[0][: out.t.size, 0:2]
    return chattering(out.t, rec[0:2].T, rec[10:12].T, config.transient, config.hf_cutoff,
                      q_ref=q_ref)  # fmt: skip


def _arm_dict(arm: TwoLinkArm) -> dict[str, float]:
    import dataclasses

    return {f.name: float(getattr(arm, f.name)) for f in dataclasses.fields(arm)}
