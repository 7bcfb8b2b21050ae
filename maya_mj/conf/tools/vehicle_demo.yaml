# usage: python -m maya_mj.vehicle.demo [out=docs/testdrive.png]
# A full-throttle test drive of every vehicle type from standstill: a table and a plot.

out: docs/testdrive.png
