# The paper's task (paper.yaml: plant, reference, disturbances, randomized seeds) with what a real vessel
# adds, all of it chosen here (not in the paper): the controllers' nominal model underestimates the mass
# and inertia by 10 % and knows no damping; the pose and velocity they see carry white noise (a motion-
# capture-grade pose, velocities by differentiation) and a compass bias; the thrusters lag the command
# (first order, 0.1 s) and slew from zero to the limit in 0.5 s at most. Costs and metrics use the true state.
name: realistic
vessel: {damping: paper}
nominal: {damping: none, mass_scale: 0.9}
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}
reference: {type: paper}
disturbances:
  - {type: sinusoid, amplitude: [-7.5, 2.6, -3.0], omega: [1.0, 1.1, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
  - {type: sinusoid, amplitude: [0.0, 2.6, 0.0], omega: [1.0, 0.9, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
sensors:
  eta_noise: [0.01, 0.01, 0.005]      # m, m, rad (0.3 deg)
  nu_noise: [0.02, 0.02, 0.01]        # m/s, m/s, rad/s
  eta_bias: [0.0, 0.0, 0.005]         # rad: compass offset
actuators:
  time_constant: 0.1                  # s
  rate_limits: [40.0, 40.0, 20.0]     # N/s, N/s, N m/s: from zero to actuator_limits in 0.5 s
max_position_error: 50.0
