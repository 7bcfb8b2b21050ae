"""maya_mj: a MuJoCo driving simulator that writes labelled driving-intention data.

Kept free of heavy imports so that ``import maya_mj.record`` stays cheap for seer.
Importing it changes no global state: offscreen rendering is chosen by the process that
renders (:mod:`maya_mj.render.offscreen`), JAX's double precision by the MJX backend's
calls that need it.
"""

__version__ = "0.1.0"
