# baselines/hyperparams/sac.yml with obs_frame: body and SB3's default SAC network, net_arch [256, 256] (was [64, 64])
# rl-zoo3 format (keyed by env id); policy_kwargs is a YAML mapping, not a Python string.
# Budget: SB3 SAC runs at about 100 env steps/s on a 2-core CPU (one gradient step per
# env step), so the default 30k steps take about 5 minutes.
# Chosen by hand at 10k steps on paper (seed 0): with reward normalization (VecNormalize)
# or a 0.1 s control period SAC did not learn at this budget (the vessel drifted off the
# reference): the per-step advantage of an action is tiny beside returns of order 1e6, and
# a moving reward scale does not help an off-policy critic. A 0.5 s control period with
# raw rewards learned; seed-to-seed variance at this budget is large.
USVStackelberg-v0:
  n_envs: 1
  n_timesteps: !!float 3e4
  policy: MlpPolicy
  normalize: false           # neither observations nor rewards (see above)
  env_kwargs: {control_period: 0.5, normalize_actions: true, obs_frame: body}  # act every 0.5 s: a 50 s horizon at gamma 0.99
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256]}
