"""Environment steps per second of armlab's vector environment (issue 12 item 5).

One environment step is one action of one arm: ``physics_steps`` RK4 steps of the plant
(10 by default: the thesis ``dt`` = 1e-4 s, one action per ms).  Prints, timed in this run
on this machine, for N = 1, 64, 1024, 16384 arms of ``armlab/ArmTrack-v0``
(``thesis_slow_sat``, torque from the action):

* ``make_vec(..., vectorization_mode="vector_entry_point")``: the compiled step;
* ``gymnasium.vector.SyncVectorEnv`` of the single environment (a Python loop over arms;
  fewer steps at large N), and the ratio;
* what bounds the compiled step: the time of a call that only resets (no physics: the
  call overhead, per call) against the physics (per RK4 arm-step), from the same run;
* the same largest N in the calling thread only (on a shared machine the numba threads
  may wait for each other);
* the residual mode (``residual="smc"``: the thesis SMC plus the action) at the largest N;
* the scenario with a ``[sensor]`` (:data:`SENSOR`: encoder, noise on angle and rate,
  difference velocity) against without, at the largest N, timed alternately in this run;
* ``precision="float32"`` (the plain arm's RK4 step in float32, 16 arms per AVX-512
  vector) against the default float64, at the largest N, timed alternately in this run;
* the scenario with everything of :data:`UNMODELLED` on (second-order actuator behind a
  rate limit, command delay 2, measurement delay 1, Stribeck friction with a regularised
  sign, and the sensor) against the plain scenario, at the largest N, timed alternately;
* armlab's own loop (``simulate_batch``) on the same work, the bound for a step that must
  return to Python every action;
* Gymnasium's ``Reacher-v5`` (MuJoCo) if MuJoCo is installed, else a line saying so;
* with ``--only-action-check``, only the cost of the step's input check of the actions
  (``armlab.gym.checks``: dtype, shape, finite; one numpy pass over the batch) against the
  whole step, at the largest N, timed alternately in this run.

    python benchmarks/gym.py [--sizes 1 64 1024 16384] [--seconds 1.0] [--physics-steps 10]
                             [--only-unmodelled] [--only-precision] [--only-action-check]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numba
import numpy as np

import armlab.gym  # noqa: F401  (registers the ids)
from armlab.gym import ArmTrackEnv
from armlab.gym import arms as arms_mod

ENV_ID = "armlab/ArmTrack-v0"
SCENARIO = "thesis_slow_sat"
#: The sensor of the sensor line: every part on (docs/gym.md, "Sensor").
SENSOR = {"sensor.counts_per_rev": 4096, "sensor.angle_noise": 1e-4,
          "sensor.rate_noise": 0.01, "sensor.velocity": "difference"}  # fmt: skip


def rate(step, n_envs: int, seconds: float, max_steps: int) -> tuple[float, int]:
    """Environment steps per second of ``step()`` (called until ``seconds`` have passed)."""
    step()  # warm
    k, t0 = 0, time.perf_counter()
    while k < max_steps:
        step()
        k += 1
        if time.perf_counter() - t0 > seconds:
            break
    return n_envs * k / (time.perf_counter() - t0), k


def armlab_vector(n: int, seconds: float, physics_steps: int, scenario=SCENARIO,
                  **kw) -> tuple[float, int]:  # fmt: skip
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        scenario=scenario, physics_steps=physics_steps, **kw)  # fmt: skip
    envs.reset(seed=0)
    a = np.random.default_rng(0).uniform(-0.2, 0.2, (n, 2)).astype(np.float32)
    return rate(lambda: envs.step(a), n, seconds, 100_000)


#: Every part of the unmodelled dynamics at once (docs/gym.md, "Actuator, delays,
#: Stribeck friction"), with the sensor of :data:`SENSOR`.
UNMODELLED = {
    **SENSOR, "actuator.model": "second_order", "actuator.rate_limit": 3000.0,
    "delay.command_periods": 2, "delay.measurement_periods": 1, "plant.fc1": 0.2,
    "plant.fc2": 0.1, "plant.fs1": 0.5, "plant.fs2": 0.3, "plant.coulomb_eps": 0.01,
}  # fmt: skip


def rates_against_plain(
    overrides: dict, n: int, seconds: float, physics_steps: int, rounds: int = 3, **kw
) -> tuple[float, float]:
    """Best env steps/s of the plain scenario and of it with ``overrides`` (:data:`SENSOR`,
    :data:`UNMODELLED`) and the environment arguments ``kw`` (``precision="float32"``)
    over ``rounds`` alternate timings (the best of each: on a shared machine the slow
    ones are other work)."""
    from armlab.scenarios import load_scenario

    changed = load_scenario(SCENARIO).with_overrides(overrides)
    plain, other = 0.0, 0.0
    for _ in range(rounds):
        plain = max(plain, armlab_vector(n, seconds, physics_steps)[0])
        other = max(other, armlab_vector(n, seconds, physics_steps, scenario=changed, **kw)[0])
    return plain, other


def precision_line(n: int, seconds: float, physics_steps: int) -> str:
    """float32 against float64 physics at ``n`` arms, alternate timings."""
    r64, r32 = rates_against_plain({}, n, seconds, physics_steps, precision="float32")
    return (f"precision='float32' (the plain arm's RK4 step in float32), N={n}: "
            f"{r32:,.0f} env steps/s against {r64:,.0f} /s in float64 (best of 3 alternate "
            f"timings each), ratio {r32 / r64:.2f}")  # fmt: skip


def sync_vector(n: int, seconds: float, physics_steps: int) -> tuple[float, int]:
    envs = gym.vector.SyncVectorEnv(
        [lambda: ArmTrackEnv(SCENARIO, physics_steps=physics_steps) for _ in range(n)]
    )
    envs.reset(seed=0)
    a = np.random.default_rng(0).uniform(-0.2, 0.2, (n, 2)).astype(np.float32)
    return rate(lambda: envs.step(a), n, seconds, 100_000)


def overhead_split(n: int, physics_steps: int, reps: int) -> tuple[float, float]:
    """(seconds per call without physics, seconds per RK4 arm-step) at ``n`` arms."""
    envs = armlab.gym.ArmTrackVectorEnv(n, SCENARIO, physics_steps=physics_steps)
    envs.reset(seed=0)
    arms = envs.arms
    none = np.zeros(n, dtype=np.bool_)
    a = np.zeros((n, 2))

    def timed(do_step: bool) -> float:
        arms.call(a, none, do_step)
        t0 = time.perf_counter()
        for _ in range(reps):
            arms.call(a, none, do_step)
        return (time.perf_counter() - t0) / reps

    t_call = timed(False)
    t_step = timed(True)
    return t_call, max(t_step - t_call, 0.0) / (n * physics_steps)


def batch_loop(n: int, physics_steps: int) -> float:
    """RK4 arm-steps per second of armlab's own loop on the same work: ``simulate_batch``
    of ``n`` arms, the thesis SMC sampled once per ``physics_steps`` RK4 steps (the loop
    shared by all laws, which calls the law as the residual environment does), 0.1 s."""
    import os

    from armlab.control import make_controller
    from armlab.sim import Run, SimConfig, simulate_batch
    from armlab.trajectory import THESIS_SLOW

    runs = [Run(controller=make_controller("smc"), reference=THESIS_SLOW)] * n
    cfg = SimConfig(t_final=0.1, dt=1e-4, control_rate=1e4 / physics_steps, transient=0.0)
    saved = os.environ.get("ARMLAB_INLINE")
    os.environ["ARMLAB_INLINE"] = "never"
    try:
        simulate_batch(runs[:8], cfg, warn=False)
        out = simulate_batch(runs, cfg, warn=False)
    finally:
        if saved is None:
            del os.environ["ARMLAB_INLINE"]
        else:
            os.environ["ARMLAB_INLINE"] = saved
    return n * cfg.n_ctrl * cfg.n_sub / out.timings["loop"]


def best_times(fns, reps: int, rounds: int) -> list[float]:
    """Seconds per call of each of ``fns``, best of ``rounds`` alternate timings of
    ``reps`` calls."""
    best = [np.inf] * len(fns)
    for _ in range(rounds):
        for k, fn in enumerate(fns):
            fn()
            t0 = time.perf_counter()
            for _ in range(reps):
                fn()
            best[k] = min(best[k], (time.perf_counter() - t0) / reps)
    return best


def single_action_check(physics_steps: int, reps: int, rounds: int = 3) -> tuple[float, float]:
    """(seconds per action check, per step) of the single environment: the check is all
    that ``ArmTrackEnv.step`` runs on its action before the compiled call."""
    from armlab.gym.checks import as_actions, check_finite

    env = ArmTrackEnv(SCENARIO, physics_steps=physics_steps)
    env.reset(seed=0)
    a = np.array([0.1, -0.1], dtype=np.float32)
    t_check, t_step = best_times(
        (lambda: check_finite("action", as_actions("action", a, (2,))), lambda: env.step(a)),
        reps, rounds,
    )  # fmt: skip
    return t_check, t_step


def action_check(n: int, physics_steps: int, reps: int,
                 rounds: int = 3) -> tuple[float, float, float]:  # fmt: skip
    """(seconds per finite check, per conversion and check, per step) at ``n`` arms, best
    of ``rounds`` alternate timings of ``reps`` calls each.

    The finite check is :func:`armlab.gym.checks.check_finite` alone, the new work of
    ``step``; with the conversion it is everything ``step`` runs on its actions before the
    compiled call (:func:`~armlab.gym.checks.as_actions` too, whose float32 to float64
    copy the step made before the check existed as well), on float32 actions as a policy
    gives them."""
    from armlab.gym.checks import as_actions, check_finite

    envs = armlab.gym.ArmTrackVectorEnv(n, SCENARIO, physics_steps=physics_steps)
    envs.reset(seed=0)
    a = np.random.default_rng(0).uniform(-0.2, 0.2, (n, 2)).astype(np.float32)
    none = np.zeros(n, dtype=np.bool_)

    a64 = a.astype(np.float64)

    def check() -> None:
        check_finite("actions", as_actions("actions", a, (n, 2)), ignored=none)

    fns = (lambda: check_finite("actions", a64, ignored=none), check, lambda: envs.step(a))
    t_fin, t_all, t_step = best_times(fns, reps, rounds)
    return t_fin, t_all, t_step


def reacher(seconds: float) -> str:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return "Reacher-v5: MuJoCo is not installed (pip install 'gymnasium[mujoco]'), not timed"
    out = []
    for n in (1, 64):
        envs = gym.make_vec("Reacher-v5", num_envs=n, vectorization_mode="sync")
        envs.reset(seed=0)
        a = np.zeros((n, 2), dtype=np.float32)
        r, _ = rate(lambda envs=envs, a=a: envs.step(a), n, seconds, 100_000)
        out.append(f"N={n}: {r:,.0f} env steps/s")
    return "Reacher-v5 (MuJoCo, SyncVectorEnv, frame_skip 2): " + "; ".join(out)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 16384])
    p.add_argument("--seconds", type=float, default=1.0, help="timing per measurement (s)")
    p.add_argument("--physics-steps", type=int, default=10)
    p.add_argument("--sync-max", type=int, default=1024,
                   help="largest N for SyncVectorEnv (building N Python environments takes "
                        "about 15 ms each); above it the ratio is against its rate at the "
                        "largest N timed (a Python loop over arms: flat in N)")  # fmt: skip
    p.add_argument(
        "--only-unmodelled",
        action="store_true",
        help="only the line of everything on against plain, at the largest N",
    )
    p.add_argument(
        "--only-precision",
        action="store_true",
        help="only the line of float32 against float64 physics, at the largest N",
    )
    p.add_argument("--only-action-check", action="store_true",
                   help="only the cost of the actions' input check against the step, at the "
                        "largest N")  # fmt: skip
    args = p.parse_args(argv)
    ps = args.physics_steps
    if args.only_action_check:
        n = max(args.sizes)
        t_fin, t_all, t_step = action_check(n, ps, reps=300 if n > 1000 else 3000)
        print(f"N={n}, float32 actions: the whole step (check included) {t_step * 1e3:.3f} ms; "
              f"finite check {t_fin * 1e6:.1f} us (ratio to the step {t_fin / t_step:.4f}, "
              f"{t_fin / n * 1e9:.2f} ns per arm); with the dtype and shape checks and the "
              f"float64 conversion {t_all * 1e6:.1f} us (ratio {t_all / t_step:.4f})")  # fmt: skip
        t_check, t_step = single_action_check(ps, reps=3000)
        print(f"single environment: step {t_step * 1e6:.1f} us, its action's checks and "
              f"conversion {t_check * 1e6:.2f} us (ratio {t_check / t_step:.3f})")  # fmt: skip
        return
    if args.only_precision:
        print(precision_line(max(args.sizes), args.seconds, ps))
        return
    if args.only_unmodelled:
        n = max(args.sizes)
        r_plain, r_ext = rates_against_plain(UNMODELLED, n, args.seconds, ps)
        print(f"N={n}: everything on {r_ext:,.0f} env steps/s, plain {r_plain:,.0f} /s, "
              f"ratio {r_ext / r_plain:.2f}")  # fmt: skip
        return
    print(f"armlab/ArmTrack-v0, scenario {SCENARIO}, {ps} RK4 steps per action, "
          f"numba threads: {numba.get_num_threads()}")  # fmt: skip
    t0 = time.perf_counter()
    ArmTrackEnv(SCENARIO, physics_steps=ps).reset(seed=0)  # compile or load the step
    print(f"first environment (compile or cache load): {time.perf_counter() - t0:.1f} s\n")
    print(f"{'N':>7} | {'armlab vector':>18} | {'SyncVectorEnv':>18} | {'ratio':>7}")
    print("-" * 60)
    last_sync = None
    for n in args.sizes:
        r_vec, _ = armlab_vector(n, args.seconds, ps)
        if n <= args.sync_max:
            last_sync, k = sync_vector(n, args.seconds, ps)
            sync = f"{last_sync:>9,.0f} ({k} st)"
            ratio = f"{r_vec / last_sync:>6.0f}x"
        else:
            sync = f"{'not built':>18}"
            ratio = f"{r_vec / last_sync:>6.0f}x*" if last_sync else ""
        print(f"{n:>7} | {r_vec:>15,.0f}/s | {sync:>18} | {ratio:>7}")
    if any(n > args.sync_max for n in args.sizes):
        print(f"* against SyncVectorEnv at N = {args.sync_max} (not built for larger N)")
    n = max(args.sizes)
    if n >= arms_mod.PARALLEL_MIN_ARMS:
        saved, arms_mod.PARALLEL_MIN_ARMS = arms_mod.PARALLEL_MIN_ARMS, 2**62
        r_one, _ = armlab_vector(n, args.seconds, ps)
        arms_mod.PARALLEL_MIN_ARMS = saved
        print(f"\nN={n} in the calling thread only (no numba threads): {r_one:,.0f} env steps/s")
    r_res, _ = armlab_vector(n, args.seconds, ps, residual="smc")
    print(f"residual smc (law called per arm per action), N={n}: {r_res:,.0f} env steps/s")
    r_plain, r_sens = rates_against_plain(SENSOR, n, args.seconds, ps)
    print(f"sensor (encoder 4096, noise on angle and rate, difference velocity), N={n}: "
          f"{r_sens:,.0f} env steps/s against {r_plain:,.0f} /s without (best of 3 "
          f"alternate timings each), ratio {r_sens / r_plain:.2f}")  # fmt: skip
    r_plain, r_ext = rates_against_plain(UNMODELLED, n, args.seconds, ps)
    print(f"everything on (second-order actuator, rate limit, delays 2 and 1, Stribeck, "
          f"regularised sign, sensor), N={n}: {r_ext:,.0f} env steps/s against "
          f"{r_plain:,.0f} /s plain (best of 3 alternate timings each), ratio "
          f"{r_ext / r_plain:.2f}")  # fmt: skip
    print(precision_line(n, args.seconds, ps))
    r_loop = batch_loop(n, ps)
    print(f"baseline, armlab's loop on the same work (simulate_batch, N={n}, smc each "
          f"{ps} RK4 steps, whole run in one call): {r_loop / ps:,.0f} 'env steps'/s "
          f"({r_loop / 1e6:.1f} M RK4 arm-steps/s); residual env / loop = "
          f"{r_res * ps / r_loop:.2f}")  # fmt: skip
    t_call, t_rk4 = overhead_split(n, ps, reps=20 if n > 1000 else 200)
    print(f"what bounds the compiled step at N={n}: a call without physics takes "
          f"{t_call * 1e3:.3f} ms ({t_call / n * 1e9:.1f} ns per arm: outputs, reset "
          f"bookkeeping, dispatch); the physics {t_rk4 * 1e9:.1f} ns per RK4 arm-step "
          f"({1 / t_rk4 / 1e6:.0f} M RK4 arm-steps/s, {1 / (t_rk4 * ps) / 1e6:.1f} M env "
          f"steps/s from the physics alone)")  # fmt: skip
    t1, _ = overhead_split(1, ps, reps=2000)
    print(f"per-call overhead at N=1: {t1 * 1e6:.1f} us")
    print(reacher(args.seconds))


if __name__ == "__main__":
    main()
