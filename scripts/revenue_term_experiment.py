"""Does the battery agent learn better without the farm's revenue in its reward?

    python scripts/revenue_term_experiment.py NAME {grid|battery} CRITIC_LR OMEGA_F MINUTES NET

e.g. ``python scripts/revenue_term_experiment.py batrev battery 0.01 0 20000 400-300-400``.
Trains PINNDDPG on ``sb3_wsis/WSISLower-v0`` (greedy inductions, training pool, seed 0, batch 32,
actor lr 1e-4, tau 1e-3, ``reward.scale`` 0.01) and every quarter of the budget prints, on the
first three validation days, the objective gained over the idle battery ($), VO and the
discharged energy (MWh). The table of docs/learning.md ("Why reward.lower_revenue: battery")
comes from the runs ``grid 0.01 0 20000 400-300-400`` and ``battery 0.01 0 20000 400-300-400``.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch
from stable_baselines3.common.noise import NormalActionNoise

from sb3_wsis.controllers.base import Team
from sb3_wsis.controllers.learned import PolicyController
from sb3_wsis.envs.days import DaySource
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.policies.pinn_ddpg import PINNDDPG
from sb3_wsis.system.config import preset


def main(name: str, revenue: str, critic_lr: str, omega_f: str, minutes: str, net: str) -> None:
    torch.set_num_threads(1)
    overrides = {"reward.scale": 0.01, "reward.lower_revenue": revenue}
    env = WSISLowerEnv("realistic", days="train", config_overrides=overrides)
    model = PINNDDPG(
        "MlpPolicy",
        env,
        learning_rate=float(critic_lr),
        actor_learning_rate=1e-4,
        batch_size=32,
        tau=1e-3,
        gamma=0.99,
        learning_starts=2000,
        buffer_size=200_000,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        omega_f=float(omega_f),
        physics_spec=env.physics_spec(),
        policy_kwargs={"net_arch": [int(n) for n in net.split("-")], "optimizer_kwargs": {"fused": True}},
        seed=0,
    )
    cfg = preset("realistic")
    source = DaySource(cfg, "validation")
    days = source.fixed_days()[:3]
    idle = {d.name: play_day(cfg, d, Team()).metrics["objective"] for d in days}
    quarter = int(minutes) // 4
    t0 = time.time()
    for k in range(1, 5):
        model.learn(quarter, reset_num_timesteps=False)
        team = Team(lower=PolicyController(model, "lower", name))
        results = {d.name: play_day(cfg, d, team).metrics for d in days}
        gains = {
            day: (round(m["objective"] - idle[day], 1), m["VO"], round(m["discharge_mwh"], 1))
            for day, m in results.items()
        }
        print(name, k * quarter, f"{time.time() - t0:.0f}s", gains, flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:7])
