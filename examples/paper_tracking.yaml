# The paper's experiment (usv_envs/scenarios/paper.yaml) with a tracking weight in r2: costs.Qe = 170.723 per axis
# (20.3 x 2.9^2: Q on Gamma1 e), the cost of issue 22's tracking-weight target. Only value_split 'disturbance'
# (irl-disturbance) and the model-free and classical controllers accept it; docs/findings.md has its numbers.
name: paper-tracking
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know M and C only
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}  # per seed
reference: {type: paper}
disturbances:
  - {type: sinusoid, amplitude: [-7.5, 2.6, -3.0], omega: [1.0, 1.1, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
  - {type: sinusoid, amplitude: [0.0, 2.6, 0.0], omega: [1.0, 0.9, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
max_position_error: 50.0
costs: {Qe: 170.723}                  # merged into the defaults' Q, R, G
