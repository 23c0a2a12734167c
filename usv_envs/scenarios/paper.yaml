# Meng et al. (2025), section 4, as reconstructed in docs/method.md section 7.
# Plant damping = the paper's uncertainty matrix Delta(nu); the controllers' nominal
# model knows M and C only. d2 = 5.2 sin(t) cos(0.1 t) = 2.6 sin(1.1 t) + 2.6 sin(0.9 t);
# d3 = -3 sin(t) (the OCR's "-3t" would be unbounded).
name: paper
vessel: {damping: paper}               # plant damping: the paper's uncertainty matrix Delta(nu)
nominal: {damping: none}               # the controllers know M and C only
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}  # per seed
reference: {type: paper}
disturbances:
  - {type: sinusoid, amplitude: [-7.5, 2.6, -3.0], omega: [1.0, 1.1, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
  - {type: sinusoid, amplitude: [0.0, 2.6, 0.0], omega: [1.0, 0.9, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
max_position_error: 50.0
