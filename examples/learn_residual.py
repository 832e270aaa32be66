"""Learn a residual correction on top of the thesis SMC with the cross-entropy method.

The policy is linear: ``a = clip(Theta f(obs), -1, 1)``, the action of
``armlab/ArmTrack-v0`` in residual mode (``residual="smc"``: the thesis controller of
table 6.2 plus ``tau_max a``), ``f`` the 12 observation entries scaled to order one and a
constant.  The cross-entropy method (Rubinstein & Kroese, *The Cross-Entropy Method*,
2004; a Gaussian over ``Theta``, refitted to the best fifth of each population) needs only
NumPy; every population member is a group of arms of one vector environment
(``make_vec(..., vectorization_mode="vector_entry_point")``), so one iteration is one
episode of one compiled vector environment.

Training runs under disturbance set 2 (``thesis_dist2``: d1 = 10 sin t, d2 = -10 sin 2t
N m) plus a random part (uniform in (-2, 2) N m, held 0.5 s, a new seed per episode), so
that the policy cannot memorise one disturbance.  Printed before / after, RMS tracking
error after the transient (the thesis metric ``rms_error_after``) of the SMC alone and with
the learned residual on

* ``thesis_dist2`` itself (its disturbance is deterministic), and
* held-out seeds of the randomised set (seeds never used in training).

The learning curve goes to ``<out>/learning_curve.png``.

    python examples/learn_residual.py [--iterations 30] [--population 32]
        [--envs-per-member 4] [--t-final 10] [--out results/learn_residual]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import armlab.gym  # noqa: F401  (registers the ids)
from armlab.errors import ArmlabError
from armlab.scenarios import load_scenario

#: Scale of each observation entry (``ArmTrackEnv.OBS_NAMES``): cos, sin, rad/s, rad,
#: rad/s, rad (the error, ~0.01 rad under SMC).
OBS_SCALE = np.array([1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0.01, 0.01])
TAU_MAX = 20.0  # N m per unit action
#: RK4 steps of the scenario's dt per action (the environments' default).
PHYSICS_STEPS = 10


def elite_size(population: int) -> int:
    """Members kept per iteration: the best fifth, at least 2."""
    return max(2, population // 5)


class Parser(argparse.ArgumentParser):
    """argparse with one line on bad input: ``learn_residual.py: error: ...``, exit 2."""

    def error(self, message: str):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def at_least(low: int):
    """argparse ``type=``: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {v}")
        return v

    return parse


