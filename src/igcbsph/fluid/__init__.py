"""The fluid: kernels, neighbour search, particles, the SPH operators (9)-(13) and shifting."""
