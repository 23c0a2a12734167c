# A custom scenario: a 6 m circle at 0.3 m/s against a current and waves (model scale).
# Every field is documented in docs/guides/scenarios.md; the ones not given take
# usv_envs/scenarios/defaults.yaml (CyberShip II, RK4 at dt = 0.01 s, the paper's costs).
name: harbour-circle
horizon: 60.0                          # s
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know the mass and Coriolis matrices only
initial: {eta: [6.5, 0.0, 1.5708], nu: [0.2, 0.0, 0.0]}   # m, m, rad; m/s, m/s, rad/s
randomize: {eta: [0.3, 0.3, 0.1], nu: [0.05, 0.05, 0.02], time_offset: 3.0, disturbance_scale: 0.2}
reference: {type: circle, radius: 6.0, speed: 0.3}        # m, m/s (counter-clockwise from the x axis)
disturbances:
  - {type: current, speed: 0.08, direction: 2.0, speed_sigma: 0.01, direction_sigma: 0.1, time_constant: 20.0}
  - {type: waves, spectrum: jonswap, hs: 0.03, tp: 1.1, direction: 0.5, components: 30, gamma: 3.3}
actuator_limits: [20.0, 20.0, 10.0]    # N, N, N m
max_position_error: 30.0               # m: a run further off than this has diverged
