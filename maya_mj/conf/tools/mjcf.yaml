# usage: python -m maya_mj.vehicle.multibody   (no options): writes the vehicle assets
# Rewrites the MJCF vehicles in maya_mj/assets/vehicles/ from their parameters.
