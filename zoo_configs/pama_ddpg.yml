# PAMA-DDPG (sections 3.3-3.4, Algorithm 1): the upper (farm) agent decides the inductions every
# f = 5 minutes, the lower (battery) agent the battery power every minute; both critics are
# centralised (they see the other agent's observation and action), the actors only their own.
# Table 1's hyperparameters; the battery agent adds the PINN actor loss (Eqs. 35-40).
default: &default
  algo: pama_ddpg
  n_timesteps: 288000           # minutes = 200 training days
  policy: CentralisedCriticPolicy
  centralised: true
  policy_kwargs:
    net_arch: [400, 300, 400]
    activation_fn: ReLU
    optimizer_kwargs: {fused: true}   # the same Adam, one kernel per step (docs/learning.md)
  learning_rate: 0.01           # critics (Table 1)
  actor_learning_rate: 0.0001   # actors (Table 1)
  batch_size: 32
  tau: 0.001
  gamma: 0.99                   # per minute; the upper agent gets 0.99 ** 5
  buffer_size: 1000000
  learning_starts: 5000         # minutes; the upper agent gets 5000 / 5 decisions
  train_freq: 1
  gradient_steps: 1
  torch_threads: 1               # fastest for batch 32 on a small shared CPU (docs/learning.md)
  noise_type: normal
  noise_std: 0.1
  env_kwargs:
    config: realistic
    config_overrides:
      reward.scale: 0.01        # dollars / 100: Q stays O(1-10) for the critic's lr of 0.01
      reward.lower_revenue: battery   # drop the farm's exogenous revenue from the battery reward (docs/learning.md)
  lower:
    omega_u: 1.0                # weight of -Q (Eq. 38); the seed gives no values
    omega_f: 0.1                # weight of the power-smoothing residual, docs/learning.md
  eval_freq: 14400              # every 10 training days
  n_eval_episodes: 6
  save_freq: 28800
  save_replay_buffer: false
  keep_checkpoints: 3

sb3_wsis/WSISLower-v0:
  <<: *default
