# A slowly varying ocean current (0.1 m/s model scale = 0.84 m/s full scale).
name: current
vessel: {model: cybership2, mass_scale: 1.0, damping: paper, damping_scale: 1.0}
nominal: {damping: none}
integrator: {method: rk4, dt: 0.01, substeps: 1}
horizon: 100.0
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
reference: {type: paper}
disturbances:
  - {type: current, speed: 0.1, direction: 1.2, speed_sigma: 0.02, direction_sigma: 0.1, time_constant: 30.0}
actuator_limits: [20.0, 20.0, 10.0]
follower_limits: [10.0, 10.0, 5.0]
costs: {Q: 20.3, R: 0.38, G: 0.89}
gamma1: 2.9
max_position_error: 50.0
