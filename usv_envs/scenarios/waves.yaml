# Irregular long-crested waves on the paper's task. CyberShip II is a 1:70 model:
# Hs = 0.04 m, Tp = 1.2 s Froude-scale to Hs = 2.8 m, Tp = 10 s (sea state 4).
name: waves
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know M and C only
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}  # per seed
reference: {type: paper}
disturbances:
  - {type: waves, spectrum: jonswap, hs: 0.04, tp: 1.2, direction: 0.8, components: 50, gamma: 3.3}
max_position_error: 50.0
