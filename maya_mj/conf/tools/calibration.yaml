# usage: python -m maya_mj.realdata.calibration real=DIR[,DIR...] sim=DIR[,DIR...] [out=docs/calibration]
# Real and simulated traffic side by side, one picture a quantity (out/NAME.png) and the
# percentiles in out/summary.json. Each folder's name labels its distributions.

real: []                 # imported recordings (python -m maya_mj.dataset import-commonroad)
sim: []                  # generated datasets with whole tracks (see the module's docstring)
out: docs/calibration
