"""The MJX backend: whole traffic worlds batched on the GPU (or CPU JAX), in pure JAX.

:mod:`.physics` steps the vehicles (the CPU backend's force kernels and ``mjx.step``),
:mod:`.traffic` plans and controls them (the basic planner and PID controllers on arrays),
:mod:`.world` spawns, steps and reads out N worlds under ``jit``/``vmap``/``scan``, and
:mod:`.compile_cache` keeps the compiled rollouts on disk between runs.

JAX runs in double precision here, as MuJoCo's C engine does: in single precision the
positions of vehicles hundreds of metres from the origin drift from the CPU backend's by
about 10 cm in 5 s, twice the agreement that the backends promise.
"""

import jax

from maya_mj.backends.mjx.compile_cache import use_compile_cache

jax.config.update("jax_enable_x64", True)
use_compile_cache()
