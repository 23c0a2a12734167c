# Default PPO search space for `usv-stackelberg sweep ppo` (stackelberg_irl/experiments/sweep/): each key is a
# hyperparameter of baselines/hyperparams/ppo.yml (policy_kwargs.NAME reaches into policy_kwargs),
# each value one of choice / uniform / loguniform / randint [low, high).
learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
gamma: {uniform: [0.98, 0.995]}
n_steps: {choice: [256, 512, 1024]}
ent_coef: {choice: [0.0, 0.001]}
policy_kwargs.log_std_init: {uniform: [-2.0, 0.0]}
