# Default NMPC search space for `usv-stackelberg sweep nmpc` (stackelberg_irl/experiments/sweep/): each key is a
# field of baselines.nmpc.NMPCSettings; each value one of choice / uniform / loguniform / randint [low, high).
# The control period (0.1 s), the integrator and the real-time iteration (one Gauss-Newton step per update)
# are fixed. omega, the harmonic disturbance model's frequency, is a tuning knob like any other gain here: the
# sweep searches it over a decade, it is not told the scenario's disturbance frequency.
horizon: {choice: [1.5, 2.0, 3.0]}                          # prediction horizon (s)
disturbance_model: {choice: [constant, ramp, harmonic]}     # the observer's exosystem
observer_bandwidth: {loguniform: [0.3, 10.0]}               # radius of the observer's poles (1/s)
omega: {loguniform: [0.3, 3.0]}                             # the harmonic model's frequency (rad/s)
