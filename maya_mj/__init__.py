"""maya_mj: a MuJoCo driving simulator that writes labelled driving-intention data.

Kept free of heavy imports so that ``import maya_mj.record`` stays cheap for seer.
"""

import os

# maya_mj renders offscreen only (cameras, the chase view). MuJoCo picks its GL platform
# when its rendering module is first imported, which may be before any camera exists, so
# the default is set here, before anything imports mujoco. MUJOCO_GL=osmesa or an explicit
# egl still win.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

__version__ = "0.1.0"
