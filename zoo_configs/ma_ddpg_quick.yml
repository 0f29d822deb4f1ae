# Quick variant of ma_ddpg.yml for demos and tests: small networks, 2-hour episodes, seconds of CPU.
default: &default
  algo: ma_ddpg
  n_timesteps: 1200             # minutes = 10 episodes of 2 hours
  policy: CentralisedCriticPolicy
  centralised: true
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: ReLU
    optimizer_kwargs: {fused: true}   # the same Adam, one kernel per step (docs/learning.md)
  learning_rate: 0.01
  actor_learning_rate: 0.0001
  batch_size: 32
  tau: 0.001
  gamma: 0.99
  buffer_size: 10000
  learning_starts: 100          # the upper agent: 20 decisions
  torch_threads: 1               # fastest for batch 32 on a small shared CPU (docs/learning.md)
  noise_type: normal
  noise_std: 0.1
  env_kwargs:
    config: realistic
    config_overrides:
      reward.scale: 0.01
      reward.lower_revenue: battery   # drop the farm's exogenous revenue from the battery reward (docs/learning.md)
      episode.minutes: 120
      episode.random_start: true   # 2-hour windows anywhere in the day, not only 00:00-02:00
  eval_freq: 600
  n_eval_episodes: 1
  save_freq: 600
  save_replay_buffer: true

sb3_wsis/WSISLower-v0:
  <<: *default
