# Meng et al. (2025), section 4, as reconstructed in method.md section 7.
# Plant damping = the paper's uncertainty matrix Delta(nu); the controllers' nominal
# model knows M and C only. d2 = 5.2 sin(t) cos(0.1 t) = 2.6 sin(1.1 t) + 2.6 sin(0.9 t);
# d3 = -3 sin(t) (the OCR's "-3t" would be unbounded).
name: paper
vessel: {model: cybership2, mass_scale: 1.0, damping: paper, damping_scale: 1.0}
nominal: {damping: none}
integrator: {method: rk4, dt: 0.01, substeps: 1}
horizon: 100.0
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
reference: {type: paper}
disturbances:
  - {type: sinusoid, amplitude: [-7.5, 2.6, -3.0], omega: [1.0, 1.1, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
  - {type: sinusoid, amplitude: [0.0, 2.6, 0.0], omega: [1.0, 0.9, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
actuator_limits: [20.0, 20.0, 10.0]   # above the paper's disturbances (not given in the paper)
follower_limits: [10.0, 10.0, 5.0]
costs: {Q: 20.3, R: 0.38, G: 0.89}
gamma1: 2.9
max_position_error: 50.0
