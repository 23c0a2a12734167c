# The paper scenario with no external disturbance: only the unmodeled damping.
name: calm
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know M and C only
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
reference: {type: paper}
disturbances: []
max_position_error: 50.0
