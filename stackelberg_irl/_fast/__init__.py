"""The compiled kernels of the learner and the vessel controller, behind one seam.

Everything here is private: the readable specifications are :mod:`stackelberg_irl.laws` (the learner's
laws) and :mod:`stackelberg_irl.vessel.identifier` / :mod:`stackelberg_irl.vessel.split` (the controller's
step), and each kernel here is tested equal to its specification. Packed arrays are read only through
named layouts (:func:`usv_envs._fast.layout`).
"""
