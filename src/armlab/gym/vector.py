"""The vector environments: N arms stepped in one compiled call, next-step autoreset.

``gymnasium.make_vec("armlab/ArmTrack-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` builds :class:`ArmTrackVectorEnv`.  One
:meth:`~ArmVectorEnv.step` is one call of :func:`armlab.gym.kernel.step_arms` for all N
arms (blocks of 64 arms on numba threads); Python touches single arms only when their
episode starts (to draw its seed from the arm's generator).

Autoreset follows Gymnasium's next-step mode (``AutoresetMode.NEXT_STEP``): the step after
an arm's episode terminated or was truncated resets that arm, ignores its action and
returns its first observation with reward 0 and both flags False.  Arm ``i`` of an
environment reset with ``seed = s`` draws what a single environment reset with
``seed = s + i`` draws, so its transitions equal that single environment's.
"""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from armlab.errors import ParameterError
from armlab.gym import kernel as K
from armlab.gym.arms import Arms, Rewards
from armlab.gym.checks import (
    as_actions,
    check_finite,
    check_options,
    check_render_mode,
    check_seed,
)  # fmt: skip
from armlab.gym.envs import (
    _OBS_REACH,
    _OBS_TRACK,
    REACH_SCENARIO,
    RENDER_FPS,
    TRACK_SCENARIO,
    action_space,
    observation_space,
)  # fmt: skip


class ArmVectorEnv(VectorEnv):
    """N arms of one scenario (base of the two vector environments).

    Parameters
    ----------
    num_envs : int
        Number of arms.
    scenario, physics_steps, residual, tau_max, rewards, max_episode_steps, precision, render_mode
        As :class:`armlab.gym.ArmTrackEnv`.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array"], "render_fps": RENDER_FPS,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }  # fmt: skip
    TASK: ClassVar[int] = K.TRACK
    DEFAULT: ClassVar[Any] = TRACK_SCENARIO
    OBS_NAMES: ClassVar[tuple[str, ...]] = _OBS_TRACK

    def __init__(self, num_envs: int = 1, scenario: Any = None, *,
                 physics_steps: int | None = 10, residual: Any = None, tau_max: Any = None,
                 rewards: Rewards | None = None, max_episode_steps: int | None = None,
                 precision: str = "float64", render_mode: str | None = None) -> None:  # fmt: skip
        check_render_mode(render_mode, self.metadata["render_modes"])
        self._arms = Arms(num_envs, self.TASK, scenario=scenario, default_scenario=self.DEFAULT,
                          physics_steps=physics_steps, residual=residual, tau_max=tau_max,
                          rewards=rewards or Rewards(), max_episode_steps=max_episode_steps,
                          precision=precision)  # fmt: skip
        self.num_envs = self._arms.n
        self.render_mode = render_mode
        self.single_observation_space = observation_space()
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._started = False

    @property
    def arms(self) -> Arms:
        """The arms (their state, torque, disturbance and time: :class:`Arms` methods)."""
        return self._arms

    @property
    def episode_steps(self) -> int:
        """Actions per episode (then it is truncated)."""
        return self._arms.n_ctrl

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:  # fmt: skip
        """Reset every arm, or those of ``options["reset_mask"]``.

        ``seed``: None, an int ``s`` (arm ``i`` gets ``s + i``) or one seed per arm.
        ``options["scenario"]`` loads another scenario for all arms (no ``reset_mask``).
        """
        n = self.num_envs
        opts = check_options(options, ("scenario", "reset_mask"))
        mask = opts.get("reset_mask")
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
            raise ParameterError(
                f"`options['reset_mask']` must be a numpy bool array of shape ({n},), got {mask!r}"
            )
        if "scenario" in opts:
            if not mask.all():
                raise ParameterError("`options['scenario']` resets every arm: drop `reset_mask`")
            self._arms.set_scenario(opts["scenario"])
        if isinstance(seed, list | tuple) and len(seed) == n:
            seeds: list[int | None] = [check_seed(f"seed[{i}]", s) for i, s in enumerate(seed)]
        elif seed is None or (isinstance(seed, Integral) and not isinstance(seed, bool | np.bool_)):
            first = check_seed("seed", seed)
            seeds = [None] * n if first is None else [first + i for i in range(n)]
            if first is not None:
                super().reset(seed=first)
        else:
            raise ParameterError(
                f"`seed` must be None, an integer >= 0 or a list of {n} seeds (None or "
                f"integers >= 0), got {seed!r}"
            )
        self._arms.seed_arms(seeds, mask)
        self._arms.new_episodes(mask)
        obs, _, _, _ = self._arms.call(None, mask, do_step=False)
        self._autoreset[mask] = False
        self._started = True
        return obs, {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """One action period for every arm (next-step autoreset of the arms that ended).

        ``actions``: (N, 2) finite numbers, each clipped to [-1, 1]; a non-finite entry
        (nan, inf) of an arm whose action is used raises
        :class:`~armlab.errors.ParameterError` naming the arms (those reset by this step
        ignore their action and are not checked).
        """
        if not self._started:
            raise ParameterError("call reset() before step()")
        a = as_actions("actions", actions, (self.num_envs, 2))
        reset = self._autoreset
        check_finite("actions", a, ignored=reset)
        if reset.any():
            self._arms.new_episodes(reset)
        obs, rew, term, trunc = self._arms.call(a, reset, do_step=True)
        self._autoreset = term | trunc
        return obs, rew, term, trunc, {}

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB array per arm (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        from armlab.gym.render import draw_arm

        a = self._arms
        q = a.state()[:, :2]
        if self.TASK == K.TRACK:
            ref = a.reference()
            return tuple(draw_arm(q[i], a.plant.l1, a.plant.l2, ghost=ref[i])
                         for i in range(self.num_envs))  # fmt: skip
        tgt = a.targets()
        return tuple(draw_arm(q[i], a.plant.l1, a.plant.l2, target=tgt[i])
                     for i in range(self.num_envs))  # fmt: skip


class ArmTrackVectorEnv(ArmVectorEnv):
    """Vector form of ``armlab/ArmTrack-v0``."""


class ArmReachVectorEnv(ArmVectorEnv):
    """Vector form of ``armlab/ArmReach-v0``."""

    TASK = K.REACH
    DEFAULT = REACH_SCENARIO
    OBS_NAMES = _OBS_REACH
