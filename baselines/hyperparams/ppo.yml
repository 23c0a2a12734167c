# rl-zoo3 format (keyed by env id): `python -m rl_zoo3.train --algo ppo --env USVStackelberg-v0 -conf
# baselines/hyperparams/ppo.yml` runs it unmodified; env_kwargs are the env's options (frame skip,
# actions in [-1, 1]); policy_kwargs is a YAML mapping here, not a Python string, so nothing is eval'ed.
# Budget: SB3 PPO runs at about 2,000 env steps/s on a 2-core CPU (about 2,700 with the 0.1 s control
# period), so the default 600k steps take about 4 minutes.
# 0.6: the J2 sweep's best configuration (studies/ppo_paper_J2/best.yml: learning rate, gamma
# and log_std_init; usv-stackelberg sweep ppo --objective J2 on paper), which lowered J2 by 23 % against
# the hand-set 0.1-0.5 file over three training seeds (studies/tuned_paper). The 0.5 file had
# learning_rate 3e-4, gamma 0.99, log_std_init -1.0.
USVStackelberg-v0:
  n_envs: 8
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  normalize: true            # VecNormalize: observations and rewards
  env_kwargs: {control_period: 0.1, normalize_actions: true}  # act every 0.1 s: a 7 s horizon at gamma 0.986
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.9857551633139282
  gae_lambda: 0.95
  learning_rate: 0.0009935962318215364
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -0.03832932244753984}
