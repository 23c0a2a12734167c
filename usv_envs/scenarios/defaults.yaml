# The defaults of every scenario field, in one place. A scenario file (a built-in or yours) sets
# only what differs; a section that is a mapping (vessel, initial, costs, ...) is merged key by key.
# Units: m, rad, s, N, N m. `usv-stackelberg scenarios NAME` prints a scenario with every field.
name: custom
vessel: {model: cybership2, mass_scale: 1.0, damping: skjetne2004, damping_scale: 1.0}
nominal: {}                           # what model-based controllers are told; unset keys = the vessel's
integrator: {method: rk4, dt: 0.01, substeps: 1}   # rk4 or euler; dt in s; substeps per dt
horizon: 100.0                        # s
initial:
  eta: [0.0, 0.0, 0.0]                # x, y, psi (m, m, rad)
  nu: [0.0, 0.0, 0.0]                 # u, v, r (m/s, m/s, rad/s)
randomize:                            # per seed, from the env's generator (usv_envs.scenario docstring)
  eta: [0.0, 0.0, 0.0]                # m, m, rad: initial pose uniform in initial.eta +- this
  nu: [0.0, 0.0, 0.0]                 # m/s, m/s, rad/s: initial velocity uniform in initial.nu +- this
  time_offset: 0.0                    # s: reference and time-only disturbances at t + U[0, this] (step grid)
  disturbance_scale: 0.0              # every disturbance force times U[1 - this, 1 + this]
disturbances: []
sensors:                              # what the players measure (usv_envs.scenario docstring); costs use the truth
  eta_noise: [0.0, 0.0, 0.0]          # m, m, rad: white noise std of the measured pose, per step
  nu_noise: [0.0, 0.0, 0.0]           # m/s, m/s, rad/s: of the measured velocity
  eta_bias: [0.0, 0.0, 0.0]           # m, m, rad: constant offsets of the measurements
  nu_bias: [0.0, 0.0, 0.0]            # m/s, m/s, rad/s
actuators:                            # the leader's thrusters, between its saturated command and the force
  time_constant: 0.0                  # s: first-order lag (0: none)
  rate_limits: null                   # N/s, N/s, N m/s: the delivered force's slew rate (null: none)
actuator_limits: [20.0, 20.0, 10.0]   # N, N, N m (leader); above the paper's disturbances (not in the paper)
follower_limits: [10.0, 10.0, 5.0]    # N, N, N m (follower)
costs: {Q: 20.3, R: 0.38, G: 0.89}    # the paper's; scalar = multiple of I, list of 3 = diagonal, 3x3 = full
gamma1: 2.9                           # 1/s: virtual-control gain Gamma1 (same forms)
max_position_error: null              # m; past it an episode ends as diverged (null: never)
