# best of the sweep: config 6, objective 1.479e+04 (J2) after 300,000 training steps (n_timesteps below is the base file's)
# usv-stackelberg sweep ppo --scenario paper --samples 8 --steps 300000 --objective J2 --workers 1 --out /tmp/sweeps/ppo_paper_J2
USVStackelberg-v0:
  n_envs: 8
  n_timesteps: 600000.0
  policy: MlpPolicy
  normalize: true
  env_kwargs:
    control_period: 0.1
    normalize_actions: true
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.9857551633139282
  gae_lambda: 0.95
  learning_rate: 0.0009935962318215364
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -0.03832932244753984
