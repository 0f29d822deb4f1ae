"""Exploration noise drawn from the agent's own generator.

SB3's noise classes draw from NumPy's global generator, which the two agents, the replay
buffers' sampling and SB3's seeding all share. These classes own a
:class:`numpy.random.Generator` seeded explicitly, so each agent's exploration is reproducible
on its own and its state travels with the saved model (SB3 pickles ``action_noise``), which is
what lets a resumed run continue the same noise sequence.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.noise import ActionNoise

from sb3_wsis.errors import ConfigError

#: What seeds a generator: an integer, a sequence of integers (independent streams), or None.
Seed = int | Sequence[int] | None
#: Noise names accepted in configs (rl-zoo spells Ornstein-Uhlenbeck this way).
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")


class GaussianNoise(ActionNoise):
    """Independent Gaussian noise ``N(0, sigma^2)`` per action component.

    :param sigma: standard deviation, in units of the [-1, 1] action.
    :param size: action dimension.
    :param seed: seed of the generator.
    """

    def __init__(self, sigma: float, size: int, seed: Seed = None) -> None:
        super().__init__()
        self.sigma = float(sigma)
        self.size = int(size)
        self.rng = np.random.default_rng(seed)

    def __call__(self) -> NDArray[np.float32]:
        return self.rng.normal(0.0, self.sigma, self.size).astype(np.float32)

    def __repr__(self) -> str:
        return f"GaussianNoise(sigma={self.sigma}, size={self.size})"


class OrnsteinUhlenbeckNoise(ActionNoise):
    """Ornstein-Uhlenbeck noise (the original DDPG's), same constants as SB3's.

    :param sigma: scale, in units of the [-1, 1] action.
    :param size: action dimension.
    :param seed: seed of the generator.
    :param theta: rate of mean reversion.
    :param dt: time step of the process.
    """

    def __init__(
        self, sigma: float, size: int, seed: Seed = None, theta: float = 0.15, dt: float = 1e-2
    ) -> None:
        super().__init__()
        self.sigma = float(sigma)
        self.size = int(size)
        self.theta = float(theta)
        self.dt = float(dt)
        self.rng = np.random.default_rng(seed)
        self.state = np.zeros(self.size)

    def __call__(self) -> NDArray[np.float32]:
        self.state = (
            self.state
            - self.theta * self.state * self.dt
            + self.sigma * np.sqrt(self.dt) * self.rng.normal(size=self.size)
        )
        return self.state.astype(np.float32)

    def reset(self) -> None:
        self.state = np.zeros(self.size)

    def __repr__(self) -> str:
        return f"OrnsteinUhlenbeckNoise(sigma={self.sigma}, size={self.size}, theta={self.theta})"


def make_noise(noise_type: str | None, std: float, size: int, seed: Seed) -> ActionNoise | None:
    """The noise of a config: ``None`` or ``std == 0`` means none.

    :param noise_type: one of :data:`NOISE_TYPES` or ``None``.
    :param std: its standard deviation (scale), in units of the [-1, 1] action.
    :param size: action dimension.
    :param seed: seed of its generator.
    """
    if noise_type is None or std == 0:
        return None
    if std < 0:
        raise ConfigError(f"noise_std: must be >= 0, got {std!r}")
    if noise_type == "normal":
        return GaussianNoise(std, size, seed)
    if noise_type == "ornstein-uhlenbeck":
        return OrnsteinUhlenbeckNoise(std, size, seed)
    raise ConfigError(f"noise_type: must be one of {list(NOISE_TYPES)} or null, got {noise_type!r}")