def positive_seconds(text: str) -> float:
    """argparse ``type=``: a finite number of seconds > 0."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}")
    return v


def check_args(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """What the ``type=`` functions cannot see alone, before any work: the elite must be
    smaller than the population, the episode a whole number of actions and the largest
    environment within the memory budget, ``--out`` a folder (made here)."""
    if elite_size(args.population) >= args.population:
        p.error(f"argument --population: must be >= 3 so that the elite (the best fifth, at "
                f"least 2) is smaller than the population, got {args.population}")  # fmt: skip
    try:
        # the environment without its controller: checks the time settings, compiles nothing
        armlab.gym.ArmTrackVectorEnv(1, scenario(args.t_final, random_part=True),
                                     physics_steps=PHYSICS_STEPS, tau_max=TAU_MAX)  # fmt: skip
    except ArmlabError as exc:
        p.error(f"argument --t-final: {args.t_final:g} s: {exc}")
    n_train, n_eval = args.population * args.envs_per_member, 2 * args.eval_seeds
    try:  # the largest vector environment's workspace (a few hundred kB at the defaults)
        armlab.gym.arms.check_workspace(max(n_train, n_eval))
    except ArmlabError as exc:
        which = ("--population x --envs-per-member" if n_train >= n_eval
                 else "--eval-seeds (2 arms each)")  # fmt: skip
        p.error(f"argument {which}: {exc}")
    if args.out.exists() and not args.out.is_dir():
        p.error(f"argument --out: {str(args.out)!r} exists and is not a folder")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        p.error(f"argument --out: cannot make folder {str(args.out)!r}: {exc.strerror}")


def scenario(t_final: float, random_part: bool):
    """thesis_dist2 over ``t_final`` s (transient: the first half), optionally with the
    random held part added to each joint."""
    over = {"sim.t_final": t_final, "sim.transient": t_final / 2}
    if random_part:
        noise = {"kind": "uniform", "low": -2.0, "high": 2.0, "hold": 0.5}
        over["disturbance.d1"] = {"kind": "sum", "terms": ["10*sin(t)", noise]}
        over["disturbance.d2"] = {"kind": "sum", "terms": ["-10*sin(2*t)", noise]}
    return load_scenario("thesis_dist2").with_overrides(over)


def features(obs: np.ndarray) -> np.ndarray:
    """(n, 13): the scaled observation and a constant."""
    return np.concatenate([obs / OBS_SCALE, np.ones((obs.shape[0], 1))], axis=1)


def rollout(envs, thetas: np.ndarray, group: int, seed) -> tuple[np.ndarray, np.ndarray]:
    """One episode of every arm, arm ``i`` run by ``thetas[i // group]`` (m, 2, 13).

    ``seed``: an int (arm ``i`` gets ``seed + i``) or one seed per arm.  Returns the
    return (sum of rewards) and the RMS error (rad, both joints) after the transient,
    per arm.
    """
    obs, _ = envs.reset(seed=seed)
    n, steps = envs.num_envs, envs.episode_steps
    member = np.arange(n) // group
    th = thetas[member]  # (n, 2, 13)
    k_after = int(np.ceil(steps / 2))
    ret = np.zeros(n)
    sum_e2 = np.zeros((n, 2))
    for k in range(steps):
        if k >= k_after:
            sum_e2 += obs[:, 10:12].astype(np.float64) ** 2
        act = np.clip(np.einsum("nij,nj->ni", th, features(obs)), -1.0, 1.0)
        obs, rew, _, trunc, _ = envs.step(act)
        ret += rew
    sum_e2 += obs[:, 10:12].astype(np.float64) ** 2  # the last sample
    assert trunc.all()
    rms = np.sqrt(sum_e2 / (steps + 1 - k_after))
    return ret, rms


def make(n: int, sc):
    return gym.make_vec("armlab/ArmTrack-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        scenario=sc, residual="smc", tau_max=TAU_MAX,
                        physics_steps=PHYSICS_STEPS)  # fmt: skip


def plot_curve(history: list[dict], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    it = np.arange(1, len(history) + 1)
    fig = Figure(figsize=(8, 3.6))
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(it, [h["mean"] for h in history], label="population mean")
    ax1.plot(it, [h["elite"] for h in history], label="elite mean")
    ax1.set_xlabel("iteration")
    ax1.set_ylabel("episode return (reward of docs/gym.md)")
    ax1.set_yscale("symlog")
    ax1.legend()
    ax2.plot(it, [1e3 * h["rms_mean"] for h in history], label="mean of the policy")
    ax2.axhline(1e3 * history[0]["rms_smc"], color="k", ls="--", label="SMC alone")
    ax2.set_xlabel("iteration")
    ax2.set_ylabel("RMS error after transient (mrad)")
    ax2.legend()
    fig.suptitle("Residual linear policy on the thesis SMC, disturbance set 2 (CEM)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> dict:
    p = Parser(prog="learn_residual.py", description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=at_least(1), default=30, help="CEM iterations (>= 1)")
    p.add_argument("--population", type=at_least(1), default=32,
                   help="policies per iteration (>= 3: the elite, its best fifth but at least "
                        "2, must be smaller)")  # fmt: skip
    p.add_argument("--envs-per-member", type=at_least(1), default=4,
                   help="arms (episodes) per policy (>= 1)")  # fmt: skip
    p.add_argument("--t-final", type=positive_seconds, default=10.0,
                   help="episode length (s, > 0, a whole number of 1 ms actions)")  # fmt: skip
    p.add_argument("--eval-seeds", type=at_least(1), default=32,
                   help="held-out seeds of the evaluation (>= 1)")  # fmt: skip
    p.add_argument("--seed", type=at_least(0), default=0, help="seed of the CEM draws (>= 0)")
    p.add_argument("--out", type=Path, default=Path("results/learn_residual"),
                   help="folder of the learning curve (made if missing)")  # fmt: skip
    args = p.parse_args(argv)
    check_args(p, args)
    rng = np.random.default_rng(args.seed)
    pop, group = args.population, args.envs_per_member
    n_elite = elite_size(pop)
    train = make(pop * group, scenario(args.t_final, random_part=True))
    shape = (2, OBS_SCALE.size + 1)
    mean, std = np.zeros(shape), np.full(shape, 0.5)
    smc_only = np.zeros((1, *shape))
    history = []
    t0 = time.perf_counter()
    for it in range(args.iterations):
        thetas = mean + std * rng.standard_normal((pop, *shape))
        thetas[0] = mean  # the current mean, for the curve
        seed = 1_000_000 + it * pop * group  # training seeds: never the evaluation ones
        ret, rms = rollout(train, thetas, group, seed)
        score = ret.reshape(pop, group).mean(axis=1)
        elite = np.argsort(score)[-n_elite:]
        mean = thetas[elite].mean(axis=0)
        std = thetas[elite].std(axis=0) + 0.02 * 0.5 ** (it / 5)  # a little noise, decaying
        if it == 0:
            _, rms_smc = rollout(make(group, scenario(args.t_final, True)), smc_only, group, seed)
        history.append({"mean": score.mean(), "elite": score[elite].mean(),
                        "rms_mean": rms.mean(axis=1).reshape(pop, group)[0].mean(),
                        "rms_smc": rms_smc.mean()})  # fmt: skip
        print(f"iteration {it + 1:3d}: return mean {score.mean():10.1f}, elite "
              f"{score[elite].mean():10.1f}; RMS error of the mean policy "
              f"{1e3 * history[-1]['rms_mean']:.3f} mrad (SMC alone "
              f"{1e3 * rms_smc.mean():.3f}), {time.perf_counter() - t0:.0f} s")  # fmt: skip
    # ---- held-out evaluation ----
    m = args.eval_seeds
    both = np.stack([np.zeros(shape), mean])  # member 0: SMC alone, member 1: learned
    held = make(2 * m, scenario(args.t_final, random_part=True))
    seeds = [7 + k for k in range(m)] * 2  # the same held-out seeds for both
    _, rms_held = rollout(held, both, m, seeds)
    exact = make(2, scenario(args.t_final, random_part=False))
    _, rms_exact = rollout(exact, both, 1, seed=7)
    sc = scenario(args.t_final, random_part=False)
    res = sc.simulate(config=exact.arms.config, warn=False)
    r_sim = res.metrics["rms_error_after"]
    out = {
        "dist2_smc": rms_exact[0], "dist2_learned": rms_exact[1],
        "held_smc": rms_held[:m].mean(axis=0), "held_learned": rms_held[m:].mean(axis=0),
        "simulate_smc": r_sim, "theta": mean, "history": history,
    }  # fmt: skip
    print("\nRMS tracking error after the transient (rad), joint 1, joint 2:")
    print(f"  armlab.simulate, SMC alone, thesis_dist2:  {r_sim[0]:.3e}  {r_sim[1]:.3e}")
    for key, label in (("dist2", "thesis_dist2"), ("held", f"{m} held-out seeds")):
        a, b = out[f"{key}_smc"], out[f"{key}_learned"]
        cut = 100 * (1 - np.linalg.norm(b) / np.linalg.norm(a))
        print(f"  {label:<24} SMC alone {a[0]:.3e} {a[1]:.3e} | SMC + residual "
              f"{b[0]:.3e} {b[1]:.3e} | cut {cut:.0f} % (norm over joints)")  # fmt: skip
        out[f"{key}_cut_percent"] = cut
    png = args.out / "learning_curve.png"
    plot_curve(history, png)
    print(f"learning curve: {png}")
    out["png"] = png
    return out


if __name__ == "__main__":
    main()
