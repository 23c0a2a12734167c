# best of the sweep: config 5, objective 7.93e+04 (J2) after 20,000 training steps (n_timesteps below is the base file's)
# usv-stackelberg sweep sac --scenario paper --samples 6 --steps 20000 --objective J2 --workers 1 --out /tmp/sweeps/sac_paper_J2
USVStackelberg-v0:
  n_envs: 1
  n_timesteps: 30000.0
  policy: MlpPolicy
  normalize: false
  env_kwargs:
    control_period: 0.5
    normalize_actions: true
  learning_rate: 0.0004684081195670087
  buffer_size: 100000
  batch_size: 128
  learning_starts: 1000
  gamma: 0.9818642491474935
  tau: 0.00887604524270774
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch:
    - 64
    - 64
