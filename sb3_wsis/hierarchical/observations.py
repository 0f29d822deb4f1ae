"""What each agent's actor and critic see: the centralised Dict observations of MA-DDPG.

Centralised training, decentralised execution (seed section 3.3): each agent's observation is
``{"local": ..., "global": ...}``; the actor reads ``local`` only, the critic both
(:class:`~sb3_wsis.policies.CentralisedCriticPolicy`). The global part is the other agent's
observation and action, as far as the agent's own observation does not already hold them:

- lower (battery) agent: ``local`` is the lower environment's observation
  ``[U, phi, Pr, P_G(t-1), P_W(t), soc]`` (which contains the upper agent's observation
  ``[U, phi, Pr]``); ``global`` is the upper agent's held action, the induction command in its
  [-1, 1] box;
- upper (farm) agent: ``local`` is ``[U, phi, Pr]``; ``global`` is the rest of the lower state at
  the decision minute, *before* the new inductions act (so it does not leak the consequence of
  the action being judged): ``[P_G(t-1), P_W at the held inductions, soc]``, and the lower
  agent's most recent action (the minute before; the idle action at an episode's start).

With ``centralised=False`` each agent sees its ``local`` array alone (a Box), which gives
independent DDPG learners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sb3_wsis.policies.centralised import GLOBAL_KEY, LOCAL_KEY
from sb3_wsis.system.spaces import LOWER_OBS, UPPER_OBS

#: Columns of the lower observation that the upper agent's critic sees in addition.
UPPER_GLOBAL_FROM_LOWER = ("P_G_prev", "P_W", "soc")
_UPPER_GLOBAL_INDEX = [LOWER_OBS.index(k) for k in UPPER_GLOBAL_FROM_LOWER]

Observation = NDArray[np.float32] | dict[str, NDArray[np.float32]]


def induction_names(n_turbines: int) -> tuple[str, ...]:
    """Names of the upper action's components."""
    return tuple(f"alpha_{i}" for i in range(n_turbines))


@dataclass(frozen=True)
class AgentLayout:
    """Observation layout of one agent.

    :param local_names: columns of the actor's observation.
    :param global_names: columns the critic sees in addition (empty when not centralised).
    :param bound: bound of the observation box (the environments' ``power_bound``).
    :param centralised: Dict observation with a ``global`` key, or the local Box alone.
    """

    local_names: tuple[str, ...]
    global_names: tuple[str, ...]
    bound: float
    centralised: bool = True

    @property
    def space(self) -> spaces.Box[np.float32] | spaces.Dict:
        """The agent's observation space."""
        local = spaces.Box(-self.bound, self.bound, shape=(len(self.local_names),), dtype=np.float32)
        if not self.centralised:
            return local
        glob = spaces.Box(-self.bound, self.bound, shape=(len(self.global_names),), dtype=np.float32)
        return spaces.Dict({LOCAL_KEY: local, GLOBAL_KEY: glob})

    def build(self, local: NDArray[np.float32], glob: NDArray[np.float32]) -> Observation:
        """The observation from its parts (``glob`` is dropped when not centralised)."""
        local = np.asarray(local, dtype=np.float32)
        if not self.centralised:
            return local
        return {LOCAL_KEY: local, GLOBAL_KEY: np.asarray(glob, dtype=np.float32)}

    def to_dict(self) -> dict[str, object]:
        """Plain description for a policy's manifest."""
        return {
            "local": list(self.local_names),
            "global": list(self.global_names) if self.centralised else [],
            "centralised": self.centralised,
        }


@dataclass(frozen=True)
class BilevelLayout:
    """Both agents' layouts for a farm of ``n_turbines`` turbines.

    :param n_turbines: number of turbines (the upper action's size).
    :param bound: bound of the observation boxes.
    :param centralised: centralised critics (MA-DDPG) or independent learners.
    :param lower_features: columns a residual battery agent's actor sees after the lower
        environment's (:data:`~sb3_wsis.controllers.residual.LOWER_FEATURES`).
    """

    n_turbines: int
    bound: float
    centralised: bool = True
    lower_features: tuple[str, ...] = ()

    @property
    def lower(self) -> AgentLayout:
        """The battery agent's layout."""
        local = (*LOWER_OBS, *self.lower_features)
        return AgentLayout(local, induction_names(self.n_turbines), self.bound, self.centralised)

    @property
    def upper(self) -> AgentLayout:
        """The farm agent's layout."""
        return AgentLayout(UPPER_OBS, (*UPPER_GLOBAL_FROM_LOWER, "P_B_action"), self.bound, self.centralised)

    def lower_observation(
        self, lower_obs: NDArray[np.float32], upper_action: NDArray[np.float32]
    ) -> Observation:
        """The battery agent's observation.

        :param lower_obs: the lower environment's observation (with the residual features, if any).
        :param upper_action: the upper agent's held action ([-1, 1] box).
        """
        return self.lower.build(lower_obs, upper_action)

    def upper_observation(
        self,
        upper_obs: NDArray[np.float32],
        lower_view: NDArray[np.float32],
        lower_action: NDArray[np.float32],
    ) -> Observation:
        """The farm agent's observation at a decision.

        :param upper_obs: ``[U, phi, Pr]`` of the decision minute.
        :param lower_view: the lower observation at the decision minute, before the new
            inductions are commanded.
        :param lower_action: the battery agent's latest action ([-1, 1] box).
        """
        glob = np.concatenate([np.asarray(lower_view, dtype=np.float32)[_UPPER_GLOBAL_INDEX], lower_action])
        return self.upper.build(upper_obs, glob)


def add_batch_axis(obs: Observation) -> Observation:
    """The observation with a leading axis of one environment (what SB3's buffers expect)."""
    if isinstance(obs, dict):
        return {k: v[None] for k, v in obs.items()}
    return obs[None]
