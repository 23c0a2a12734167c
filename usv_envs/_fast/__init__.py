"""The compiled fast path of the simulator and the controllers, behind one seam.

Everything here is private: the readable specifications live outside (the model in
:mod:`usv_envs.model`, the integrators' Python steps in :mod:`usv_envs.dynamics`, the tracking maths
in :mod:`usv_envs.tracking`, each controller's numpy ``act``), and each kernel here is tested equal
to its specification. The simulator's step kernel composes those kernels (saturation, costs,
integration, errors, observation); its outputs are tested against the model through the envs
(``tests/test_env_physics.py``: the rewards are the costs, the disturbance reported is the one that
entered, the error dynamics hold). Kernels read packed arrays only through a named
:func:`~usv_envs._fast.layout.layout`; outside the kernel packages, the simulator, the rollout and
the info read the record through these layouts by name (``REC.eta``), never by a literal offset.

- :mod:`.layout`: :func:`layout`, named slots of a packed array.
- :mod:`.batch`: :func:`batch_kernel` (serial and parallel builds), :func:`specialize` (one build per
  bound global, e.g. per integrator).
- :mod:`.frames`: ``J(psi)`` on components (:func:`body_to_earth`, :func:`earth_to_body`), :func:`wrap_angle`.
- :mod:`.dynamics`: the vessel model (:data:`COEF`, :func:`derivative`, :func:`coriolis_damping_force`)
  and the integrators' kernels.
- :mod:`.tracking`: :func:`errors`, :func:`nu_d_dot`, :func:`costs`, :func:`observation`.
- :mod:`.step`: the simulator's record (:data:`REC`), constants (:data:`SIM`) and step
  (:func:`step_kernel`, built per integrator; ``.serial`` is what a controller's compiled loop calls).

What the controllers' kernels use is re-exported here.
"""

from .batch import PARALLEL_RUNS, batch_kernel, specialize
from .dynamics import COEF, coriolis_damping_force
from .frames import body_to_earth, earth_to_body
from .layout import layout
from .step import GRID, REC, REF, SIM, step_kernel
from .tracking import errors, nu_d_dot

__all__ = [
    "COEF",
    "GRID",
    "PARALLEL_RUNS",
    "REC",
    "REF",
    "SIM",
    "batch_kernel",
    "body_to_earth",
    "coriolis_damping_force",
    "earth_to_body",
    "errors",
    "layout",
    "nu_d_dot",
    "specialize",
    "step_kernel",
]
