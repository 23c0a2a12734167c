# The paper scenario with no external disturbance: only the unmodeled damping.
name: calm
vessel: {model: cybership2, mass_scale: 1.0, damping: paper, damping_scale: 1.0}
nominal: {damping: none}
integrator: {method: rk4, dt: 0.01, substeps: 1}
horizon: 100.0
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
reference: {type: paper}
disturbances: []
actuator_limits: [20.0, 20.0, 10.0]
follower_limits: [10.0, 10.0, 5.0]
costs: {Q: 20.3, R: 0.38, G: 0.89}
gamma1: 2.9
max_position_error: 50.0
