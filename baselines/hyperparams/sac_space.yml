# Default SAC search space for `usv-stackelberg sweep sac` (stackelberg_irl/experiments/sweep/): each key is a
# hyperparameter of baselines/hyperparams/sac.yml (policy_kwargs.NAME reaches into policy_kwargs),
# each value one of choice / uniform / loguniform / randint [low, high).
learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
gamma: {uniform: [0.98, 0.995]}
batch_size: {choice: [128, 256]}
tau: {loguniform: [0.002, 0.02]}
policy_kwargs.net_arch: {choice: [[64, 64], [128, 128]]}
