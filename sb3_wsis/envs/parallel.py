"""The bi-level problem as a PettingZoo ``ParallelEnv``: agents ``farm`` and ``battery``.

One step is one minute, as in ``sb3_wsis/WSISLower-v0``, and both agents act in every step:

- ``battery``: observation ``[U, phi, Pr, P_G(t-1), P_W(t), soc]`` (normalised, seed section
  3.2.2), action the battery power in ``[-1, 1]``, reward Eqs. (28)-(29) of the minute;
- ``farm``: observation ``[U, phi, Pr]`` of the minute (section 3.2.1), action the ``n``
  inductions in ``[-1, 1]``, reward the minute's share of Eqs. (26)-(27) (summed over a block
  it is Eq. 26). The farm's action counts only in the step before a block starts
  (``infos["farm"]["acts"]`` says when); in the other ``f - 1`` steps it is a no-op.

Why the farm commits a block one minute ahead: in the seed's timeline (and in
``WSISLowerEnv`` and the project's trainer) the farm decides on minute ``t``'s wind and the
battery then sees minute ``t``'s power under the new inductions, which a simultaneous step
cannot express. Here the farm decides on the last minute it has seen (``t - 1``) for the block
starting at ``t``, as a controller with one minute of actuation latency would; the first block
of an episode runs at the greedy inductions the plant had before it. Episodes end by truncation
at the day's end (``terminated`` is always False), for both agents at once.

``render()`` (``render_mode="rgb_array"``) draws the farm's inductions, the battery's state of
charge and the grid power against its allowed band, as every WSIS environment's ``render()``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from pettingzoo import AECEnv, ParallelEnv

from sb3_wsis.controllers.base import EpisodeContext, GreedyUpper
from sb3_wsis.data.wind_day import WindDay
from sb3_wsis.envs.base import ConfigLike, minute_record
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.errors import ActionError
from sb3_wsis.registration import LEARNING_DEFAULTS
from sb3_wsis.system.plant import MinuteRecord
from sb3_wsis.system.spaces import UPPER_OBS

FARM, BATTERY = "farm", "battery"


class _FarmCommand(GreedyUpper):
    """The upper controller inside the battery environment: plays the farm agent's last
    committed action, or the greedy inductions before its first one."""

    name: str = "farm agent (PettingZoo)"

    def __init__(self) -> None:
        super().__init__()
        self.pending: NDArray[np.float32] | None = None

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self.pending = None

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        if self.pending is None:
            return super().act(obs)
        action, self.pending = self.pending, None
        return action


#: An agent's action; PettingZoo's AEC form steps an agent that is done with ``None``.
Action = NDArray[np.float32] | None


class WSISParallelEnv(ParallelEnv[str, NDArray[np.float32], Action]):
    """PettingZoo view of the bi-level problem (module docstring).

    :param config: config, preset name, YAML path or mapping (default: the realistic preset).
    :param days: the days to play (:class:`~sb3_wsis.envs.days.DaySource`).
    :param config_overrides: dotted keys applied to the config.
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param learning_defaults: as :class:`~sb3_wsis.envs.base.WSISEnv`'s.
    """

    # Not a ClassVar: PettingZoo declares ``metadata`` an instance attribute.
    metadata: dict[str, Any] = {  # noqa: RUF012
        "name": "wsis_parallel_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: ConfigLike = None,
        days: str | Sequence[WindDay] = "train",
        config_overrides: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        learning_defaults: Mapping[str, Any] | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode: one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self._farm = _FarmCommand()
        self._env = WSISLowerEnv(
            config,
            days,
            upper=self._farm,
            config_overrides=config_overrides,
            learning_defaults=learning_defaults,
            render_mode=render_mode,
        )
        self.config = self._env.config
        self.possible_agents = [FARM, BATTERY]
        self.agents: list[str] = []
        self._spaces = {
            FARM: (self._env._obs_space(len(UPPER_OBS)), self._env._box(self.config.n_turbines, 1.0)),
            BATTERY: (self._env.observation_space, self._env.action_space),
        }

    def observation_space(self, agent: str) -> gym.spaces.Box[np.float32]:
        """The agent's observation space (the same object at every call, as PettingZoo asks)."""
        return self._spaces[agent][0]

    def action_space(self, agent: str) -> gym.spaces.Box[np.float32]:
        """The agent's action space."""
        return self._spaces[agent][1]

    def _acts_next(self) -> bool:
        """Whether the farm's action in the next step commits the block that starts after it."""
        return (self._env.plant.t + 1) % self.config.episode.f == 0

    def _observations(
        self, battery: NDArray[np.float32], final: MinuteRecord | None = None
    ) -> dict[str, NDArray[np.float32]]:
        if final is None:
            return {FARM: self._env.upper_observation(), BATTERY: battery}
        # After the day's last minute there is no next wind: the last minute's, as the battery's.
        farm = self._env.scales.upper(final["wind_speed"], final["wind_direction"], final["price"])
        return {FARM: farm, BATTERY: battery}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, dict[str, Any]]]:
        """Start an episode (``options`` as :meth:`WSISEnv.reset`: ``day``, ``start``)."""
        battery, info = self._env.reset(seed=seed, options=options)
        self.agents = self.possible_agents[:]
        infos = {FARM: {**info, "acts": self._acts_next()}, BATTERY: dict(info)}
        return self._observations(battery), infos

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, NDArray[np.float32]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Simulate one minute.

        :param actions: the battery's action; the farm's (needed when ``infos["farm"]["acts"]``
            was True, ignored otherwise).
        :raise ActionError: a missing, non-finite or wrongly shaped action (nothing simulated).
        """
        if not self.agents:
            raise ActionError("the episode is over: call reset()")
        if BATTERY not in actions:
            raise ActionError(f"actions: the battery acts every minute; got keys {sorted(actions)}")
        if self._acts_next():
            if FARM not in actions:
                raise ActionError("actions: the farm's block starts next minute; give its inductions")
            farm = np.asarray(actions[FARM], dtype=np.float32).reshape(-1)
            if farm.shape != (self.config.n_turbines,) or not np.all(np.isfinite(farm)):
                n = self.config.n_turbines
                raise ActionError(f"actions['farm']: {n} finite numbers in [-1, 1], got {actions[FARM]!r}")
            self._farm.pending = farm
        battery, battery_reward, terminated, truncated, info = self._env.step(actions[BATTERY])
        record = minute_record(info)
        rewards = {FARM: self._env.upper_reward(record), BATTERY: float(battery_reward)}
        observations = self._observations(battery, record if truncated else None)
        terminations = dict.fromkeys(self.agents, bool(terminated))
        truncations = dict.fromkeys(self.agents, bool(truncated))
        infos = {FARM: {**record, "acts": self._acts_next()}, BATTERY: dict(record)}
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self) -> NDArray[np.uint8] | None:
        """The current minute as an RGB array (``render_mode="rgb_array"``), else ``None``."""
        return self._env.render()

    def close(self) -> None:
        """Release the environment."""
        self._env.close()

    def state(self) -> NDArray[np.float32]:
        """The global state: the battery's observation (it contains the farm's)."""
        return self._env.lower_observation()


def parallel_env(**kwargs: Any) -> WSISParallelEnv:
    """PettingZoo's constructor name for the parallel environment (arguments of
    :class:`WSISParallelEnv`), with the registered ids' reward settings that learn
    (:data:`sb3_wsis.registration.LEARNING_DEFAULTS`) for a preset name or no config."""
    kwargs.setdefault("learning_defaults", LEARNING_DEFAULTS["sb3_wsis/WSISLower-v0"])
    return WSISParallelEnv(**kwargs)


def env(**kwargs: Any) -> AECEnv[str, NDArray[np.float32], Action]:
    """The AEC form (PettingZoo's ``env()``), through ``parallel_to_aec``."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(**kwargs))


__all__ = ["BATTERY", "FARM", "WSISParallelEnv", "env", "parallel_env"]
