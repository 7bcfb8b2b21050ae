"""A persistent cache of compiled rollouts, so that a second run skips XLA's compilation.

Compiling a rollout takes tens of seconds: 17.6 s of a 63 s run of 1 % of dataset A on
two CPU cores (docs/BENCHMARKS.md). JAX can keep the executables on disk, keyed by the
program, its shapes, the device and JAX's version, so that an entry is never used for
anything but what made it.
The cache lives in ``$XDG_CACHE_HOME/maya_mj/jax`` (``~/.cache/maya_mj/jax``), bounded
with least-recently-used eviction; JAX's own settings override it:
``JAX_COMPILATION_CACHE_DIR`` picks another place, ``JAX_ENABLE_COMPILATION_CACHE=false``
turns it off.
"""

from __future__ import annotations

import importlib.util
import os
import warnings
from pathlib import Path

import jax

MAX_BYTES = 2 << 30

# How the RL batch's step compiles: XLA's command buffers (CUDA graphs) over its loops and
# branches as well as over its fusions (and graphs of any size), so that a control tick's
# kernels launch as one graph. At 4,096 environments (JAX 0.11.2, 2026-12-25) the step ran
# 1.60-1.85x with them on an H200 (467,665 and 405,866 env steps/s against 253,356), and on
# an H100, given as XLA_FLAGS, 1.14x (377,239 against 331,710 and 328,025); with no command
# buffers at all 0.68x. Given to ``jax.jit`` (``compiler_options``), they hold for that
# program alone and win over XLA_FLAGS; XLA's CPU build checks them and runs without.
GRAPHED = {
    "xla_gpu_enable_command_buffer": "FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL",
    "xla_gpu_graph_min_graph_size": 1,
}


def default_cache_dir() -> Path:
    """Where compiled rollouts are kept unless JAX is told otherwise."""
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "maya_mj" / "jax"


def use_compile_cache() -> Path | None:
    """Point JAX at the persistent cache; the directory in use, or None when it is off.

    A cache that cannot be made (a read-only home, say) warns and leaves compilation as
    it was: it is worth seconds, never a failed run."""
    if not jax.config.jax_enable_compilation_cache:
        return None
    if jax.config.jax_compilation_cache_dir:  # the user's own place and size
        return Path(jax.config.jax_compilation_cache_dir)
    path = default_cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        warnings.warn(f"no compilation cache at {path}: {error}", stacklevel=2)
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    if importlib.util.find_spec("filelock"):  # JAX bounds a cache only under a file lock
        jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    return path
