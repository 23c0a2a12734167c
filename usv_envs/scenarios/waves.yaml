# Irregular long-crested waves on the paper's task. CyberShip II is a 1:70 model:
# Hs = 0.04 m, Tp = 1.2 s Froude-scale to Hs = 2.8 m, Tp = 10 s (sea state 4).
name: waves
vessel: {model: cybership2, mass_scale: 1.0, damping: paper, damping_scale: 1.0}
nominal: {damping: none}
integrator: {method: rk4, dt: 0.01, substeps: 1}
horizon: 100.0
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
reference: {type: paper}
disturbances:
  - {type: waves, spectrum: jonswap, hs: 0.04, tp: 1.2, direction: 0.8, components: 50, gamma: 3.3}
actuator_limits: [20.0, 20.0, 10.0]
follower_limits: [10.0, 10.0, 5.0]
costs: {Q: 20.3, R: 0.38, G: 0.89}
gamma1: 2.9
max_position_error: 50.0
