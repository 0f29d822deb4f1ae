"""A loaded policy behind the controller interface and SB3's ``predict``, and the check that it
fits the plant it is asked to play.

:class:`LoadedPolicy` holds the agents :mod:`~sb3_wsis.hierarchical.saved_policy.loading` read:
:meth:`LoadedPolicy.team` gives the evaluation runner its controllers (residual ones when an
agent was trained as one), :meth:`LoadedPolicy.predict` and :meth:`LoadedPolicy.make_env` let
SB3's ``evaluate_policy`` play it. :func:`check_compatible` refuses a config whose plant the
policy's observations and actions do not describe.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_wsis.controllers.base import LEVELS, BaseController, Level, Team
from sb3_wsis.controllers.learned import PolicyController, expected_shapes
from sb3_wsis.controllers.residual import ResidualController, ResidualSpec
from sb3_wsis.envs.joint import WSISJointEnv
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.errors import ConfigError, PolicyError
from sb3_wsis.hierarchical.saved_policy.manifest import residual_spec_of
from sb3_wsis.policies.centralised import LOCAL_KEY
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.spaces import ActionScaling, ObservationScales


@dataclass
class LoadedPolicy:
    """A loaded policy: its agents, manifest and the config it was trained on.

    :param kind: ``bilevel`` or ``joint``.
    :param agents: predictor per role (an SB3 model, or an SB3 policy when loaded from weights).
    :param manifest: the manifest (``None`` for a bare SB3 zip).
    :param source: the file or folder it came from.
    :param normalization: the ``vecnormalize.pkl`` its agent's observations go through
        (:mod:`sb3_wsis.hierarchical.normalization`), if any.
    """

    kind: str
    agents: dict[str, Any]
    manifest: dict[str, Any] | None
    source: Path
    config: WSISConfig | None = field(default=None)
    normalization: Path | None = field(default=None)

    def __post_init__(self) -> None:
        if self.config is None and self.manifest is not None:
            try:
                self.config = WSISConfig.from_dict(self.manifest["config"])
            except (ConfigError, KeyError, TypeError) as exc:
                raise PolicyError(
                    f"policy '{self.source}': its manifest's config is invalid ({exc})"
                ) from None

    @property
    def name(self) -> str:
        """Label of the policy in reports."""
        algo = (self.manifest or {}).get("algo", self.kind)
        return f"{algo} ({self.source.name})"

    def controller(self, role: str) -> BaseController:
        """The agent of ``role`` as a controller (a residual one if it was trained as one)."""
        # The loaders admit only the kind's roles (levels); the second test tells mypy so.
        if role not in self.agents or role not in LEVELS:
            raise PolicyError(f"policy '{self.source}' has no {role} agent (it has {sorted(self.agents)})")
        name = f"{self.name} {role}"
        spec = self.residual_spec(role)
        if spec.active:
            return ResidualController(self.agents[role], role, spec, name=name)
        return PolicyController(self.agents[role], role, name=name)

    def residual_spec(self, role: str) -> ResidualSpec:
        """The residual composition of ``role``'s agent (inactive without a manifest)."""
        entry = (self.manifest or {}).get("agents", {}).get(role, {})
        return residual_spec_of(entry, role, self.source)

    def team(self, name: str | None = None) -> Team:
        """Controllers for the evaluation runner."""
        extra = {
            "policy": str(self.source),
            "config": self.config,
            "manifest": self.manifest,
            "normalization": self.normalization,
        }
        label = name or self.name
        if self.kind == "joint":
            return Team(joint=self.controller("joint"), name=label, extra=extra)
        upper = self.controller("upper") if "upper" in self.agents else None
        lower = self.controller("lower") if "lower" in self.agents else None
        return Team(upper=upper, lower=lower, name=label, extra=extra)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict`` for ``evaluate_policy`` on :meth:`make_env`.

        A bi-level policy answers for the battery agent on the lower environment's observation;
        its upper agent sits inside that environment as the upper controller (exactly as in the
        runner). The actors are deterministic, so ``state`` passes through unchanged.
        """
        role = "joint" if self.kind == "joint" else "lower"
        if self.residual_spec(role).active:
            raise PolicyError(
                f"policy '{self.source}': its {role} agent is a residual policy with memory "
                "(sb3_wsis.controllers.residual); play it with wsis eval or LoadedPolicy.team()"
            )
        model = self.agents[role]
        obs: Any = observation
        if isinstance(getattr(model, "observation_space", None), spaces.Dict):
            obs = {LOCAL_KEY: observation}
        action, _ = model.predict(obs, deterministic=deterministic)
        return action, state

    def make_env(self, days: str = "validation", config: WSISConfig | None = None) -> gym.Env:
        """An environment that :meth:`predict` plays with SB3's ``evaluate_policy``.

        :param days: the days to play (see :class:`~sb3_wsis.envs.days.DaySource`).
        :param config: the plant (default: the one the policy was trained on).
        """
        from stable_baselines3.common.monitor import Monitor

        cfg = config or self.config
        if cfg is None:
            raise PolicyError(f"policy '{self.source}' has no manifest: give the config to play it on")
        check_compatible(self, cfg)
        if self.kind == "joint":
            return Monitor(WSISJointEnv(cfg, days=days))
        upper = self.controller("upper") if "upper" in self.agents else None
        return Monitor(WSISLowerEnv(cfg, days=days, upper=upper))


#: The levels whose action size is the farm's turbine count (plus one for the joint battery).
_SIZED_BY_FARM: tuple[Level, ...] = ("upper", "joint")


def check_compatible(policy: LoadedPolicy, config: WSISConfig) -> None:
    """Raise :class:`PolicyError` unless ``config``'s plant speaks the policy's language.

    The turbine count, the observation scales, the action scalings and ``f`` must match the
    training config (the physics and economics may differ: that is a robustness study).
    """
    trained = policy.config
    if trained is None:
        for role, model in policy.agents.items():
            space = getattr(model, "action_space", None)
            if space is not None and role in _SIZED_BY_FARM:
                want = expected_shapes(role, config.n_turbines)[1]
                if int(np.prod(space.shape)) != want:
                    raise PolicyError(
                        f"policy '{policy.source}': its {role} agent has {int(np.prod(space.shape))} "
                        f"actions, this plant needs {want} ({config.n_turbines} turbines)"
                    )
        return
    checks = {
        "number of turbines": (trained.n_turbines, config.n_turbines),
        "observation scales": (ObservationScales.from_config(trained), ObservationScales.from_config(config)),
        "action scaling": (ActionScaling.from_config(trained), ActionScaling.from_config(config)),
        "upper decision period f": (trained.episode.f, config.episode.f),
    }
    for what, (was, now) in checks.items():
        if was != now:
            raise PolicyError(
                f"policy '{policy.source}' does not fit this config: {what} was {was} in training, "
                f"is {now} now"
            )


__all__ = ["LoadedPolicy", "check_compatible"]
