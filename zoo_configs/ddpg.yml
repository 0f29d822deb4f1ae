# The seed's single-agent DDPG baseline (section 4.1, item 2): one agent sets the inductions and
# the battery power together every f = 5 minutes on sb3_wsis/WSIS-v0. Table 1's hyperparameters.
# Train: wsis train --config zoo_configs/ddpg.yml     (quick demo: zoo_configs/ddpg_quick.yml)
default: &default
  algo: ddpg
  n_timesteps: 57600            # decisions of 5 minutes = 200 training days
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [400, 300, 400]   # Table 1 / section 4.1
    activation_fn: ReLU
    optimizer_kwargs: {fused: true}   # the same Adam, one kernel per step (docs/learning.md)
  learning_rate: 0.01           # the critic's (Table 1)
  actor_learning_rate: 0.0001   # the actor's (Table 1)
  batch_size: 32
  tau: 0.001
  gamma: 0.951                  # 0.99 per minute over a 5-minute step, as the bi-level agents
  buffer_size: 1000000
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
  torch_threads: 1               # fastest for batch 32 on a small shared CPU (docs/learning.md)
  noise_type: normal
  noise_std: 0.1
  env_kwargs:
    config: realistic
    config_overrides:
      reward.scale: 0.01        # dollars / 100: Q stays O(1-10) for the critic's lr of 0.01
  eval_freq: 2880               # every 10 training days
  n_eval_episodes: 6            # all validation days
  save_freq: 5760
  save_replay_buffer: false
  keep_checkpoints: 3

sb3_wsis/WSIS-v0:
  <<: *default
