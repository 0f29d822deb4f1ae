"""Train both agents of the PettingZoo environment with one shared SB3 PPO policy (SuperSuit).

    python examples/pettingzoo_parameter_sharing.py [--steps N] [--seed S]

The farm (3 observations, 6 inductions) and the battery (6 observations, 1 power) have different
spaces; SuperSuit pads both to the larger ones and appends a one-hot agent indicator, so one
network acts for either agent (parameter sharing, as in PettingZoo's SB3 tutorials). The battery
reads the first component of the padded action. This is the multi-agent baseline a PettingZoo
user would try first; the project's own PAMA-DDPG (docs/learning.md) gives each agent its own
actor and a centralised critic instead.
"""

from __future__ import annotations

import argparse

import supersuit as ss
from stable_baselines3 import PPO
from stable_baselines3.common.utils import set_random_seed

from sb3_wsis.envs.parallel import parallel_env


def make_vec_env(minutes: int, seed: int) -> object:
    """The parallel environment as an SB3 VecEnv with one entry per agent."""
    env = parallel_env(days="train", config_overrides={"episode.minutes": minutes})
    # SuperSuit's VecEnv has no seed(): a seeded first reset seeds the environment's generator,
    # which the later unseeded resets continue.
    env.reset(seed=seed)
    env = ss.agent_indicator_v0(ss.pad_action_space_v0(ss.pad_observations_v0(env)))
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")


def train(steps: int, seed: int, minutes: int = 120) -> PPO:
    """Train the shared policy for ``steps`` agent steps (two per minute)."""
    set_random_seed(seed)  # torch, NumPy and Python: the policy's initialisation and sampling
    venv = make_vec_env(minutes, seed)
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=64, verbose=0)
    model.learn(steps)
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = train(args.steps, args.seed)
    print(f"trained {model.num_timesteps} agent steps; saving ppo_shared.zip")
    model.save("ppo_shared")


if __name__ == "__main__":
    main()
