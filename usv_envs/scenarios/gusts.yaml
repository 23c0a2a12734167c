# Gauss-Markov wind gusts (body-frame force and moment) with a mean load.
name: gusts
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know M and C only
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}  # per seed
reference: {type: paper}
disturbances:
  - {type: gusts, mean: [1.0, 0.5, 0.2], intensity: [2.0, 2.0, 0.5], time_constant: 5.0}
max_position_error: 50.0
