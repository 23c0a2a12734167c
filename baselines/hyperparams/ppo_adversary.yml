# The PPO follower (the adversary) wherever one is trained: in alternation with a model-free leader
# (`train ppo|sac --follower adversarial`, robust adversarial RL) and against a fixed leader in the
# robustness evaluation (`benchmark --adversary-steps N`). rl-zoo3 format, as ppo.yml.
USVStackelberg-v0:
  policy: MlpPolicy
  normalize: true            # VecNormalize: observations and rewards
  n_steps: 512
  batch_size: 128
  n_epochs: 5
