"""The single environments ``armlab/ArmTrack-v0`` and ``armlab/ArmReach-v0``.

Each is the compiled step of :mod:`armlab.gym.kernel` with one arm (:class:`~armlab.gym.arms.Arms`
with N = 1), so it gives the transitions of one arm of the vector environment
(:mod:`armlab.gym.vector`) by construction.  Observations, rewards and units:
``docs/gym.md``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from armlab.gym import kernel as K
from armlab.gym.arms import Arms, Rewards
from armlab.gym.checks import as_actions, check_finite, check_options, check_render_mode, check_seed

#: Default scenario of ArmTrack: the thesis case of figs. 6.4-6.6 (slow reference, sat).
TRACK_SCENARIO = "thesis_slow_sat"
#: Default scenario of ArmReach: the thesis arm, 2 s episodes, no disturbance.
REACH_SCENARIO = {"name": "reach", "sim": {"t_final": 2.0, "transient": 0.0}}
#: Frames per second of a rendered episode (one frame per action is far more).
RENDER_FPS = 50

_OBS_TRACK = ("cos_q1", "cos_q2", "sin_q1", "sin_q2", "qd1", "qd2", "q_ref1", "q_ref2",
              "qd_ref1", "qd_ref2", "e1", "e2")  # fmt: skip
_OBS_REACH = ("cos_q1", "cos_q2", "sin_q1", "sin_q2", "qd1", "qd2", "target_x", "target_y",
              "tip_x", "tip_y", "dx", "dy")  # fmt: skip


def observation_space() -> spaces.Box:
    """Box of the 12 observation entries: cosines and sines in [-1, 1], the rest free."""
    low = np.full(K.OBS_SIZE, -np.inf, dtype=np.float32)
    high = np.full(K.OBS_SIZE, np.inf, dtype=np.float32)
    low[:4], high[:4] = -1.0, 1.0
    return spaces.Box(low, high, dtype=np.float32)


def action_space() -> spaces.Box:
    """Box of the 2 actions: torque of joint 1, 2 over ``tau_max``, in [-1, 1]."""
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


class _ArmEnv(gym.Env):
    """One arm of a scenario on the compiled step (base of ArmTrack and ArmReach)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}
    TASK: ClassVar[int] = K.TRACK
    DEFAULT: ClassVar[Any] = TRACK_SCENARIO
    OBS_NAMES: ClassVar[tuple[str, ...]] = _OBS_TRACK

    def __init__(self, scenario: Any = None, *, physics_steps: int | None = 10,
                 residual: Any = None, tau_max: Any = None, rewards: Rewards | None = None,
                 max_episode_steps: int | None = None, precision: str = "float64",
                 render_mode: str | None = None) -> None:  # fmt: skip
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self._arms = Arms(1, self.TASK, scenario=scenario, default_scenario=self.DEFAULT,
                          physics_steps=physics_steps, residual=residual, tau_max=tau_max,
                          rewards=rewards or Rewards(), max_episode_steps=max_episode_steps,
                          precision=precision)  # fmt: skip
        self.observation_space = observation_space()
        self.action_space = action_space()
        self._needs_reset = True

    # ---- properties of the loaded scenario ----
    @property
    def arms(self) -> Arms:
        """The one arm (:class:`~armlab.gym.arms.Arms` with N = 1: its state, torque,
        disturbance, time, ArmReach target and set-point), as ``arms`` of the vector
        environment."""
        return self._arms

    @property
    def scenario(self):
        """The :class:`~armlab.scenarios.Scenario` in use."""
        return self._arms.scenario

    @property
    def config(self):
        """Its time settings (:class:`~armlab.sim.SimConfig`; the action period is
        ``config.period``, ``config.n_sub`` RK4 steps of ``config.h`` s)."""
        return self._arms.config

    @property
    def controller(self):
        """The residual-mode controller, or None."""
        return self._arms.controller

    @property
    def episode_steps(self) -> int:
        """Actions per episode (then it is truncated)."""
        return self._arms.n_ctrl

    def _info(self) -> dict[str, Any]:
        return self._arms.info_one()

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:  # fmt: skip
        """Start an episode.

        ``options={"scenario": <name | path | Scenario | dict>}`` loads another scenario
        first.  The episode's disturbance seed (and ArmReach target) is drawn from
        ``self.np_random``, seeded by ``seed``.
        """
        opts = check_options(options, ("scenario",))
        super().reset(seed=check_seed("seed", seed))
        if "scenario" in opts:
            self._arms.set_scenario(opts["scenario"])
        self._arms.rngs[0] = self.np_random
        one = np.ones(1, dtype=np.bool_)
        self._arms.new_episodes(one)
        obs, _, _, _ = self._arms.call(None, one, do_step=False)
        self._needs_reset = False
        return obs[0], self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Apply ``action`` for one action period: 2 finite numbers, each clipped to
        [-1, 1]; a non-finite entry (nan, inf) or another shape raises
        :class:`~armlab.errors.ParameterError`."""
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step() (and after an episode ends)")
        a = as_actions("action", action, (2,))
        check_finite("action", a)
        obs, rew, term, trunc = self._arms.call(a, np.zeros(1, dtype=np.bool_), do_step=True)
        self._needs_reset = bool(term[0] or trunc[0])
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), self._info()

    def render(self) -> np.ndarray | None:
        """The arm as an RGB array (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        from armlab.gym.render import draw_arm

        a = self._arms
        q = a.state()[0, :2]
        if self.TASK == K.TRACK:
            return draw_arm(q, a.plant.l1, a.plant.l2, ghost=a.reference()[0])
        return draw_arm(q, a.plant.l1, a.plant.l2, target=a.targets()[0])


class ArmTrackEnv(_ArmEnv):
    """``armlab/ArmTrack-v0``: track the scenario's joint reference.

    Parameters
    ----------
    scenario : str, Path, Scenario or dict, optional
        Built-in name, TOML path, :class:`~armlab.scenarios.Scenario` or its dict
        (default ``thesis_slow_sat``): plant, disturbance (every kind, seeded per
        episode), reference, initial state, ``dt``, ``t_final`` (the episode), torque
        limit.
    physics_steps : int or None
        RK4 steps of the scenario's ``dt`` per action, an integer >= 1 (default 10: the
        action period is ``10 dt``, 1 ms for the thesis cases); None keeps the scenario's
        control rate.
    residual : None, True, str or Controller
        Residual mode: the action adds to this controller's torque (True: the scenario's
        controller; a name: the scenario's controller if of that type, else that
        controller's defaults).
    tau_max : float or (float, float), optional
        Action scale (N m per unit action): a finite number > 0 or a pair of them (joint
        1, 2); default the scenario's torque limit, else 50 N m.  Without a residual
        controller and without a scenario limit it is also the actuator limit; otherwise
        the scenario's limit clips the total torque.
    rewards : Rewards, optional
        Reward weights (``docs/gym.md``).
    max_episode_steps : int, optional
        Cut the episode shorter than the scenario's ``t_final`` (an integer >= 1).
    precision : "float64" or "float32"
        Arithmetic of the plant's RK4 step.  ``"float64"`` (default): that of
        :func:`armlab.sim.simulate`, bit for bit.  ``"float32"``: about twice as fast per
        RK4 step, the state rounded to float32 at every step (``docs/gym.md``,
        *Precision*); the plain arm only (no actuator, rate limit, rotor inertia,
        Stribeck friction or regularised sign).
    render_mode : None or "rgb_array"

    Bad values raise :class:`~armlab.errors.ParameterError` naming the argument, the
    value and what is allowed (booleans are not numbers); ``docs/gym.md``, *Parameters
    and input checks*.
    """

    OBS_NAMES = _OBS_TRACK


class ArmReachEnv(_ArmEnv):
    """``armlab/ArmReach-v0``: bring the tip to a Cartesian target drawn per episode.

    The target is the tip position of joint angles drawn uniformly (q1 in [-pi, pi],
    q2 in [-0.9 pi, 0.9 pi]) from ``np_random``; in residual mode those angles are the
    controller's set-point (reference ``(q_t, 0, 0)``, its initial state computed from
    it; ``arms.set_points()``), which the observation does not hold.  The scenario's
    reference is not used.  Parameters as :class:`ArmTrackEnv` (default scenario: the
    thesis arm without disturbance, 2 s episodes).
    """

    TASK = K.REACH
    DEFAULT = REACH_SCENARIO
    OBS_NAMES = _OBS_REACH
