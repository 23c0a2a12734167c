# rl-zoo3 format (keyed by env id); policy_kwargs is a YAML mapping, not a Python string.
# Budget: SB3 SAC runs at about 100 env steps/s on a 2-core CPU (one gradient step per
# env step), so the default 30k steps take about 5 minutes.
USVStackelberg-v0:
  n_envs: 1
  n_timesteps: !!float 3e4
  policy: MlpPolicy
  normalize: true            # VecNormalize: observations and rewards
  control_period: 0.1         # act every 0.1 s (10 rk4 substeps): a 10 s horizon at gamma 0.99
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
