# usage: python -m maya_mj.vehicle.mjcf   (no options)
# Rewrites the MJCF vehicles in maya_mj/assets/vehicles/ from their parameters.
