"""maya_mj: a MuJoCo driving simulator that writes labelled driving-intention data.

Kept free of heavy imports so that ``import maya_mj.record`` stays cheap for seer.
Importing it changes no global state: offscreen rendering is chosen by the process that
renders (:mod:`maya_mj.render.offscreen`), JAX's double precision by the MJX backend's
calls that need it.

One exception, asked for by the process itself: where it has already imported Gymnasium,
``import maya_mj`` registers the RL environments ``maya_mj/Highway-v0`` and
``maya_mj/Urban-v0`` (:mod:`maya_mj.bridge.envs`) in Gymnasium's registry, by name and
entry-point string alone; nothing more is imported, and without Gymnasium nothing happens.
Gymnasium 1.x reads no plugin entry points (it dropped them in 1.0), so a process that
imports Gymnasium later, or not maya_mj at all, names the module in the id:
``gymnasium.make("maya_mj.bridge.envs:maya_mj/Highway-v0")``.
"""

import sys

__version__ = "0.1.0"

GYMNASIUM_ENVS = {"maya_mj/Highway-v0": "highway", "maya_mj/Urban-v0": "urban"}  # id: scene
# gymnasium.make_vec's entry point where the MJX backend batches the worlds on a device
VECTOR_ENTRY_POINTS = {"maya_mj/Highway-v0": "maya_mj.bridge.vector_env:MayaVectorEnv"}


def register_gymnasium_envs() -> None:
    """Register :data:`GYMNASIUM_ENVS` with Gymnasium (imported here: call it only where
    Gymnasium is wanted), each once. The entry point is a string, so that the spec
    serialises (``env.spec.to_json()``) and registering imports no simulator."""
    import gymnasium

    for env_id, scene in GYMNASIUM_ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="maya_mj.bridge.envs:MayaDrivingEnv",
                vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
                kwargs={"scene": scene},
            )


if "gymnasium" in sys.modules:
    register_gymnasium_envs()
