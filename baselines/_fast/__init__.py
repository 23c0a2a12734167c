"""The baselines' compiled kernels (private; each tested equal to its controller's numpy ``act``)."""
