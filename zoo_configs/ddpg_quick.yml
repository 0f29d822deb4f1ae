# Quick variant of ddpg.yml for demos and tests: small networks, 2-hour episodes, seconds of CPU.
default: &default
  algo: ddpg
  n_timesteps: 240              # decisions of 5 minutes = 10 episodes of 2 hours
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: ReLU
    optimizer_kwargs: {fused: true}   # the same Adam, one kernel per step (docs/learning.md)
  learning_rate: 0.01
  actor_learning_rate: 0.0001
  batch_size: 32
  tau: 0.001
  gamma: 0.951
  buffer_size: 10000
  learning_starts: 48
  torch_threads: 1               # fastest for batch 32 on a small shared CPU (docs/learning.md)
  noise_type: normal
  noise_std: 0.1
  env_kwargs:
    config: realistic
    config_overrides:
      reward.scale: 0.01
      episode.minutes: 120
      episode.random_start: true   # 2-hour windows anywhere in the day, not only 00:00-02:00
  eval_freq: 120
  n_eval_episodes: 1
  save_freq: 120
  save_replay_buffer: true

sb3_wsis/WSIS-v0:
  <<: *default
