"""maya_mj: a MuJoCo driving simulator that writes labelled driving-intention data.

Kept free of heavy imports so that ``import maya_mj.record`` stays cheap for seer.
"""

__version__ = "0.1.0"
