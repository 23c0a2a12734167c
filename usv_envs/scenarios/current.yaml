# A slowly varying ocean current (0.1 m/s model scale = 0.84 m/s full scale).
name: current
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know M and C only
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}  # per seed
reference: {type: paper}
disturbances:
  - {type: current, speed: 0.1, direction: 1.2, speed_sigma: 0.02, direction_sigma: 0.1, time_constant: 30.0}
max_position_error: 50.0
