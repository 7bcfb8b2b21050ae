"""The MJX backend: whole traffic worlds batched on the GPU (or CPU JAX), in pure JAX.

:mod:`.physics` steps the vehicles (the CPU backend's force kernels and ``mjx.step``),
:mod:`.traffic` plans and controls them (the basic planner and PID controllers on arrays),
:mod:`.world` spawns, steps and reads out N worlds under ``jit``/``vmap``/``scan``, and
:mod:`.compile_cache` keeps the compiled rollouts on disk between runs.

JAX runs in double precision here, as MuJoCo's C engine does: in single precision the
positions of vehicles hundreds of metres from the origin drift from the CPU backend's by
about 10 cm in 5 s, twice the agreement that the backends promise. The RL environment
(:mod:`.rl`), which promises no such agreement, runs in single. Importing the backend
changes none of JAX's settings: :func:`configure_jax` does, when a
:class:`~maya_mj.backends.mjx.world.World` is made (or by hand, for the kernels alone).
"""

import jax

from maya_mj.backends.mjx.compile_cache import use_compile_cache


def configure_jax(x64: bool = True) -> None:
    """Double precision (unless ``x64`` is False) and the persistent compile cache, for
    this process's JAX. JAX's settings are process-wide, so the backend sets them when it
    is first used, not when it is imported; code beside it that needs single precision
    runs inside ``jax.enable_x64(False)``, as the RL environment
    (:class:`~maya_mj.backends.mjx.rl.DrivingEnv`) does, whose worlds pass ``x64=False``:
    JAX's precision is then left as it is."""
    if x64:
        jax.config.update("jax_enable_x64", True)
    use_compile_cache()
