"""Simulation backends: the CPU one (``maya_mj.sim``: MuJoCo's C engine, numba kernels) and
:mod:`maya_mj.backends.mjx` (whole traffic worlds batched on the GPU with JAX and MJX)."""
