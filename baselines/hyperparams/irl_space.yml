# Default IRL search space for `usv-stackelberg sweep irl` (stackelberg_irl/experiments/sweep/): each key is a
# field of stackelberg_irl.vessel.USVIRLConfig, or learner.NAME of its IRLConfig; each value one of choice /
# uniform / loguniform / randint [low, high). The defaults sit inside each range. The learned feedback itself
# is not a parameter: the critics converge to the game that the scenario's Q, R, G define.
prior_gain: {loguniform: [0.2, 2.0]}             # the starting policy v = -prior_gain M theta (1/s); default 0.5
observer_gain: {loguniform: [3.0, 50.0]}         # the identifier's state observer K (1/s); default 10
identifier_gain: {loguniform: [20.0, 2000.0]}    # Gamma_f; default 200
identifier_leak: {loguniform: [1.0e-4, 1.0e-2]}  # kappa; default 1e-3
probing: {choice: [0.0, 0.5, 2.0]}               # N of exploration while learning; default 0
learner.interval_steps: {choice: [5, 10, 20]}    # IRL interval Delta in steps; default 10
learner.ls_intervals: {choice: [20, 40, 80]}     # intervals per least-squares window; default 40
learner.ls_ridge: {loguniform: [1.0e-6, 1.0e-2]} # default 1e-4
