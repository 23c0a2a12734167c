# Default DOB-SMC search space for `usv-stackelberg sweep dob-smc` (stackelberg_irl/experiments/sweep/): each key
# is an argument of baselines.DOBSMCGains.matched (the gains matched to the IRL loop at theta_gain 2.2,
# observer_gain 10, the scenario's gamma1, eps_scale 1, phi 0.05), each value one of choice / uniform /
# loguniform / randint [low, high). The ranges bracket the matched point by about 4x each way.
theta_gain: {loguniform: [0.5, 10.0]}      # surface gain K = theta_gain * diag(M_nominal)
observer_gain: {loguniform: [3.0, 50.0]}   # disturbance observer bandwidth K0 (1/s)
gamma1: {loguniform: [0.7, 12.0]}          # virtual-control gain of the sliding surface (1/s)
eps_scale: {loguniform: [0.1, 10.0]}       # switching gain eps = eps_scale * (0.3, 0.3, 0.1)
phi: {loguniform: [0.01, 0.5]}             # boundary-layer width
