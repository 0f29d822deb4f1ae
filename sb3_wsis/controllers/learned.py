"""Learned policies behind the controller interface.

:class:`PolicyController` wraps anything with SB3's ``predict(obs, deterministic=True)`` (an SB3
model, an SB3 policy loaded from weights only, a saved two-agent policy) as a
:class:`~sb3_wsis.controllers.base.BaseController` of one level, so the evaluation runner plays
learned policies exactly as it plays the baselines. A model trained with a centralised critic
(Dict observation ``{"local", "global"}``) acts on its ``local`` part alone: that is the
decentralised execution of MA-DDPG, and the actor never reads ``global``.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sb3_wsis.controllers.base import LEVELS, BaseController, EpisodeContext, Level
from sb3_wsis.errors import PolicyError
from sb3_wsis.policies.centralised import LOCAL_KEY


class Predictor(Protocol):
    """What :class:`PolicyController` needs: SB3's ``predict``."""

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> tuple[np.ndarray, Any]: ...


def expected_shapes(level: Level, n_turbines: int) -> tuple[int, int]:
    """Observation and action sizes of a level (see :mod:`sb3_wsis.controllers.base`).

    :param level: the level.
    :param n_turbines: number of turbines of the farm.
    :return: ``(observation size, action size)``.
    """
    return {"upper": (3, n_turbines), "lower": (6, 1), "joint": (6, n_turbines + 1)}[level]


class PolicyController(BaseController):
    """A learned policy acting for one level, deterministically.

    :param model: an object with ``predict(obs, deterministic=True)`` and, ideally,
        ``observation_space``/``action_space`` (checked against the plant at each reset).
    :param level: the level it acts for: ``upper``, ``lower`` or ``joint``.
    :param name: label in reports.
    """

    def __init__(self, model: Predictor, level: Level, name: str = "learned") -> None:
        super().__init__()
        if level not in LEVELS:
            raise PolicyError(f"policy level: must be one of {list(LEVELS)}, got {level!r}")
        self.model = model
        # Per instance, as runner.TimedController does: one adapter class serves every level.
        self.level = level
        self.name = name
        space = getattr(model, "observation_space", None)
        if isinstance(space, spaces.Dict) and LOCAL_KEY not in space.spaces:
            keys = list(space.spaces)
            raise PolicyError(
                f"a {level} policy with a Dict observation needs a '{LOCAL_KEY}' key, got {keys}"
            )

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        obs_size, action_size = expected_shapes(self.level, context.config.n_turbines)
        space = getattr(self.model, "observation_space", None)
        local = space.spaces[LOCAL_KEY] if isinstance(space, spaces.Dict) else space
        action_space = getattr(self.model, "action_space", None)
        got_obs = None if local is None or local.shape is None else int(np.prod(local.shape))
        got_act = None if action_space is None else int(np.prod(action_space.shape))
        if (got_obs is not None and got_obs != obs_size) or (got_act is not None and got_act != action_size):
            raise PolicyError(
                f"the {self.level} policy '{self.name}' expects observations of size {got_obs} and "
                f"actions of size {got_act}, but this plant's {self.level} level has {obs_size} and "
                f"{action_size} ({context.config.n_turbines} turbines)"
            )

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return predict_local(self.model, obs)


def predict_local(model: Predictor, obs: NDArray[np.float32]) -> NDArray[np.float32]:
    """The deterministic action of ``model`` for its own (local) observation ``obs``.

    A model trained with a centralised critic has a Dict observation; its actor reads only the
    ``local`` part, so ``obs`` is given under that key (decentralised execution).
    """
    dict_obs = isinstance(getattr(model, "observation_space", None), spaces.Dict)
    x: Any = {LOCAL_KEY: obs} if dict_obs else obs
    action, _ = model.predict(x, deterministic=True)
    return np.asarray(action, dtype=np.float32).reshape(-1)


def policy_controller(model: Predictor, level: Level, name: str = "learned") -> PolicyController:
    """Wrap a learned policy as a controller of ``level`` (see :class:`PolicyController`).

    :param model: an SB3 model or policy, or any object with ``predict``.
    :param level: ``upper``, ``lower`` or ``joint``.
    :param name: label in reports.
    """
    return PolicyController(model, level, name)


__all__ = ["PolicyController", "Predictor", "expected_shapes", "policy_controller", "predict_local"]
